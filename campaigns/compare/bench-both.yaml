# The paper's chain and the adaptive mode side by side on one campaign, on the
# bench rig (~300 long-grain HWR clumps, 15 mm outlet 20 mm above the plate, dt 0.5 of the
# Rayleigh time). The targets are a synthetic lab (campaigns/compare/truth-bench.yaml): the means
# of three seeds at friction_rr 0.6, rolling_rr 0.05, Table 3 means otherwise, so the true
# answer is known. Measured there: AOR 17.78 deg (sd 2.10 over seeds), discharge rate
# 14.55 g/s (sd 1.56). A pile this small scatters more than the 3 % AOR criterion
# (one run's sd is 12 % of the AOR), so neither strategy can be expected to verify within 3 %;
# the comparison is the simulation count and how close each gets.
name: compare-bench-both
output: ../../runs/compare/bench-both
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 4.9
rig: {outlet_diameter_mm: 15, tube_length_mm: 10, outlet_height_mm: 20,
      cone_half_angle_deg: 30, top_diameter_mm: 60, plate_radius_mm: 60}
factors: {}            # held factors: Table 3 means
contact: {rolling_friction: cdt}
simulation: {dt_fraction: 0.5, settle_velocity_mm_s: 2.0, max_settle_time_s: 1.5}
seeds: [1]
campaign:
  target_aor_deg: 17.78
  screening:
    runs: 8
    factors: [friction_rr, rolling_rr, friction_rs, rolling_rs]   # ranges: Table 3
    min_factors: 2
    max_factors: 2
  steepest_ascent: {steps: 4}
  ccd: {alpha: 0.5, center: 2}
  verification: {replicates: 3}      # seeds 10007, 10009, 10037
  jam_retry: {max_taps: 6}
  strategy: both
  adaptive:
    factors: {friction_rr: null, rolling_rr: null}     # Table 3 ranges
    second_response: {key: discharge_rate_g_s, target: 14.55, tolerance_pct: 10}   # its seed sd is 10.7 %
    budget: 15
