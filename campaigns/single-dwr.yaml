# One full-scale angle-of-repose run of Dongnong 429 white rice (DWR), as in the paper:
# 40 g poured through a funnel with a 50 mm tube and a 15 mm outlet 50 mm above a
# stainless-steel plate. Grain: Table 1 means; 7-sphere clump. Factors: Table 3 means.
name: single-dwr
output: ../runs/single-dwr
sample:
  label: DWR
  grain: {length_mm: 5.59, width_mm: 2.61, thickness_mm: 1.88}
  spheres_per_grain: 7
fill_mass_g: 40.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50,
      cone_half_angle_deg: 30, top_diameter_mm: 80}
factors: {}          # all nine at the Table 3 means
contact: {rolling_friction: cdt}
# simulation: the defaults (dt_fraction 0.25 of the smallest sphere's Rayleigh time)
seeds: [1]
