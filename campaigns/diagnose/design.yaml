# ricecal diagnose design for the bench-rig proof cases:
#   ricecal diagnose ../../runs/diagnose/rec-<case> --design design.yaml --out ../../docs/diagnose/<case>
# The recording gives the rig, fill mass and grain; this file the base physics (Table 3 means, cdt,
# no cohesion, the plate as the funnel's steel, the mean grain), the simulation seeds (3 per
# setting) and what is calibrated: friction_rr and rolling_rr to the recorded AOR and discharge rate.
name: diagnose-bench
output: ../../runs/diagnose/sim
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 4.9
rig: {outlet_diameter_mm: 15, tube_length_mm: 10, outlet_height_mm: 20,
      cone_half_angle_deg: 30, top_diameter_mm: 60, plate_radius_mm: 60}
factors: {}
contact: {rolling_friction: cdt}
simulation: {dt_fraction: 0.5, settle_velocity_mm_s: 2.0, max_settle_time_s: 1.5}
seeds: [1, 2, 3]
diagnose:
  factors: {friction_rr: [0.45, 0.75], rolling_rr: [0.02, 0.08]}
  responses: [aor_deg, discharge_rate_g_s]
  held_out: [profile]
  design_seeds: 2
  probe_seeds: 2     # the committed bench reports were made with two seeds a probe (the default is now one)
  # where a diagnosis probes no candidate (the base model fits), what this rig can see comes from the
  # bench's null case with every candidate probed (make diagnose-detect-bench)
  detection_from: ../../docs/diagnose/null/diagnosis.json
