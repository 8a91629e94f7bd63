# The paper's chain and the adaptive mode side by side on a pile that scatters less than the
# 3 % criterion: 16 g of long-grain HWR (~980 clumps) through the paper's funnel
# 25 mm above the plate, calibrated on the azimuth-averaged AOR. The targets are a synthetic
# lab whose answer is known: the three seeds of campaigns/timestep/mid-dt050.yaml (friction_rr
# 0.5, rolling_rr 0.0146, Table 3 means otherwise; measured 2026-12-12 with the morning's deck):
# azimuth-averaged AOR 27.84, 26.49, 27.37 deg (mean 27.23, sd 0.68), discharge rate 16.76,
# 13.80, 17.10 g/s (mean 15.89, sd 1.81).
# Not yet run: ~40 runs of 3-5 min, about 1.5 h on 2 cores (`ricecal run` resumes).
name: compare-mid-both
output: ../../runs/compare/mid-both
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 16.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 25,
      cone_half_angle_deg: 30, top_diameter_mm: 80}
factors: {}            # held factors: Table 3 means
contact: {rolling_friction: cdt}
simulation: {dt_fraction: 0.5}   # the time step these runs were made with (the default was 0.5 until 2026-12-13)
seeds: [1]
campaign:
  target_aor_deg: 27.23
  response: aor_azimuthal_deg
  screening:
    runs: 8
    factors: [friction_rr, rolling_rr, friction_rs, rolling_rs]
    ranges: {X5: [0.4, 0.7], X6: [0.0, 0.06]}   # above 0.7 the 15 mm outlet jams (measured)
    min_factors: 2
    max_factors: 2
  steepest_ascent: {steps: 4}
  ccd: {alpha: 0.5, center: 2}
  verification: {replicates: 3}
  jam_retry: {max_taps: 6}
  strategy: both
  adaptive:
    factors: {friction_rr: [0.4, 0.7], rolling_rr: [0.0, 0.06]}
    second_response: {key: discharge_rate_g_s, target: 15.89, tolerance_pct: 10}
    budget: 15
    noise_sd: {aor_deg: 0.68, discharge_rate_g_s: 1.81}   # the seed sd of the synthetic lab's 3 runs
