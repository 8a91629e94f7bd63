# The whole calibration chain on the small CI rig (campaigns/test-small.yaml: ~147 long-grain
# clumps, outlet 12 mm above the plate): PB -> steepest ascent -> CCD -> target -> verification.
# It checks the pipeline, not the paper's physics: piles this small are a few grains high, their
# AOR is low (about 6-15 deg over the Table 3 friction ranges) and noisy (seed spread ~1.5 deg).
# Budget: <= 10 min on 2 cores (8 + 3 + 9 + 2 runs, two of the CCD corners are ascent steps), plus the
# adaptive mode side by side (strategy: both; <= 10 more runs).
name: campaign-ci
output: ../runs/campaign-ci
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 2.4
rig: {outlet_diameter_mm: 15, tube_length_mm: 10, outlet_height_mm: 12,
      cone_half_angle_deg: 30, top_diameter_mm: 60, plate_radius_mm: 60}
factors: {}            # base values of every factor a stage does not vary: Table 3 means
contact: {rolling_friction: cdt}
simulation: {dt_fraction: 0.25, settle_velocity_mm_s: 2.0, max_settle_time_s: 1.5}
seeds: [1]             # one seed per design point (the response is the mean over these seeds)
campaign:
  # A pipeline target inside the small rig's reach -- NOT a physical measurement (HWR is 32.38).
  target_aor_deg: 11.0
  screening:
    runs: 8                          # cyclic PB-8: 4 factors leave 3 residual df
    factors: [friction_rr, rolling_rr, friction_rs, rolling_rs]   # ranges: Table 3
    alpha: 0.05                      # p < 0.05; filled up to 2 factors by |effect| (stated)
    min_factors: 2
    max_factors: 2                   # a 2-factor CCD keeps the run count small
  steepest_ascent: {steps: 3}        # derived from the PB effects: low corner -> high corner
  ccd: {alpha: 0.5, center: 1}       # the paper's axial distance, one centre point
  verification: {replicates: 2}      # seeds 10007, 10009 (the stages use seed 1)
  jam_retry: {max_taps: 6}
  strategy: both                     # the chain, then the adaptive mode; one report compares them
  adaptive:
    factors: {friction_rr: null, rolling_rr: null}     # Table 3 ranges (X5, X6)
    # A synthetic lab, not a measurement: the mean discharge rate of 3 seeds (20011, 20021, 20023)
    # simulated on this rig at friction_rr 0.65, rolling_rr 0.05 (26.09 g/s, sd 0.60; AOR 11.45, sd 2.65).
    second_response: {key: discharge_rate_g_s, target: 26.1, tolerance_pct: 5}
    budget: 10                       # CI: 5 start points + search + 2 verification runs
    initial: 5
