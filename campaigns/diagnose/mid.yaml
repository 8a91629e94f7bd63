# ricecal diagnose design for the 16 g mid rig, where the observables speak: the pile stands at
# about 23-30 deg and the flow through the 15 mm outlet has a steady phase (the rig of
# campaigns/speed/mid.yaml: a 50 mm tube, the outlet 25 mm above the plate, an 80 mm funnel top).
#   make diagnose-mid   (the independent lab's recordings at this rig, each diagnosed with this file:
#   ricecal diagnose runs/independent/mid-<case> --design campaigns/diagnose/mid.yaml --out docs/diagnose/mid-<case>)
# The recording gives the rig, fill mass and grain; this file the base physics (Table 3 means, cdt,
# no cohesion, the plate as the funnel's steel), the simulation seeds and what is calibrated:
# friction_rr and rolling_rr to the recorded AOR and the outlet's steady discharge rate, in a box
# around HWR's 40 g calibration (friction_rr 0.50, rolling_rr 0.015), where this rig's funnel flows.
# Every simulated pile is measured from 12 camera azimuths (the lab's photographs each come from
# one); probes and modelled settings run at one seed, a second only for candidates left tied. Every
# candidate is probed even when the base model fits: each report says what this rig can see.
# Recordings of one rig, rice and fill diagnosed into the same output share the calibration
# design's runs (the same state points).
name: diagnose-mid
output: ../../runs/diagnose/mid
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 16.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 25,
      cone_half_angle_deg: 30, top_diameter_mm: 80, plate_radius_mm: 60}
factors: {}
contact: {rolling_friction: cdt}
seeds: [1, 2, 3]
diagnose:
  factors: {friction_rr: [0.35, 0.65], rolling_rr: [0.005, 0.045]}
  responses: [aor_deg, discharge_steady_rate_g_s]
  held_out: [profile, discharge_startup_mass_g]
  design_seeds: 2
  probe_seeds: 1
  tie_seeds: 2
  views: 12
  attribute_always: true     # every candidate probed, so that every verdict says what this rig can see
