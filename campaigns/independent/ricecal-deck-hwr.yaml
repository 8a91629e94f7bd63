# ricecal's deck at the physics of the independent lab's mid-rig cases (`make diagnose-mid`: lab.py's
# BASE with friction_rr 0.5 and rolling_rr 0.015, near HWR's 40 g calibration, where this rig's
# funnel flows), to tell the clump's share of a two-deck difference from the rest of the deck:
#   python ../../campaigns/independent/lab.py null ../../runs/independent/mid9-null --spheres 9 (and the mid rig's flags)
#   ricecal predict ../../runs/independent/mid-null ../../runs/independent/mid9-null \
#       --design ricecal-deck-hwr.yaml --out ../../docs/independent/two-decks/hwr-point
# Nothing is fitted. Each recording gives the rig, fill mass, grain and kernel mass (the clump
# density is set so that one clump weighs one of the lab's kernels); the simulated piles are seen
# from 12 camera azimuths.
name: ricecal-deck-hwr
output: ../../runs/independent/ricecal
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 16.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 25,
      cone_half_angle_deg: 30, top_diameter_mm: 80, plate_radius_mm: 60}
factors: {friction_rr: 0.5, rolling_rr: 0.015}
contact: {rolling_friction: cdt}
seeds: [1, 2, 3]
diagnose:
  views: 12
