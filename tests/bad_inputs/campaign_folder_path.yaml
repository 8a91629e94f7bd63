# BAD: campaign.folder a path out of the output folder
name: test-small
output: out
sample:
  label: HWR
  grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}
  spheres_per_grain: 9
fill_mass_g: 2.4
rig: {outlet_diameter_mm: 15, tube_length_mm: 10, outlet_height_mm: 12,
      cone_half_angle_deg: 30, top_diameter_mm: 60, plate_radius_mm: 60}
factors: {friction_rr: 0.8, rolling_rr: 0.3, friction_rs: 0.55, rolling_rs: 0.3}
contact: {rolling_friction: cdt}
simulation: {dt_fraction: 0.25, settle_velocity_mm_s: 2.0, max_settle_time_s: 1.5}
seeds: [1, 7]
campaign: {target_aor_deg: 32.38, folder: ../shared-report}
