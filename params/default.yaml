# gearbox-sim default parameters, in the ROS 2 parameter-file form.
#
# Every key carries its unit in its name (mm, um, deg, rpm, ...); the code converts them to SI
# once, in src/config/. A params file given with --params-file only needs the keys it changes:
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
    helix_angle_deg: 15.0             # study Table 1; [0, 45] deg, 0 = spur pair (eps_beta = 0, no axial mesh force)
    face_width_mm: 25.0               # study Table 1 (both gears)
    addendum_coefficient: 1.0         # not in the study: ISO 53 basic rack profile A (h_a* = 1)
    dedendum_coefficient: 1.25        # not in the study: ISO 53 basic rack (h_f* = 1.25, c* = 0.25)
    # Normal profile-shift coefficients x1, x2 (rack shift x m_n, positive away from the centre),
    # dimensionless, [-1, 1.5]. Not in the study (the SPEC's default: 0). x1 + x2 != 0 sets the
    # operating centre distance a_w = a cos(alpha_t) / cos(alpha_wt), inv alpha_wt = inv alpha_t
    # + 2 tan(alpha_n) (x1 + x2) / (z1 + z2) (ISO 21771), with tip shortening keeping the
    # bottom clearance. Refused: undercut (x < h_a* - z sin^2(alpha_t) / (2 cos beta)), a normal
    # tip thickness below 0.2 m_n, contact below a gear's generated involute (interference).
    pinion_profile_shift: 0.0
    wheel_profile_shift: 0.0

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
    # -0.88 %, -1.61 % at N_s = 1e8, 2e8, 3e8): see docs/study.md "Calibration"; the fit is reproduced
    # by `cargo test --release --test calibration -- --ignored --nocapture`.
    load_torque_nm: 198.0

    # ---- Wear: improved Archard law (SPEC section 1) ------------------------------------------
    wear_coefficient_m2_per_n: 5.0e-18 # study value k_s
    wear_steps: 8                     # load-redistribution steps over N_s (wear changes the LSF)
    # Torque the wear history accrued under (the Archard pressure), N m; 0 = load_torque_nm.
    # Set it to study a gearbox worn at one torque and run at another (part load): the wear
    # profiles then stay those of N_s cycles at this torque while the dynamics, friction and
    # loaded TE use load_torque_nm.
    wear_load_torque_nm: 0.0
    # End of life by wear: a tooth is worn out when its worn section at any point of the flank
    # falls to this fraction of the unworn one (0.5: a quarter of the bending section modulus
    # left). wear_cycles beyond the pair's limit is refused with the limit named (docs/reliability.md).
    wear_limit_thickness_fraction: 0.5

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

    # ---- Dynamics: 24-DOF gear-rotor-bearing model (SPEC section 5) ---------------------------
    # Not in the study; chosen here, with the reason next to each value. Shaft radius = gear bore
    # radius (pinion_bore_radius_mm, wheel_bore_radius_mm): plain solid steel shafts.
    # Span from each bearing's load centre to the gear's mid-face (bearings 1, 2 on the pinion
    # shaft, 3, 4 on the wheel shaft): half the 25 mm face + a 17-20 mm bearing width + spacer.
    bearing1_to_pinion_mm: 40.0       # straddle mounting, symmetric: 12.5 + 17.25 (30206 width) + ~10 spacer
    bearing2_to_pinion_mm: 40.0       # symmetric with bearing 1
    bearing3_to_wheel_mm: 45.0        # 12.5 + 23.75 (30212 width) + ~9 spacer
    bearing4_to_wheel_mm: 45.0        # symmetric with bearing 3
    # Tapered roller bearings, back-to-back (O) pair on each shaft. Dimensions of the ISO 355
    # 302-series sizes that fit the shafts (30206 for d = 30 mm, 30212 for d = 60 mm), rounded
    # catalogue-order values, not one maker's data. Contact angle from the catalogue factor
    # e = 1.5 tan(alpha): e = 0.37 -> 13.9 deg, e = 0.40 -> 14.9 deg.
    pinion_bearing_rollers: 15        # 30206-size roller set
    wheel_bearing_rollers: 17         # 30212-size roller set
    pinion_bearing_contact_angle_deg: 14.0
    wheel_bearing_contact_angle_deg: 15.0
    pinion_bearing_roller_length_mm: 12.0    # effective (straight) roller length l_e, 30206 size
    wheel_bearing_roller_length_mm: 17.0     # 30212 size
    pinion_bearing_roller_diameter_mm: 7.5   # mean roller diameter, 30206 size (sets the cage speed)
    wheel_bearing_roller_diameter_mm: 13.0   # 30212 size
    pinion_bearing_pitch_radius_mm: 23.0     # (d + D)/4 = (30 + 62)/4
    wheel_bearing_pitch_radius_mm: 42.5      # (60 + 110)/4
    # Negative = preload (the usual adjustment of a tapered-roller pair in a gearbox); 2 um keeps
    # every roller loaded at rest, so the bearings have stiffness without a gravity load.
    pinion_bearing_clearance_um: -2.0
    wheel_bearing_clearance_um: -2.0
    # Bearing node: inner ring + roller set (about 2/3 of a 30206 / 30212 at 0.31 / 0.90 kg); the
    # shaft segments add half their mass to each node (computed, not here).
    pinion_bearing_node_mass_kg: 0.2
    wheel_bearing_node_mass_kg: 0.6
    # Damping ratios: c = 2 zeta sqrt(k m_e) per connection (k: mean / reference stiffness).
    mesh_damping_ratio: 0.07          # mid of the 0.03-0.17 range measured for spur/helical meshes (Kahraman & Singh 1991 use 0.07)
    # Where the mesh damper acts: "contact" = only while a flank is engaged (the oil film and the
    # teeth's material damping act through the contact, not across the backlash); "ungated" =
    # always, SPEC section 5's F_m = c_m x_n' + k_m f(x_n) (the study; params/study.yaml). The same
    # at the rated load, where the teeth never separate; docs/model.md "Mesh damping".
    mesh_damping_model: "contact"
    shaft_damping_ratio: 0.02         # steel shaft structural damping, 1-3 %
    bearing_damping_ratio: 0.05       # oil-film + housing damping of rolling bearings, 2-8 % in rotor-bearing models
    # Backlash: normal backlash 60 um (DIN 3967 cd25-class fit for m_n = 2, a = 74.5 mm), half-width
    backlash_half_width_um: 30.0
    # First harmonic of the static (manufacturing) transmission error e(t) = e_a sin(2 pi phi):
    # ISO 1328 grade 6 single-flank tooth-to-tooth error for m_n = 2, d ~ 50 mm is ~ 4-5 um
    # peak-to-peak; amplitude 2 um.
    static_te_amplitude_um: 2.0
    # Speed regulation of the load (PI on speed): time constant of the critically damped
    # rigid-body (torsional) mode, 16 Hz: above the shaft-rate transients of a start (the
    # ~0.8 kW mesh losses are taken up in ~50 ms), two decades below the lowest elastic mode
    # and the mesh frequency, so it does not colour the vibration.
    speed_regulation_time_constant_s: 0.01
    # RK4 step: T_m / steps_per_mesh_period at speed_rpm (h = 6.71 us at 5818 rpm); the stiffest
    # mode (axial bearing nodes, ~19 kHz) has omega h ~ 0.8. Convergence (tests/dynamics.rs,
    # default_step_is_converged): x_n and pinion y within 4e-3 RMS of T_m/128; axial bearing-node
    # accelerations are ~6 % off (0.4 % at 128): use 128 for axial vibration signals.
    steps_per_mesh_period: 64
    # Largest RK4 step: below 5813 r/min T_m/64 would be longer, and RK4 loses stability at
    # omega h = 2 sqrt(2) = 2.83 for the stiffest (undamped) mode (24.7 kHz, `gearbox-sim modes`):
    # T_m/64 diverged at 2000 r/min (omega h = 3.0). At low speeds the steps per mesh period grow
    # so that h <= 6.72 us, the step the convergence test checks at 5818 r/min (omega h = 1.04).
    max_step_us: 6.72

    # ---- Telemetry: virtual piezoelectric accelerometers and tachometer ----------------------
    sample_rate_hz: 51200.0           # output rate of every accelerometer (51.2 kHz: 2.56 x 20 kHz band)
    steps_per_sample: 5               # RK4 steps per output sample (at least): 5 = 3.91 us at 51.2 kHz, the coarsest
                                      # that keeps every sensor within 1 % RMS and its mesh lines within 0.5 %
                                      # in band (tests/telemetry_step.rs; 4 misses the lines by 0.03 pp)
    block_samples: 512                # samples per AccelerationBlock message (100 blocks/s at 51.2 kHz)
    tacho_pulses_per_rev: 1           # once-per-revolution tachometer on each shaft
    # One radial sensor on each bearing housing (y: the direction closest to the line of action,
    # which carries the mesh force) and one axial sensor on the pinion-side housing (helical gears
    # load the bearings axially). Values of a general-purpose industrial IEPE accelerometer:
    # 100 mV/g, mounted resonance 30 kHz (stud mount, Q ~ 25), 0.5 Hz high-pass, +-50 g, 24-bit
    # ADC, 50 ug/sqrt(Hz) noise; distinct seeds so the noise is independent. Quote the directions
    # ("y"): YAML 1.1 readers take a bare y for the boolean true.
    sensors:
      bearing1_radial: {location: bearing1, direction: "y", sensitivity_mv_per_g: 100.0, resonance_frequency_hz: 30000.0, resonance_q: 25.0, high_pass_corner_hz: 0.5, full_scale_g: 50.0, adc_bits: 24, noise_density_ug_per_sqrt_hz: 50.0, seed: 1}
      bearing2_radial: {location: bearing2, direction: "y", sensitivity_mv_per_g: 100.0, resonance_frequency_hz: 30000.0, resonance_q: 25.0, high_pass_corner_hz: 0.5, full_scale_g: 50.0, adc_bits: 24, noise_density_ug_per_sqrt_hz: 50.0, seed: 2}
      bearing3_radial: {location: bearing3, direction: "y", sensitivity_mv_per_g: 100.0, resonance_frequency_hz: 30000.0, resonance_q: 25.0, high_pass_corner_hz: 0.5, full_scale_g: 50.0, adc_bits: 24, noise_density_ug_per_sqrt_hz: 50.0, seed: 3}
      bearing4_radial: {location: bearing4, direction: "y", sensitivity_mv_per_g: 100.0, resonance_frequency_hz: 30000.0, resonance_q: 25.0, high_pass_corner_hz: 0.5, full_scale_g: 50.0, adc_bits: 24, noise_density_ug_per_sqrt_hz: 50.0, seed: 4}
      bearing1_axial: {location: bearing1, direction: "z", sensitivity_mv_per_g: 100.0, resonance_frequency_hz: 30000.0, resonance_q: 25.0, high_pass_corner_hz: 0.5, full_scale_g: 50.0, adc_bits: 24, noise_density_ug_per_sqrt_hz: 50.0, seed: 5}

    # ---- Faults (ground truth on the `faults` topic; 0 = absent everywhere) --------------------
    # Manufacturing errors, ISO 1328-1:2013: flank tolerance class 1 (finest) … 11 of both gears,
    # 0 = perfect gears. A class draws each tooth's cumulative pitch deviation (a once-per-
    # revolution part and random single pitch deviations, within 80 % of the class's f_pT and
    # F_pT) from manufacturing_seed; they enter the mesh as transmission error, so the
    # excitation repeats once per hunting period (lcm(z1, z2) = 48 mesh periods here) and the
    # spectrum gains f_m ± k f_r sidebands. Default 6: a new ground industrial gearbox (the
    # class's once-per-revolution part is its run-out; docs/faults.md says why). The study's
    # perfect gears are params/study.yaml (class 0).
    gear_accuracy_grade: 6
    manufacturing_seed: 1             # also seeds the run-out phases and the bearing cage slip
    pinion_runout_um: 0.0             # radial run-out F_r (twice the eccentricity) beyond the grade's, um
    wheel_runout_um: 0.0
    # Localized tooth faults, each on one tooth (0-based: tooth 0 meets the other gear's tooth 0
    # when both tachometers pulse at t = 0), 0 size = absent:
    # root crack (Chen & Shao 2011): depth along the crack from the root at 45 deg to the centre
    # line, at most 50 % of the root thickness (crack_depth_for_thickness_fraction); running
    # crack_length_mm across the face from the front face (0 = through the whole face).
    pinion_crack_depth_mm: 0.0
    pinion_crack_length_mm: 0.0
    pinion_crack_tooth: 0
    # Surface spall at the pitch line, mid-face: length along the profile, width across the face,
    # pit depth (100 um: spalls start near the depth of the largest shear stress).
    pinion_spall_length_mm: 0.0
    pinion_spall_width_mm: 0.0
    pinion_spall_depth_um: 100.0
    pinion_spall_tooth: 0
    # Chipped tip: radial depth removed from the tip circle, across the whole face.
    pinion_chip_depth_mm: 0.0
    pinion_chip_tooth: 0
    wheel_crack_depth_mm: 0.0
    wheel_crack_length_mm: 0.0
    wheel_crack_tooth: 0
    wheel_spall_length_mm: 0.0
    wheel_spall_width_mm: 0.0
    wheel_spall_depth_um: 100.0
    wheel_spall_tooth: 0
    wheel_chip_depth_mm: 0.0
    wheel_chip_tooth: 0
    # Bearing spalls (Sawalhi & Randall 2008), width along the raceway, mm: outer race at the
    # centre of the bearing's load zone, inner race at angle 0 of the inner ring, roller 0.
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
    bearing_defect_depth_mm: 0.1      # depth of every bearing spall (the drop is at most this)
    bearing_cage_slip_percent: 1.0    # rms random cage-speed deviation of a defective bearing (real bearings: 1-2 %)

    # ---- ROS 2 node (`gearbox-sim run`): pacing, live operating point, recording ---------------
    # Wall-clock pace: 1 = real time, 2 = twice as fast, 0 = as fast as the model runs (the node
    # then publishes /clock for use_sim_time subscribers; it does too at any pace other than 1).
    realtime_factor: 1.0
    # How far the simulation may run ahead of the wall clock, s (the publish queue, in whole
    # blocks): more rides out longer stretches of a busy or slow machine without a deadline
    # miss; less makes a live change show sooner in the stream (it shows this much later once
    # the queue is full). 0.32 s: a 0.3 s stall of both vCPUs missed nothing (0.16 s: ~40
    # misses); a speed change reached the stream 343-350 ms after the set (docs/performance.md).
    lookahead_s: 0.32
    # The pinion speed follows a new speed_rpm set point at this rate (run-ups, coast-downs).
    speed_ramp_rpm_per_s: 500.0
    # Accelerated ageing for run-to-failure data: wear cycles N_s added per simulated mesh cycle
    # (0 = the wear level stays at wear_cycles; 1/pinion_teeth = wear at the true rate).
    wear_rate: 0.0
    # When the ageing wears a gear to its limit (wear_limit_thickness_fraction): "stop" publishes
    # the block at the limit, finalises the recording and exits 0; "hold" keeps publishing there.
    end_of_life: "stop"
    # Condition indicators of every accelerometer on accel/<sensor>/indicators (RMS, peak, crest
    # factor, kurtosis, f_m and 2 f_m, sideband energy ratios, bearing envelope lines; the code of
    # `gearbox-sim analyze`): windows per second (0 = off) and samples per window (8192 samples
    # = 0.16 s at 51.2 kHz: 6.25 Hz resolution; raise it below ~1500 r/min to resolve the sidebands).
    indicator_rate_hz: 10.0
    indicator_window_samples: 8192
    # Live Foxglove view: a Foxglove WebSocket server (foxglove.sdk.v1) advertising every topic the
    # node publishes with its ros2msg schema and CDR, as foxglove_bridge does; open
    # ws://127.0.0.1:<port> in Foxglove (layout: foxglove/gearbox-sim.json). 0 = off; 8765 is
    # foxglove_bridge's port. `gearbox-sim run --foxglove [ADDR:]PORT` sets both keys.
    foxglove_port: 0
    foxglove_address: "127.0.0.1"
    # QoS reliability of the accel/, tacho/ and state publishers: "reliable" (matches reliable
    # and best-effort readers) or "best_effort" (ROS 2 sensor-data profile; best-effort readers only).
    sensor_reliability: "reliable"
    # Record what is published into a rosbag2 (MCAP) bag under record_dir.
    record: false
    record_dir: "bags"                # the bag is record_dir/gearbox_sim_<UTC date-time>
    record_compression: "zstd"        # zstd, lz4 or none
    record_split_size_mb: 0.0         # start a new file at this size, MB (0 = never)
    record_split_duration_s: 0.0      # start a new file after this much bag time, s (0 = never)
