# The study's model: perfect gears (no pitch deviation, no run-out, no localized fault), healthy
# bearings, at the study's operating point (5818 r/min; the rated torque the wear table was fitted
# to). The study's Table 3 comparison, `simulate`'s motion classification and the sweeps of
# docs/study.md are run with this preset, so that they stay where they are if the defaults gain
# manufacturing errors:
#   cargo run --release -- simulate --params-file params/study.yaml --wear-cycles 3e8
gearbox_sim:
  ros__parameters:
    speed_rpm: 5818.0
    load_torque_nm: 198.0
    mesh_damping_model: "ungated"     # SPEC section 5's F_m = c_m x_n' + k_m f(x_n)
    gear_accuracy_grade: 0
    pinion_runout_um: 0.0
    wheel_runout_um: 0.0
    pinion_crack_depth_mm: 0.0
    pinion_spall_length_mm: 0.0
    pinion_chip_depth_mm: 0.0
    wheel_crack_depth_mm: 0.0
    wheel_spall_length_mm: 0.0
    wheel_chip_depth_mm: 0.0
    bearing1_outer_race_defect_mm: 0.0
    bearing1_inner_race_defect_mm: 0.0
    bearing1_roller_defect_mm: 0.0
    bearing2_outer_race_defect_mm: 0.0
    bearing2_inner_race_defect_mm: 0.0
    bearing2_roller_defect_mm: 0.0
    bearing3_outer_race_defect_mm: 0.0
    bearing3_inner_race_defect_mm: 0.0
    bearing3_roller_defect_mm: 0.0
    bearing4_outer_race_defect_mm: 0.0
    bearing4_inner_race_defect_mm: 0.0
    bearing4_roller_defect_mm: 0.0
