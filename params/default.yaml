# gearbox-sim default parameters, in the ROS 2 parameter-file form.
#
# Every key carries its unit in its name (mm, um, deg, rpm, ...); the code converts them to SI
# once, in src/config.rs. A params file given with --params-file only needs the keys it changes:
# it is layered over this file, then --set name=value overrides are applied, and the result is
# validated as a whole.
#
# Sources: "study" = "Nonlinear dynamic characteristics of helical gear transmission systems
# considering wear" (Table 1 gear pair, wear and friction constants); other values are chosen
# here, with the reason next to each.
gearbox_sim:
  ros__parameters:
    # ---- Gear pair: study Table 1 -------------------------------------------------------------
    pinion_teeth: 24                  # study Table 1 (gear 1, driving)
    wheel_teeth: 48                   # study Table 1 (gear 2)
    normal_module_mm: 2.0             # study Table 1
    normal_pressure_angle_deg: 20.0   # study Table 1
    helix_angle_deg: 15.0             # study Table 1
    face_width_mm: 25.0               # study Table 1 (both gears)
    addendum_coefficient: 1.0         # not in the study: ISO 53 basic rack profile A (h_a* = 1)
    dedendum_coefficient: 1.25        # not in the study: ISO 53 basic rack (h_f* = 1.25, c* = 0.25)

    # ---- Material: not in the study; through-hardened / case-carburised gear steel --------------
    youngs_modulus_gpa: 206.0         # steel, as the SPEC suggests (and most TVMS papers use)
    poisson_ratio: 0.3                # steel
    density_kg_per_m3: 7850.0         # steel

    # ---- Gear blanks: not in the study; a plain disc gear on a shaft --------------------------
    # The bore radius is the inner radius r_int of the Sainsot fillet-foundation formula and the
    # inner radius of the blank for the masses; bore = shaft radius (shrink fit).
    pinion_bore_radius_mm: 15.0       # 30 mm pinion shaft: rim under the root 7.3 mm = 1.6 x tooth depth (ISO 6336-3 rim factor 1)
    wheel_bore_radius_mm: 30.0        # 60 mm wheel shaft (twice the pinion torque); rim 17 mm

    # ---- Load -----------------------------------------------------------------------------------
    # Not in the study. Torque on the pinion shaft (the wheel carries load_torque_nm * z2/z1).
    # Chosen by an inverse fit of the wear model to the study's Table 2 TVMS drops (-0.34 %,
    # -0.88 %, -1.61 % at N_s = 1e8, 2e8, 3e8): see README "Calibration"; the fit is reproduced
    # by `cargo test --release --test calibration -- --ignored --nocapture`.
    load_torque_nm: 198.0

    # ---- Wear: improved Archard law (SPEC section 1) ------------------------------------------
    wear_coefficient_m2_per_n: 5.0e-18 # study value k_s
    wear_steps: 8                     # load-redistribution steps over N_s (wear changes the LSF)

    # ---- Friction: mixed lubrication (SPEC section 4) -----------------------------------------
    surface_roughness_um: 0.8         # study value R_avg (both gears)
    lubricant_viscosity_pa_s: 0.058   # study value eta
    # Bound where the sliding speed vanishes at the pitch line: |v_s| is floored at this value
    # inside the logarithm, and mu is clamped to [0, friction_mu_max].
    friction_min_sliding_speed_m_per_s: 0.05
    friction_mu_max: 0.15             # upper end of measured mixed-lubrication mu for steel gears

    # ---- Numerical discretisation of the mesh --------------------------------------------------
    mesh_slices: 40                   # slices along the face width (convergence test: tests/mesh_reference.rs)
    profile_points: 160               # points along the path of contact for wear and stiffness
    mesh_table_points: 512            # mesh tables: points per mesh period (linear interpolation)

    # ---- Operating point -----------------------------------------------------------------------
    speed_rpm: 5818.0                 # study Table 3 fixed speed (pinion), f_m = 2327 Hz
    wear_cycles: 0.0                  # N_s: mesh cycles of each pinion tooth (0 = healthy)
