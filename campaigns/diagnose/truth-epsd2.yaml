# Proof case "outside the catalogue" of ricecal diagnose: another rolling-resistance law.
# Bench rig (~300 long-grain HWR clumps, 4.9 g, 15 mm outlet 20 mm above the plate), the base
# model's physics at friction_rr 0.6, rolling_rr 0.05 (Table 3 means otherwise). Three lab
# repeats (their own seeds). `ricecal synth truth-epsd2.yaml ../../runs/diagnose/rec-epsd2`
# Concealed: rolling friction by the epsd2 law (spring-dashpot torque) instead of cdt; no candidate is this.
name: diagnose-truth-epsd2
output: ../../runs/diagnose/truth
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 4.9
rig: {outlet_diameter_mm: 15, tube_length_mm: 10, outlet_height_mm: 20,
      cone_half_angle_deg: 30, top_diameter_mm: 60, plate_radius_mm: 60}
factors: {friction_rr: 0.6, rolling_rr: 0.05}
contact: {rolling_friction: epsd2}
simulation: {dt_fraction: 0.5, settle_velocity_mm_s: 2.0, max_settle_time_s: 1.5}
seeds: [101, 102, 103]
synth: {seed: 16}
