# Proof of several targets at 40 g: the committed HWR chain (screening, path and CCD of
# campaigns/hwr.yaml, their runs in docs/calibration/hwr/runs) calibrated on a recording of a
# concealed truth (campaigns/proof/hwr-truth.yaml, 3 repeats: photographs and balance curves)
# with the AOR, the discharge rate and the pile height as targets. No new CCD run: the path's
# centre is pinned to the committed CCD's step. The verification runs five seeds at the joint
# solution. `make proof-targets-hwr` synthesises the recording, runs this file and reports to
# docs/proof/hwr/ with the truth beside the answer.
name: proof-hwr-targets
output: ../../runs/proof/hwr   # its own store: the committed HWR records are restored into it, so it runs beside campaigns/multiview/hwr.yaml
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
  response: aor_deg        # the recording's photographs are front views, as the committed CCD's runs were measured
  folder: campaign-proof   # beside campaigns/hwr.yaml's campaign on the same store
  targets:                 # the concealed truth's recording (ricecal synth campaigns/proof/hwr-truth.yaml)
    recording: ../../docs/proof/hwr/recording
    aor_deg: recording
    discharge_rate_g_s: recording
    pile_height_mm: recording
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
    centre: 2              # the committed CCD (steps 1-3 of the path): no new CCD run
  ccd: {alpha: 0.5, center: 5}                               # Table 8 layout
  # The paper held friction_rr at its HWR value and solved for rolling_rr; where LIGGGHTS'
  # screening picks friction_rs instead, the rule keeps friction_rs nearest its Table 3 mean (the
  # steel value the paper used throughout). A rule naming a factor the CCD does not vary is
  # ignored and the report says so.
  choose: {closest_to: {friction_rr: 0.5, friction_rs: 0.45}, solve_for: rolling_rr}
  verification: {replicates: 5}
  jam_retry: {max_taps: 10}
