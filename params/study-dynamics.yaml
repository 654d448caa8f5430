# The study's dynamics profile (issue 14): the four parameters the study does not state, fitted to
# its Table 3 and to SPEC section 6's speed-sweep path by `python3 benches/calibrate_study.py`
# (its docstring states the objective; docs/study.md "The study-dynamics profile" the result).
# Layer it on the study's model (perfect gears, healthy bearings, SPEC section 5's ungated mesh
# damper), later files over earlier ones:
#   cargo run --release -- simulate --params-file params/study.yaml \
#       --params-file params/study-dynamics.yaml --wear-cycles 3e8
# The wear is accrued at the rated load the study's Table 2 was fitted to; the dynamics run at a
# light load, where the teeth separate (the study's displacements, 0.05-0.12 mm, are of the order
# of a backlash). Best objective J = 1.07 of 136 sweeps (0 would be a perfect match).
gearbox_sim:
  ros__parameters:
    wear_load_torque_nm: 198.0        # the wear of Table 2 (inverse fit of its TVMS drops)
    load_torque_nm: 4.41              # fitted 4.412 N m; range 0.1-50 (light load: the teeth rattle)
    static_te_amplitude_um: 10.0      # fitted 10.0 um, the top of its range 1-10 (20 um p-p: ~ISO 1328 grade 10, x sqrt2 per grade from 6's 4-5 um)
    mesh_damping_ratio: 0.034         # fitted 0.0340; range 0.03-0.17 (measured for gear meshes)
    # Backlash: fitted 44.12 um, range 5-50 (normal backlash 10-100 um); not identified above ~30 um
    # (the back flank is never struck), only that the rattle must not reach it.
    backlash_half_width_um: 44.1
