# Check recording for proof case "wall": the truth of truth-wall.yaml, the same rice and
# physics, poured at 7.5 g (~460 clumps) instead of 4.9 g, other repeat seeds. diagnose never fits it:
# `ricecal diagnose rec-wall --design design.yaml --check rec-wall-check` predicts it with the calibrated
# base model and with the recalibrated one.
# Concealed: rice-steel friction 0.9 in the funnel and gate (the plate stays 0.45).
name: diagnose-truth-wall-check
output: ../../runs/diagnose/truth
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 7.5
rig: {outlet_diameter_mm: 15, tube_length_mm: 10, outlet_height_mm: 20,
      cone_half_angle_deg: 30, top_diameter_mm: 60, plate_radius_mm: 60}
factors: {friction_rr: 0.6, rolling_rr: 0.05, friction_rs: 0.9}
contact: {rolling_friction: cdt, plate_friction: 0.45}
simulation: {dt_fraction: 0.5, settle_velocity_mm_s: 2.0, max_settle_time_s: 1.5}
seeds: [201, 202, 203]
synth: {seed: 214}
