# One full-scale angle-of-repose run of Huanghuazhan white rice (HWR), as in the paper:
# 40 g poured through a funnel with a 50 mm tube and a 15 mm outlet 50 mm above a
# stainless-steel plate. Grain: Table 1 means; 9-sphere clump. Factors: Table 3 means.
name: single-hwr
output: ../runs/single-hwr
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 40.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50,
      cone_half_angle_deg: 30, top_diameter_mm: 80}
factors: {}          # all nine at the Table 3 means
contact: {rolling_friction: cdt}
# simulation: the defaults (dt_fraction 0.25 of the smallest sphere's Rayleigh time)
seeds: [1]
