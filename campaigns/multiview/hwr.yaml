# The HWR calibration at 40 g on the multi-view AOR (campaign.response's default): the front
# photograph's flank fit from 12 camera azimuths over 180 deg, averaged, which removes most of the
# seed scatter a single front view carries (where the camera stands). It is campaigns/hwr.yaml with
# the multi-view response: the same run store and the same state points, so its screening and path
# are the front-view campaign's runs (measured before the multi-view AOR existed, they count with
# their front view: the stage tables say so in response_from), and its CCD and verification runs
# are the same runs again, kept with their piles. Its report goes to runs/hwr/campaign-multiview/;
# the records to docs/calibration/hwr/multiview/ (make calibration-records).
#   ricecal run campaigns/multiview/hwr.yaml
#
# The paper's calibration chain for Huanghuazhan white rice (HWR) at full scale: 40 g through a
# funnel with a 50 mm tube and a 15 mm outlet 50 mm above a stainless-steel plate; grain: Table 1
# means, 9-sphere clump. The chain is 20 + 6 + 13 + 5 runs (fewer
# when CCD points coincide with path steps) and up to 10 refinement runs. Measured in the committed
# campaign (docs/calibration/hwr/runs.csv, time step dt_fraction 0.25): 15-91 min of one core a
# run (median 28; the long ones are the screening's high-friction runs, where the grains hang up
# in the outlet and the funnel is tapped), 23.9 core-hours for the chain: ~12 h on 2 cores. A rerun
# continues where it stopped. Don't run it in CI; campaigns/quick.yaml and ci.yaml are the small
# versions. (At dt_fraction 0.5, 2 of 28 full-scale runs blew up: docs/paper-comparison.md.)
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
#   verification.refine   rounds after a missed verification (or one whose interval max_replicates
#                         seeds leave across an edge): its runs join the quadratic fit, the target is
#                         solved again and verified on new seeds (beyond the paper; default 0)
#   jam_retry.max_taps    rerun a jammed run with this many taps (false: no retry); retry_failed
#   retry_unstable        run a blow-up once more at half its time step (default true)
#   folder                <output>/<folder>: the tables, figures and report (default campaign)
# Factors that a stage does not vary are held at the design's `factors:` (Table 3 means here).
name: hwr-multiview
output: ../../runs/hwr
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 40.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50,
      cone_half_angle_deg: 30, top_diameter_mm: 80}
# restitution_rs pinned at the float midpoint of 0.3 and 0.6 (0.45 to 5e-17) that this file's records were run at, so they keep their identities
factors: {restitution_rs: 0.44999999999999996}            # held factors: Table 3 means, as in the paper
contact: {rolling_friction: cdt}
seeds: [1]
campaign:
  folder: campaign-multiview   # its tables and report beside the front-view campaign's on the shared store
  target_aor_deg: 32.38
  screening:                                                 # Table 4 layout, Table 3 levels
    runs: 20
    generator: cyclic
    alpha: 0.05
    # The screening found X5, X6 (as the paper) and density X2 (p 0.041, effect -2.0 deg). Density
    # is a measured property of the kernel, not a contact parameter to tune: the chain goes on
    # with the paper's two frictions and holds density at its Table 3 mean (1450 kg/m^3).
    significant: [friction_rr, rolling_rr]
  steepest_ascent:                                           # Table 6
    steps: 6
    start: {friction_rr: 0.45, rolling_rr: 0.0}
    step: {friction_rr: 0.05, rolling_rr: 0.015}
    # The CCD's centre from a monotone fit of the path's single runs, not its step of least error
    # (set after the first CCD, centred by that rule on step 3, missed its verification by +6.18 %:
    # campaigns/archive/hwr-first-ccd.yaml). One run a step scatters ~1.9 deg against a rise of
    # ~1.1 deg a step; the fit crosses 32.38 deg at step 1.76: the CCD spans steps 1-3.
    # pinned at the step the front-view campaign's monotone fit chose (its path was measured on the
    # front view): the same CCD box, so its runs are the front-view campaign's, kept with their piles
    centre: 2
  ccd: {alpha: 0.5, center: 5}                               # Table 8 layout
  # The paper held friction_rr at its HWR value and solved for rolling_rr; where LIGGGHTS'
  # screening picks friction_rs instead, the rule keeps friction_rs nearest its Table 3 mean (the
  # steel value the paper used throughout). A rule naming a factor the CCD does not vary is
  # ignored and the report says so.
  choose: {closest_to: {friction_rr: 0.5, friction_rs: 0.45}, solve_for: rolling_rr}
  verification: {replicates: 5, refine: 2, max_replicates: 15, futility: 0.05}
  # the paper had 3; 5 narrow the interval of the mean; while its 95 % interval reaches across an
  # edge of the 3 % criterion, seeds are added two at a time up to 15, unless the chance that the
  # seeds left settle it is below 5 % (the mean too near an edge: the DWR verification added 8
  # seeds after that chance had fallen to 4 %); a miss, or an interval left across an edge, is
  # refined up to twice (beyond the paper), each round on its own block of 15 seeds
  jam_retry: {max_taps: 10}
