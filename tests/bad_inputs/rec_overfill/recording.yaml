# BAD: the balance weighed 80 g of a 40 g fill: contradicts fill_mass_g
sample: HWR
grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
fill_mass_g: 40.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50}
camera: {view: front, mm_per_px: 0.125}
photos: [../photos/plate_no_pile.png]
discharge: [repeat1.csv]
