sample: HWR
grain:
  length_mm: 6.83
  width_mm: 1.98
  thickness_mm: 1.7
fill_mass_g: 16.0
rig:
  outlet_diameter_mm: 15.0
  tube_length_mm: 50.0
  outlet_height_mm: 25.0
  cone_half_angle_deg: 30.0
  top_diameter_mm: 80.0
  plate_radius_mm: 60.0
camera:
  view: front
  mm_per_px: 0.1
photos:
- photos/repeat1.jpg
- photos/repeat2.jpg
- photos/repeat3.jpg
discharge:
- discharge/repeat1.csv
- discharge/repeat2.csv
- discharge/repeat3.csv
thousand_kernel_weight_g: 16.9
gate: unknown
balance:
  weighs: plate
