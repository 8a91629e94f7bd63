# One verification run of ricecal's calibrated DWR point, as the campaign dwr.yaml ran it.
#   ricecal run DWR-verify.yaml
# reruns seed 10141 (run 14c8e43b01317220); on the same LIGGGHTS it gives the recorded angle to the last digit.
# The verification's runs: seed 10141: 33.02 deg, seed 10151: 33.56 deg, seed 10159: 32.07 deg, seed 10163: 30.86 deg, seed 10169: 33.50 deg, seed 10177: 32.63 deg, seed 10181: 32.23 deg, seed 10193: 33.25 deg, seed 10211: 33.53 deg, seed 10223: 32.90 deg, seed 10243: 33.49 deg, seed 10247: 33.54 deg, seed 10253: 31.93 deg, seed 10259: 33.75 deg, seed 10267: 32.37 deg.
# Another seed of that list (seeds: [...]) reruns that run; any other seed is a new replicate.
name: dwr-verify
output: runs
sample:
  label: DWR
  grain: {length_mm: 5.59, width_mm: 2.61, thickness_mm: 1.88}
  spheres_per_grain: 7
fill_mass_g: 40.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50, cone_half_angle_deg: 30, top_diameter_mm: 80}
contact: {rolling_friction: cdt}
factors: {poisson_ratio: 0.25, density_kg_m3: 1450.0, shear_modulus_mpa: 2.375, restitution_rr: 0.4, friction_rr: 0.7,
  rolling_rr: 0.075812801287, restitution_rs: 0.45, friction_rs: 0.4443588, rolling_rs: 0.055}
seeds: [10141]
