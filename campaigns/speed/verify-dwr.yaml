# The speed options judged at 40 g on the multi-view AOR: the DWR multi-view calibration's
# verification point (campaigns/multiview/dwr.yaml: friction_rr 0.7, rolling_rr 0.0619,
# friction_rs 0.4444) at its first five verification seeds. The default deck's runs are the
# verification's own (the same state points: nothing to rerun once the committed DWR records are
# restored into this file's store); `reuse fill` runs each seed from a shared fill made at the
# Table 3 mean frictions.
#   ricecal restore docs/calibration/dwr/runs campaigns/speed/verify-dwr.yaml
#   ricecal speed-check campaigns/speed/verify-dwr.yaml --options default "reuse fill" --ranks 1
# make speed-check-40g does both and puts the table and the new runs' records in docs/measurements/
# (~1.5 core-hours: five reuse-fill runs and their fills)
name: speed-verify-dwr
output: ../../runs/speed/verify-dwr   # its own store, the committed DWR records restored into it
sample:
  label: DWR
  grain: {length_mm: 5.59, width_mm: 2.61, thickness_mm: 1.88}
  spheres_per_grain: 7
fill_mass_g: 40.0
rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50,
      cone_half_angle_deg: 30, top_diameter_mm: 80}
factors: {rolling_rr: 0.061898704184, friction_rs: 0.4443588, restitution_rs: 0.45}   # as the verification runs recorded them
contact: {rolling_friction: cdt}
seeds: [10007, 10009, 10037, 10039, 10061]
