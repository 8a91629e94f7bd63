# The calibration chain at small scale: a mid-size rig (6 g of long-grain HWR clumps, ~370
# grains, 15 mm outlet 20 mm above the plate) and a shortened chain: PB-12 on all nine Table 3
# factors, a 4-step path derived from the PB effects, a 10-run CCD (the paper's alpha 0.5,
# 2 centre points), 3 verification replicates; one seed per design point. Budget: <= 30 min
# on 2 cores. A pile of a few hundred grains is not the paper's 40 g pile: its AOR is lower
# than the physical one over the Table 3 ranges, so the chain may report that the response
# surface does not reach the target (it then verifies at the closest approach and says so).
name: campaign-quick
output: ../runs/campaign-quick
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 6.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 20, outlet_height_mm: 20,
      cone_half_angle_deg: 30, top_diameter_mm: 60, plate_radius_mm: 70}
factors: {}            # held factors: Table 3 means
contact: {rolling_friction: cdt}
simulation: {dt_fraction: 0.25, settle_velocity_mm_s: 2.0, max_settle_time_s: 1.5}
seeds: [1]
campaign:
  target_aor_deg: 32.38              # HWR, physical (the paper)
  screening:                         # cyclic PB-12 on all nine factors, Table 3 levels except X3,
    runs: 12                         # kept at [2.1, 3.75] MPa as measured on 2026-12-12 (the deck
    alpha: 0.05                      # then lacked 'soft_particles yes', needed for E < 5 MPa)
    max_factors: 2
    ranges: {X3: [2.1, 3.75]}
  steepest_ascent: {steps: 4}        # derived: the base factor crosses its Table 3 range
  ccd: {alpha: 0.5, center: 2}
  verification: {replicates: 3}
  jam_retry: {max_taps: 8}
