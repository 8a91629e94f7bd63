# Check recording for proof case "cohesion": the truth of truth-cohesion.yaml, the same rice and
# physics, poured at 7.5 g (~460 clumps) instead of 4.9 g, other repeat seeds. diagnose never fits it:
# `ricecal diagnose rec-cohesion --design design.yaml --check rec-cohesion-check` predicts it with the calibrated
# base model and with the recalibrated one.
# Concealed: sjkr cohesion 20 kJ/m^3, rice-rice and rice-steel.
name: diagnose-truth-cohesion-check
output: ../../runs/diagnose/truth
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 7.5
rig: {outlet_diameter_mm: 15, tube_length_mm: 10, outlet_height_mm: 20,
      cone_half_angle_deg: 30, top_diameter_mm: 60, plate_radius_mm: 60}
factors: {friction_rr: 0.6, rolling_rr: 0.05}
contact: {rolling_friction: cdt, cohesion: sjkr, cohesion_energy_density_rr: 20000, cohesion_energy_density_rs: 20000}
simulation: {dt_fraction: 0.5, settle_velocity_mm_s: 2.0, max_settle_time_s: 1.5}
seeds: [201, 202, 203]
synth: {seed: 212}
