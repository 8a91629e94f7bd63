# The bad-input corpus. tests/test_bad_inputs.py copies this folder to a temporary one, puts a
# finished small-rig run (seed 1) into its out/ folder, runs `ricecal <command>` in a subprocess and
# checks: the exit code, exactly one stderr line starting "ricecal: " that contains `expect`, no
# traceback, and that no file already there (the finished run, results.csv, this corpus) changed.
#
#   name     test id
#   file     the bad input, relative to this folder; {file} below is its path
#   command  arguments of `ricecal`; {here} is (the copy of) this folder
#   env      extra environment variables ({here} and {file} substituted)
#   exit     2 bad input, 3 failed run
#   expect   substring of the "ricecal: " line that names the problem's key or file
#   done_before  the finished seed-1 run must be reported "(done before)" (runs that got to LIGGGHTS)
#   requires module that must be importable, else the case is skipped (e.g. ricecal.measure)
#   xfail    a known defect: why (the case documents it until fixed)
#
# Regenerate the binary files (garbage, photos, broken dumps) with make_corpus.py.
- name: empty-file
  file: empty.yaml
  command: [run, '{file}']
  exit: 2
  expect: (top level)

- name: comments-only
  file: comments_only.yaml
  command: [run, '{file}']
  exit: 2
  expect: (top level)

- name: top-level-list
  file: top_level_list.yaml
  command: [run, '{file}']
  exit: 2
  expect: a design must be a YAML mapping

- name: malformed-bracket
  file: malformed_bracket.yaml
  command: [run, '{file}']
  exit: 2
  expect: malformed YAML at line 15

- name: json-trailing-comma
  file: not_yaml_json_like.yaml
  command: [run, '{file}']
  exit: 2
  expect: malformed YAML at line 2

- name: tab-indent
  file: tab_indent.yaml
  command: [run, '{file}']
  exit: 2
  expect: malformed YAML at line 5

- name: binary-garbage
  file: binary_garbage.yaml
  command: [run, '{file}']
  exit: 2
  expect: is it a UTF-8 text file

- name: duplicate-key
  file: duplicate_key.yaml
  command: [run, '{file}']
  exit: 2
  expect: duplicate key 'factors'

- name: unknown-top-key
  file: unknown_top_key.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'sedes: unknown key'

- name: unknown-factor-symbol
  file: unknown_factor_symbol.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'factors.X10: unknown factor'

- name: unknown-sample-key
  file: unknown_sample_key.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'sample.colour: unknown key'

- name: unknown-simulation-key
  file: unknown_simulation_key.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'simulation.timestep: unknown key'

- name: unknown-rig-key
  file: unknown_rig_key.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'rig.outlet_diam_mm: unknown key'

- name: factor-as-string
  file: factor_as_string.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'factors.friction_rr: must be a number'

- name: factor-bool
  file: factor_bool.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'factors.rolling_rr: must be a number'

- name: factor-out-of-range
  file: factor_out_of_range.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'factors.restitution_rr: 1.5 is outside'

- name: factor-nan
  file: factor_nan.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'factors.poisson_ratio: must be finite'

- name: factor-inf
  file: factor_inf.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'factors.shear_modulus_mpa: must be finite'

- name: factor-poisson-half
  file: factor_poisson_half.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'factors.poisson_ratio: 0.5 is outside'

- name: runs-override-out-of-range
  file: runs_override_out_of_range.yaml
  command: [run, '{file}']
  exit: 2
  expect: runs[1].friction_rs

- name: runs-not-a-list
  file: runs_not_a_list.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'runs: must be a non-empty list'

- name: seeds-float
  file: seeds_float.yaml
  command: [run, '{file}']
  exit: 2
  expect: seeds[1]

- name: seeds-negative
  file: seeds_negative.yaml
  command: [run, '{file}']
  exit: 2
  expect: seeds[0]

- name: seeds-empty
  file: seeds_empty.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'seeds: must be a non-empty list'

- name: fill-mass-zero
  file: fill_mass_zero.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'fill_mass_g: must lie in'

- name: fill-mass-with-unit
  file: fill_mass_units.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'fill_mass_g: must be a number'

- name: rig-top-below-outlet
  file: rig_top_below_outlet.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'rig.top_diameter_mm: must be larger'

- name: rig-segments-fraction
  file: rig_segments_fraction.yaml
  command: [run, '{file}']
  exit: 2
  expect: rig.n_segments

- name: rig-too-small-for-grains
  file: rig_top_too_small_for_grains.yaml
  command: [run, '{file}']
  exit: 2
  expect: rig.top_diameter_mm = 13 is too small

- name: grain-missing-thickness
  file: grain_missing_thickness.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'sample.grain.thickness_mm: is required'

- name: grain-and-csv
  file: sample_grain_and_csv.yaml
  command: [run, '{file}']
  exit: 2
  expect: give exactly one of sample.grain

- name: contact-model-typo
  file: contact_model_typo.yaml
  command: [run, '{file}']
  exit: 2
  expect: contact.rolling_friction

- name: write-vtk-string
  file: write_vtk_string.yaml
  command: [run, '{file}']
  exit: 2
  expect: simulation.write_vtk

- name: post-window-reversed
  file: post_window_reversed.yaml
  command: [run, '{file}']
  exit: 2
  expect: post.window

- name: jam-max-taps-negative
  file: jam_max_taps_negative.yaml
  command: [run, '{file}']
  exit: 2
  expect: jam.max_taps

- name: output-is-a-file
  file: output_is_a_file.yaml
  command: [run, '{file}']
  exit: 2
  expect: small_rig.yaml exists and is not a folder

- name: output-nul
  file: output_nul.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'output: must be a folder path without control characters'

- name: grains-csv-missing
  file: grains_missing.yaml
  command: [run, '{file}']
  exit: 2
  expect: csv/no_such_file.csv does not exist

- name: grains-csv-folder
  file: grains_folder.yaml
  command: [run, '{file}']
  exit: 2
  expect: csv is a folder, not a CSV file

- name: grains-csv-empty
  file: grains_empty.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'csv/empty.csv: the grain CSV is empty'

- name: grains-csv-header-only
  file: grains_header_only.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'csv/header_only.csv: 0 grain(s)'

- name: grains-csv-one-grain
  file: grains_one_grain.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'csv/one_grain.csv: 1 grain(s)'

- name: grains-csv-non-numeric
  file: grains_non_numeric.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'csv/non_numeric.csv: column ''width_mm'', data row 3'

- name: grains-csv-no-header
  file: grains_no_header.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'csv/no_header.csv: no column ''length_mm'''

- name: grains-csv-swapped
  file: grains_swapped_columns.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'csv/swapped_columns.csv: column ''length_mm'' is not the longest'

- name: grains-csv-binary
  file: grains_binary.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'csv/binary.csv: cannot be read as CSV'

- name: inject-label-newline
  file: inject_label_newline.yaml
  command: [run, '{file}']
  exit: 2
  expect: sample.label

- name: inject-label-variable
  file: inject_label_variable.yaml
  command: [run, '{file}']
  exit: 2
  expect: sample.label

- name: inject-label-ampersand
  file: inject_label_ampersand.yaml
  command: [run, '{file}']
  exit: 2
  expect: sample.label

- name: inject-label-unicode
  file: inject_label_unicode.yaml
  command: [run, '{file}']
  exit: 2
  expect: sample.label

- name: inject-name
  file: inject_name_shell.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'name: must be a name'

- name: inject-contact-model
  file: inject_contact_model.yaml
  command: [run, '{file}']
  exit: 2
  expect: contact.rolling_friction

- name: inject-cohesion-model
  file: inject_cohesion_model.yaml
  command: [run, '{file}']
  exit: 2
  expect: contact.cohesion

- name: inject-plate-material
  file: inject_plate_material.yaml
  command: [run, '{file}']
  exit: 2
  expect: rig.plate

- name: inject-factor-text
  file: inject_factor_text.yaml
  command: [run, '{file}']
  exit: 2
  expect: factors.friction_rr

- name: inject-factor-variable
  file: inject_factor_variable.yaml
  command: [run, '{file}']
  exit: 2
  expect: factors.friction_rs

- name: inject-output-newline
  file: inject_output_newline.yaml
  command: [run, '{file}']
  exit: 2
  expect: 'output: must be a folder path'

- name: inject-grains-csv-newline
  file: inject_grains_csv_newline.yaml
  command: [run, '{file}']
  exit: 2
  expect: sample.grains_csv

- name: inject-seed-text
  file: inject_seed_text.yaml
  command: [run, '{file}']
  exit: 2
  expect: seeds[0]

- name: inject-campaign-text
  file: inject_campaign_text.yaml
  command: [run, '{file}']
  exit: 2
  expect: campaign

- name: workers-zero
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml', --workers, '0']
  exit: 2
  expect: --workers must be a whole number >= 1

- name: timeout-negative
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml', --timeout, '-5']
  exit: 2
  expect: --timeout must be a positive number

- name: timeout-nan
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml', --timeout, nan]
  exit: 2
  expect: --timeout must be a positive number

- name: env-workers-zero
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml']
  env: {RICECAL_WORKERS: '0'}
  exit: 2
  expect: RICECAL_WORKERS

- name: env-liggghts-blank
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml']
  env: {RICECAL_LIGGGHTS: '   '}
  exit: 2
  expect: 'RICECAL_LIGGGHTS: is empty'

- name: env-liggghts-unbalanced-quote
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml']
  env: {RICECAL_LIGGGHTS: liggghts "}
  exit: 2
  expect: 'RICECAL_LIGGGHTS: cannot be split into words (No closing quotation): check its quotes'

- name: env-site-missing
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml']
  env: {RICECAL_SITE: '{here}/site/no_such_site.yaml'}
  exit: 2
  expect: RICECAL_SITE

- name: site-unknown-key
  file: site/unknown_key.yaml
  command: [run, '{here}/small_rig.yaml']
  env: {RICECAL_SITE: '{file}'}
  exit: 2
  expect: 'liggghts_path: unknown site key'

- name: site-workers-text
  file: site/workers_text.yaml
  command: [run, '{here}/small_rig.yaml']
  env: {RICECAL_SITE: '{file}'}
  exit: 2
  expect: 'workers: must be a whole number'

- name: site-malformed
  file: site/malformed.yaml
  command: [run, '{here}/small_rig.yaml']
  env: {RICECAL_SITE: '{file}'}
  exit: 2
  expect: site/malformed.yaml

- name: liggghts-missing
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: /nonexistent/liggghts}
  exit: 3
  expect: "'/nonexistent/liggghts' (from environment variable RICECAL_LIGGGHTS) not found"

- name: liggghts-missing-behind-mpirun
  file: small_rig.yaml
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: mpirun -np 1 /nonexistent/liggghts}
  exit: 3
  expect: mpirun -np 1 /nonexistent/liggghts

- name: liggghts-not-executable
  file: engines/not_executable
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{file}'}
  exit: 3
  expect: engines/not_executable

- name: liggghts-is-a-folder
  file: engines
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{file}'}
  exit: 3
  expect: engines' (from

- name: liggghts-error
  file: engines/fails_with_error
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{file}'}
  exit: 3
  expect: 'ERROR: Illegal fix mesh/surface command'
  done_before: true

- name: liggghts-segfault
  file: engines/crashes
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{file}'}
  exit: 3
  expect: LIGGGHTS exited with code -11
  done_before: true

- name: liggghts-hangs
  file: engines/hangs
  command: [run, '{here}/small_rig.yaml', --no-progress, --timeout, '1']
  env: {RICECAL_LIGGGHTS: '{file}'}
  exit: 3
  expect: exceeded the time limit
  done_before: true

- name: liggghts-exits-early
  file: engines/exits_early
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{file}'}
  exit: 3
  expect: run(s) failed
  done_before: true

- name: dump-missing
  file: engines/fake_liggghts
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts'}
  exit: 3
  expect: 'final.dump: dump file not found'
  done_before: true

- name: dump-empty
  file: dumps/empty.dump
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts', FAKE_LIGGGHTS_DUMP: '{file}'}
  exit: 3
  expect: 'final.dump: dump file is empty'
  done_before: true

- name: dump-header-only
  file: dumps/header_only.dump
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts', FAKE_LIGGGHTS_DUMP: '{file}'}
  exit: 3
  expect: 'final.dump: no complete snapshot'
  done_before: true

- name: dump-truncated-atoms
  file: dumps/truncated_atoms.dump
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts', FAKE_LIGGGHTS_DUMP: '{file}'}
  exit: 3
  expect: 'final.dump: no complete snapshot in the dump (only 40 of 1323 atom lines'
  done_before: true

- name: dump-garbage
  file: dumps/garbage.dump
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts', FAKE_LIGGGHTS_DUMP: '{file}'}
  exit: 3
  expect: 'final.dump: no ''ITEM: TIMESTEP'' found'
  done_before: true

- name: dump-no-radius-column
  file: dumps/no_radius_column.dump
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts', FAKE_LIGGGHTS_DUMP: '{file}'}
  exit: 3
  expect: 'final.dump: no `radius` column'
  done_before: true

- name: dump-non-numeric-value
  file: dumps/non_numeric_value.dump
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts', FAKE_LIGGGHTS_DUMP: '{file}'}
  exit: 3
  expect: 'final.dump: no complete snapshot in the dump (non-numeric value'
  done_before: true

- name: dump-no-pile
  file: dumps/no_pile.dump
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts', FAKE_LIGGGHTS_DUMP: '{file}'}
  exit: 3
  expect: 'final.dump: pile too small to fit'
  done_before: true

- name: engine-status-truncated
  file: dumps/status_truncated.json
  command: [run, '{here}/small_rig.yaml', --no-progress]
  env: {RICECAL_LIGGGHTS: '{here}/engines/fake_liggghts', FAKE_LIGGGHTS_DUMP: '{here}/dumps/no_pile.dump', FAKE_LIGGGHTS_STATUS: '{file}'}
  exit: 3
  expect: engine_status.json unreadable
  done_before: true

- name: table-empty
  file: tables/empty.csv
  command: [analyze, '{file}', --design, pb, --response, HWR]
  exit: 2
  expect: 'tables/empty.csv: cannot read the table'

- name: table-no-response
  file: tables/no_response.csv
  command: [analyze, '{file}', --design, pb, --response, HWR]
  exit: 2
  expect: 'tables/no_response.csv: missing column ''HWR'''

- name: table-response-text
  file: tables/response_text.csv
  command: [analyze, '{file}', --design, pb, --response, HWR]
  exit: 2
  expect: 'tables/response_text.csv: column ''HWR'', row 1'

- name: table-binary
  file: tables/binary.csv
  command: [analyze, '{file}', --design, pb, --response, HWR]
  exit: 2
  expect: 'tables/binary.csv: cannot read the table'

- name: photo-empty
  file: photos/empty.png
  command: [measure, '{file}', --mm-per-px, '0.125']
  exit: 2
  expect: 'photos/empty.png: cannot read image'
  requires: ricecal.measure

- name: photo-truncated
  file: photos/truncated.png
  command: [measure, '{file}', --mm-per-px, '0.125']
  exit: 2
  expect: 'photos/truncated.png: cannot read image'
  requires: ricecal.measure

- name: photo-text-named
  file: photos/text_named.jpg
  command: [measure, '{file}', --mm-per-px, '0.125']
  exit: 2
  expect: 'photos/text_named.jpg: cannot read image'
  requires: ricecal.measure

- name: photo-uniform-grey
  file: photos/uniform_grey.png
  command: [measure, '{file}', --mm-per-px, '0.125']
  exit: 2
  expect: 'photos/uniform_grey.png: no contrast'
  requires: ricecal.measure

- name: photo-noise
  file: photos/noise.png
  command: [measure, '{file}', --mm-per-px, '0.125']
  exit: 2
  expect: 'photos/noise.png: no contrast'
  requires: ricecal.measure

- name: photo-plate-no-pile
  file: photos/plate_no_pile.png
  command: [measure, '{file}', --mm-per-px, '0.125']
  exit: 2
  expect: 'photos/plate_no_pile.png: no pile found'
  requires: ricecal.measure

- name: photo-missing
  file: photos
  command: [measure, '{here}/photos/repeat9.png']
  exit: 2
  expect: 'photos/repeat9.png: photo not found'
  requires: ricecal.measure

- name: photo-bad-scale
  file: photos/plate_no_pile.png
  command: [measure, '{file}', --mm-per-px, '-1']
  exit: 2
  expect: --mm-per-px
  requires: ricecal.measure

- name: rec-missing-photo
  file: rec_missing_photo/recording.yaml
  command: [measure, '{here}/rec_missing_photo']
  exit: 2
  expect: 'photos[0]: file photos/repeat1.png not found'
  requires: ricecal.measure

- name: rec-discharge-count
  file: rec_discharge_count/recording.yaml
  command: [measure, '{here}/rec_discharge_count']
  exit: 2
  expect: 'discharge: lists 1 files for 2 photos'
  requires: ricecal.measure

- name: rec-overfill
  file: rec_overfill/recording.yaml
  command: [measure, '{here}/rec_overfill']
  exit: 2
  expect: 'discharge[0]: repeat1.csv ends at 80.0 g'
  requires: ricecal.measure

- name: campaign-folder-path
  file: campaign_folder_path.yaml
  command: [run, '{file}']
  exit: 2
  expect: campaign.folder
