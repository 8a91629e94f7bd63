# The DWR calibration at 40 g on the multi-view AOR (campaign.response's default): the front
# photograph's flank fit from 12 camera azimuths over 180 deg, averaged, which removes most of the
# seed scatter a single front view carries (where the camera stands). It is campaigns/dwr.yaml with
# the multi-view response: the same run store and the same state points, so its screening and path
# are the front-view campaign's runs (measured before the multi-view AOR existed, they count with
# their front view: the stage tables say so in response_from), and its CCD and verification runs
# are the same runs again, kept with their piles. Its report goes to runs/dwr/campaign-multiview/;
# the records to docs/calibration/dwr/multiview/ (make calibration-records).
#   ricecal run campaigns/multiview/dwr.yaml
#
# The paper's calibration chain for Dongnong 429 white rice (DWR) at full scale: 40 g through a
# funnel with a 50 mm tube and a 15 mm outlet 50 mm above a stainless-steel plate; grain: Table 1
# means, 7-sphere clump. The chain is 20 + 6 + 13 + 5 runs (fewer
# when CCD points coincide with path steps), then the adaptive search (up to 15 runs). Measured in
# the committed campaign (docs/calibration/dwr/, time step dt_fraction 0.25): 10-18 min of one
# core a run; the 56 runs of chain and search counted 21.9 core-hours by their wall times (longer
# than their CPU times where runs shared the cores). A rerun continues where it
# stopped. Don't run it in CI; campaigns/quick.yaml and ci.yaml are the small versions.
# (At dt_fraction 0.5, 2 of 28 full-scale runs blew up: docs/paper-comparison.md.)
#
# Campaign schema (ricecal.campaign; every key optional except target_aor_deg):
#   target_aor_deg        physical AOR, deg (HWR 32.38)
#   screening.runs        PB run count: multiple of 4, >= factors + 2 (default 20, the paper's)
#   screening.generator   cyclic (Plackett & Burman 1946 = Minitab = Table 4) or pyDOE3
#   screening.factors     screened factors, keys or X1..X9 (default all nine)
#   screening.ranges      {factor: [low, high]} natural -1/+1 levels (default Table 3)
#   screening.alpha       selection rule: p < alpha (default 0.05) ...
#   screening.top_k       ... or instead the k largest |effect|
#   screening.min_factors / max_factors   fill up by |effect| (stated) / keep the largest (2 / 3)
#   screening.significant fix the factors that go on (the PB is still run and reported)
#   steepest_ascent.steps path points (>= 3; default 6)
#   steepest_ascent.start / step   natural start and step per factor (Table 6); without step the
#                         path is derived from the PB effects (base_factor, base_step)
#   steepest_ascent.extend  steps the path may be continued by while its end is the closest to
#                         the target (default 6; 0: the paper's fixed path)
#   steepest_ascent.centre  the CCD's centre step: least_error (the paper's, Eq. 6) or monotone
#                         (nearest where an isotonic fit of the path's AOR crosses the target)
#   ccd.alpha / center / face   axial distance, centre points, circumscribed|inscribed|faced
#                         (default 0.5, 5, circumscribed: the paper's 13-run Table 8 layout)
#   choose.closest_to     pick the solution of model = target nearest these natural values
#                         (default: nearest the design centre); choose.solve_for: the factor solved for
#   verification.replicates / seeds   replicates at the chosen point, other seeds (primes > 10000)
#   jam_retry.max_taps    rerun a jammed run with this many taps (false: no retry); retry_failed
#   retry_unstable        run a blow-up once more at half its time step (default true)
#   folder                <output>/<folder>: the tables, figures and report (default campaign)
# Factors that a stage does not vary are held at the design's `factors:` (Table 3 means here).
name: dwr-multiview
output: ../../runs/dwr
sample:
  label: DWR
  grain: {length_mm: 5.59, width_mm: 2.61, thickness_mm: 1.88}
  spheres_per_grain: 7
fill_mass_g: 40.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50,
      cone_half_angle_deg: 30, top_diameter_mm: 80}
# restitution_rs pinned at the float midpoint of 0.3 and 0.6 (0.45 to 5e-17) that this file's records were run at, so they keep their identities
factors: {restitution_rs: 0.44999999999999996}            # held factors: Table 3 means, as in the paper
contact: {rolling_friction: cdt}
seeds: [1]
campaign:
  folder: campaign-multiview   # its tables and report beside the front-view campaign's on the shared store
  target_aor_deg: 33.46
  screening:                                                 # Table 4 layout, Table 3 levels
    runs: 20
    generator: cyclic
    alpha: 0.05
  # Table 6's start, and 3x its steps: along Table 6 LIGGGHTS' AOR rises at about a third of
  # EDEM's rate (docs/paper-comparison.md: slope 0.30 for DWR), and the DWR Table 6 path at the
  # paper's steps reached 32.2-32.8 deg at steps 5-6 (3 seeds each), short of 33.46: at the
  # paper's steps the path would not bracket the target. The path of rolling_rr leaves Table 3
  # (0.15) after step 4; the reports say so.
  steepest_ascent:
    steps: 6
    start: {friction_rr: 0.45, rolling_rr: 0.0}
    step: {friction_rr: 0.15, rolling_rr: 0.045}
    # As campaigns/hwr.yaml: the CCD's centre from a monotone fit of the path (here the same step 2
    # as the paper's least-error rule: the fit crosses 33.46 deg at step 2.47).
    # pinned at the step the front-view campaign's monotone fit chose (its path was measured on the
    # front view): the same CCD box, so its runs are the front-view campaign's, kept with their piles
    centre: 2
  ccd: {alpha: 0.5, center: 5}                               # Table 8 layout
  # The paper held friction_rr at its DWR value and solved for rolling_rr. LIGGGHTS' screening
  # moved rolling_rr and friction_rs instead (friction_rr is held at 0.7), so the chain keeps
  # friction_rs nearest its Table 3 mean, the steel value the paper used throughout, and solves
  # for rolling_rr (set before the CCD ran).
  choose: {closest_to: {friction_rs: 0.45}, solve_for: rolling_rr}
  verification: {replicates: 5, max_replicates: 15, refine: 1, futility: 0}
  # futility 0: its rounds ran before campaigns stopped adding seeds that could hardly settle the
  # interval (the default 0.05 would have stopped round 1 at 7 seeds, chance 4 %, and moved round 2's
  # point): they keep adding up to 15, so the runs on record are this file's
  # seeds are added two at a time while the 95 % interval of the mean reaches across an edge of the
  # 3 % criterion, up to 15; if 15 leave it there (the mean near an edge), the 15 runs join the
  # quadratic fit, the target is solved again and the new point verified the same way (beyond the paper)
  # the paper had 3; 5 narrow the interval of the mean; while its 95 % interval reaches across an
  # edge of the 3 % criterion, seeds are added two at a time up to 15
  jam_retry: {max_taps: 10}
  # PB run 17 blew up at dt 0.25 before campaigns retried blow-ups at half the step; retrying it
  # now would move the steepest-ascent path the campaign has run (its friction_rs step follows the
  # PB effects). It stays excluded, with the bounds table on its influence.
  retry_unstable: false
  # campaigns/dwr.yaml runs the adaptive search after the chain (strategy both, its adaptive:
  # section below, kept); this file runs the chain alone: `strategy: both` compares the two on
  # the multi-view AOR too (15 runs more).
  strategy: chain   # the adaptive search was compared with the chain on the front view (campaigns/dwr.yaml); here the chain alone
  adaptive:
    factors: {rolling_rr: [0.0, 0.225], friction_rs: [0.35, 0.586]}
    after_screening: true
    budget: 15                                               # simulations, verification included
    noise_sd: {aor_deg: 1.3}   # one 40 g run's front-AOR seed scatter: pooled sd over the Table 6
                               # path, 3 seeds a step (docs/paper-comparison/runs.csv)
