# BAD: the photo it lists is not in the folder
sample: HWR
grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
fill_mass_g: 40.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50}
camera: {view: front, mm_per_px: 0.125}
photos: [photos/repeat1.png]
