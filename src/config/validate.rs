//! Validation: every raw value checked against its range, named by its key, its value and the
//! source that set it, then converted to SI; one validator per section (`validate_gear`,
//! `validate_wear`, …), the core's typed errors mapped to key names.

use super::*;

/// (lo, hi]: `lo..=hi` without its lower end.
fn lo_open(r: RangeInclusive<f64>) -> (Bound<f64>, Bound<f64>) {
    (Bound::Excluded(*r.start()), Bound::Included(*r.end()))
}

/// (lo, ∞).
fn above(lo: f64) -> (Bound<f64>, Bound<f64>) {
    (Bound::Excluded(lo), Bound::Unbounded)
}

/// Checks values against their ranges and names the key, the value and the source that set
/// it in the error.
struct Check<'a> {
    sources: &'a BTreeMap<String, String>,
}

impl Check<'_> {
    /// The source that set `key` (of a nested key `a.b.c`, the source of `a`).
    fn source(&self, key: &str) -> String {
        let head = key.split('.').next().unwrap_or(key);
        self.sources
            .get(head)
            .cloned()
            .unwrap_or_else(|| DEFAULT_PARAMS_NAME.to_string())
    }

    fn err(&self, key: &str, value: impl ToString, reason: impl Into<String>) -> ConfigError {
        ConfigError::OutOfRange {
            source_name: self.source(key),
            key: key.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// A finite value inside `range`: `lo..=hi` is [lo, hi], `lo..hi` is [lo, hi),
    /// [`lo_open`] (lo, hi], [`above`] (lo, ∞). The message writes the interval out.
    fn range(&self, key: &str, v: f64, range: impl RangeBounds<f64>) -> Result<f64, ConfigError> {
        if !v.is_finite() {
            return Err(self.err(key, v, "must be a finite number"));
        }
        if range.contains(&v) {
            return Ok(v);
        }
        let lo = match range.start_bound() {
            Bound::Included(lo) => format!("[{lo}"),
            Bound::Excluded(lo) => format!("({lo}"),
            Bound::Unbounded => "(-inf".to_string(),
        };
        let hi = match range.end_bound() {
            Bound::Included(hi) => format!("{hi}]"),
            Bound::Excluded(hi) => format!("{hi})"),
            Bound::Unbounded => "inf)".to_string(),
        };
        Err(self.err(key, v, format!("must be in {lo}, {hi}")))
    }

    /// An integer inside `range`.
    fn count(&self, key: &str, v: u32, range: RangeInclusive<u32>) -> Result<u32, ConfigError> {
        if range.contains(&v) {
            Ok(v)
        } else {
            let (lo, hi) = range.into_inner();
            Err(self.err(key, v, format!("must be an integer in [{lo}, {hi}]")))
        }
    }

    /// The value of `key` as written, for a message.
    fn value_of(&self, key: &str, raw: &RawParams) -> String {
        serde_json::to_value(raw)
            .ok()
            .and_then(|v| v.get(key).map(value_text))
            .unwrap_or_default()
    }

    /// A gear pair that cannot exist, named by the keys involved.
    fn geometry(&self, e: &GeometryError) -> ConfigError {
        let keys = geometry_keys(e);
        ConfigError::Geometry {
            source_name: self.source(keys[0]),
            keys: keys.join(", "),
            reason: e.to_string(),
        }
    }
}

/// What the wear limit depends on: the mesh parameters with the operating point reduced to
/// the wear load (speed and N_s do not change the wear profile's shape).
fn wear_limit_key(p: &Params) -> MeshParams {
    let mut m = p.mesh_params();
    let torque = m.wear.load_torque.unwrap_or(m.operating.load_torque);
    m.wear.load_torque = Some(torque);
    m.operating = crate::gear::Operating {
        load_torque: torque,
        pinion_speed: 1.0,
        wear_cycles: 0.0,
    };
    m
}

/// What is known of one pair's wear limit: N_s levels checked admissible up to `ok_up_to`,
/// and the limit once a level has failed (`(N_lim, reason)`; `N_lim` = +∞ without one).
struct WearLimitMemo {
    key: MeshParams,
    ok_up_to: f64,
    limit: Option<(f64, String)>,
}

/// The last pair's [`WearLimitMemo`]: validation runs on every parameter request of the node
/// and every `--set`, and the wear evolution costs ~0.1 s (the limit's bisection ~1 s), so
/// the answer for the same gear pair, material, wear law and wear load is remembered.
static WEAR_LIMIT_MEMO: std::sync::Mutex<Option<WearLimitMemo>> = std::sync::Mutex::new(None);

/// `wear_cycles` beyond the pair's wear limit (see [`crate::gear::life`]) is refused under its
/// key, with the limit and the load named: "N_s ≤ 6.62e8 for this pair at 198 N·m".
fn check_wear_limit(c: &Check<'_>, p: &Params) -> Result<(), ConfigError> {
    use crate::gear::mesh::MeshModel;
    let n = p.operating.wear_cycles;
    if n <= 0.0 || p.wear.coefficient == 0.0 {
        return Ok(());
    }
    let key = wear_limit_key(p);
    let refuse = |reason: &str| c.err("wear_cycles", n, reason);
    let mut memo = WEAR_LIMIT_MEMO.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(m) = memo.as_ref().filter(|m| m.key == key) {
        if n <= m.ok_up_to {
            return Ok(());
        }
        if let Some((lim, reason)) = &m.limit {
            return if n <= *lim {
                Ok(())
            } else {
                Err(refuse(reason))
            };
        }
    }
    let outcome = MeshModel::new(&key).admissible_wear(n);
    let m = match memo.as_mut().filter(|m| m.key == key) {
        Some(m) => m,
        None => memo.insert(WearLimitMemo {
            key: key.clone(),
            ok_up_to: 0.0,
            limit: None,
        }),
    };
    match outcome {
        Ok(_) => {
            m.ok_up_to = m.ok_up_to.max(n);
            Ok(())
        }
        Err(e) => {
            let reason = e.to_string();
            // Without a bracketed limit, refuse beyond what is known to be admissible.
            let lim = e.limit.as_ref().map_or(m.ok_up_to, |l| l.cycles);
            m.limit = Some((lim, reason.clone()));
            Err(refuse(&reason))
        }
    }
}

/// One bearing size as written (`pinion_bearing_*` or `wheel_bearing_*`).
struct RawBearing {
    /// `pinion` or `wheel`: the keys' prefix.
    shaft: &'static str,
    rollers: u32,
    contact_angle_deg: f64,
    roller_length_mm: f64,
    roller_diameter_mm: f64,
    pitch_radius_mm: f64,
    clearance_um: f64,
    node_mass_kg: f64,
}

impl RawBearing {
    fn validate(&self, c: &Check<'_>) -> Result<BearingParams, ConfigError> {
        let key = |name: &str| format!("{}_bearing_{name}", self.shaft);
        let b = BearingParams {
            rollers: c.count(&key("rollers"), self.rollers, 6..=32)? as usize,
            contact_angle: c.range(
                &key("contact_angle_deg"),
                self.contact_angle_deg,
                5.0..=35.0,
            )? * DEG,
            roller_length: c.range(&key("roller_length_mm"), self.roller_length_mm, 1.0..=200.0)?
                * MM,
            roller_diameter: c.range(
                &key("roller_diameter_mm"),
                self.roller_diameter_mm,
                1.0..=100.0,
            )? * MM,
            pitch_radius: c.range(&key("pitch_radius_mm"), self.pitch_radius_mm, 5.0..=1000.0)?
                * MM,
            clearance: c.range(&key("clearance_um"), self.clearance_um, -50.0..=200.0)? * UM,
            node_mass: c.range(&key("node_mass_kg"), self.node_mass_kg, 0.01..=100.0)?,
        };
        if b.roller_diameter >= b.pitch_radius {
            return Err(ConfigError::Geometry {
                source_name: c.source(&key("roller_diameter_mm")),
                keys: format!("{}, {}", key("roller_diameter_mm"), key("pitch_radius_mm")),
                reason: format!(
                    "roller diameter {} mm must be below the pitch radius {} mm",
                    self.roller_diameter_mm, self.pitch_radius_mm
                ),
            });
        }
        Ok(b)
    }
}

impl RawParams {
    /// Checks every value and converts to SI. `sources` maps a key to the name of the source
    /// that set it (for messages); keys missing there are reported as the defaults file.
    pub fn validate_with_sources(
        &self,
        sources: &BTreeMap<String, String>,
    ) -> Result<Params, ConfigError> {
        let c = Check { sources };
        let gear = self.validate_gear(&c)?;
        let material = self.validate_material(&c)?;
        let wear = self.validate_wear(&c)?;
        let friction = self.validate_friction(&c)?;
        let mesh = self.validate_mesh(&c)?;
        let operating = self.validate_operating(&c)?;
        let dynamics = self.validate_dynamics(&c)?;
        let telemetry = self.validate_telemetry(&c)?;
        let node = self.validate_node(&c)?;
        let geometry = GearGeometry::new(&gear).map_err(|e| c.geometry(&e))?;
        let faults = self.validate_faults(&c, &geometry, &dynamics)?;
        let params = Params {
            gear,
            material,
            wear,
            friction,
            mesh,
            operating,
            dynamics,
            telemetry,
            node,
            faults,
            geometry,
        };
        check_wear_limit(&c, &params)?;
        Ok(params)
    }

    /// The faults: each tooth index below its gear's tooth count, each fault inside its tooth
    /// (gear::fault's checks, reported under the key of the size that breaks them), each
    /// bearing spall narrower than its bearing allows (dynamics' checks).
    fn validate_faults(
        &self,
        c: &Check<'_>,
        geo: &GearGeometry,
        dynamics: &DynamicsParams,
    ) -> Result<FaultParams, ConfigError> {
        let grade = c.count("gear_accuracy_grade", self.gear_accuracy_grade, 0..=11)? as u8;
        let runout = [
            c.range("pinion_runout_um", self.pinion_runout_um, 0.0..=1000.0)? * UM,
            c.range("wheel_runout_um", self.wheel_runout_um, 0.0..=1000.0)? * UM,
        ];
        let b = geo.face_width;
        let mut teeth = Vec::new();
        for (side, gear) in [
            (GearSide::Pinion, &geo.pinion),
            (GearSide::Wheel, &geo.wheel),
        ] {
            let g = side.name();
            let raw = |name: &str| -> (f64, u32) {
                match (g, name) {
                    ("pinion", "crack") => (self.pinion_crack_depth_mm, self.pinion_crack_tooth),
                    ("pinion", "spall") => (self.pinion_spall_length_mm, self.pinion_spall_tooth),
                    ("pinion", "chip") => (self.pinion_chip_depth_mm, self.pinion_chip_tooth),
                    ("wheel", "crack") => (self.wheel_crack_depth_mm, self.wheel_crack_tooth),
                    ("wheel", "spall") => (self.wheel_spall_length_mm, self.wheel_spall_tooth),
                    _ => (self.wheel_chip_depth_mm, self.wheel_chip_tooth),
                }
            };
            let (crack_len, spall_w, spall_d) = match side {
                GearSide::Pinion => (
                    self.pinion_crack_length_mm,
                    self.pinion_spall_width_mm,
                    self.pinion_spall_depth_um,
                ),
                GearSide::Wheel => (
                    self.wheel_crack_length_mm,
                    self.wheel_spall_width_mm,
                    self.wheel_spall_depth_um,
                ),
            };
            let z = gear.z;
            for kind in ["crack", "spall", "chip"] {
                let (size, tooth) = raw(kind);
                let size_key = match kind {
                    "crack" => format!("{g}_crack_depth_mm"),
                    "spall" => format!("{g}_spall_length_mm"),
                    _ => format!("{g}_chip_depth_mm"),
                };
                let size = c.range(&size_key, size, 0.0..=1000.0)? * MM;
                let tooth = c.count(&format!("{g}_{kind}_tooth"), tooth, 0..=z - 1)? as usize;
                let fault = match kind {
                    "crack" => {
                        let len = c.range(&format!("{g}_crack_length_mm"), crack_len, 0.0..=1e4)?;
                        let len = if len == 0.0 { b } else { len * MM };
                        ToothFault::root_crack(size, b).with_length(len)
                    }
                    "spall" => {
                        let w = c.range(&format!("{g}_spall_width_mm"), spall_w, 0.0..=1e4)? * MM;
                        let d = c.range(&format!("{g}_spall_depth_um"), spall_d, 0.0..=1e4)? * UM;
                        ToothFault::spall_at_pitch_line(gear, b, size, w).with_depth(d)
                    }
                    _ => ToothFault::chipped_tip(size, b),
                };
                if fault.is_absent() {
                    continue;
                }
                fault.validate(gear, b).map_err(|e| {
                    let key = match &e {
                        FaultError::SpallWiderThanFace { .. } => format!("{g}_spall_width_mm"),
                        FaultError::LongerThanFace { .. } if kind == "crack" => {
                            format!("{g}_crack_length_mm")
                        }
                        FaultError::SpallTooDeep { .. } => format!("{g}_spall_depth_um"),
                        _ => size_key.clone(),
                    };
                    c.err(&key, c.value_of(&key, self), e.to_string())
                })?;
                teeth.push((side, tooth, fault));
            }
        }
        let depth = c.range(
            "bearing_defect_depth_mm",
            self.bearing_defect_depth_mm,
            lo_open(0.0..=10.0),
        )? * MM;
        let slip = c.range(
            "bearing_cage_slip_percent",
            self.bearing_cage_slip_percent,
            0.0..=5.0,
        )?;
        let widths = [
            [
                self.bearing1_outer_race_defect_mm,
                self.bearing1_inner_race_defect_mm,
                self.bearing1_roller_defect_mm,
            ],
            [
                self.bearing2_outer_race_defect_mm,
                self.bearing2_inner_race_defect_mm,
                self.bearing2_roller_defect_mm,
            ],
            [
                self.bearing3_outer_race_defect_mm,
                self.bearing3_inner_race_defect_mm,
                self.bearing3_roller_defect_mm,
            ],
            [
                self.bearing4_outer_race_defect_mm,
                self.bearing4_inner_race_defect_mm,
                self.bearing4_roller_defect_mm,
            ],
        ];
        let mut bearings = Vec::new();
        for (n, w) in widths.iter().enumerate() {
            for (kind, name, &width) in [
                (DefectKind::Outer, "outer_race", &w[0]),
                (DefectKind::Inner, "inner_race", &w[1]),
                (DefectKind::Roller { index: 0 }, "roller", &w[2]),
            ] {
                let key = format!("bearing{}_{name}_defect_mm", n + 1);
                let width = c.range(&key, width, 0.0..=100.0)? * MM;
                if width == 0.0 {
                    continue;
                }
                let d = BearingDefect {
                    bearing: n,
                    kind,
                    width,
                    depth,
                    angle: 0.0,
                };
                // The bearing's own limits (a spall narrower than the roller spacing, …).
                BearingSet::new(&dynamics.bearings)
                    .with_defects(&[d])
                    .map_err(|e| c.err(&key, width / MM, e.to_string()))?;
                bearings.push(d);
            }
        }
        let gear = GearFaults {
            accuracy_grade: grade,
            manufacturing_seed: self.manufacturing_seed,
            runout,
            teeth,
        };
        // The grade's tolerances exist for this pair (ISO 1328-1's ranges of d and m_n).
        gear.manufacturing(geo)
            .map_err(|e| c.err("gear_accuracy_grade", grade, e.to_string()))?;
        Ok(FaultParams {
            gear,
            bearings,
            slip: CageSlip {
                rms: slip / 100.0,
                seed: self.manufacturing_seed,
            },
        })
    }

    /// [`Self::validate_with_sources`] with every value attributed to the defaults file.
    pub fn validate(&self) -> Result<Params, ConfigError> {
        self.validate_with_sources(&BTreeMap::new())
    }

    fn validate_gear(&self, c: &Check<'_>) -> Result<GearPairParams, ConfigError> {
        let gear = GearPairParams {
            z1: c.count("pinion_teeth", self.pinion_teeth, 8..=400)?,
            z2: c.count("wheel_teeth", self.wheel_teeth, 8..=1000)?,
            normal_module: c.range("normal_module_mm", self.normal_module_mm, 0.1..=50.0)? * MM,
            normal_pressure_angle: c.range(
                "normal_pressure_angle_deg",
                self.normal_pressure_angle_deg,
                10.0..=35.0,
            )? * DEG,
            helix_angle: c.range("helix_angle_deg", self.helix_angle_deg, 0.0..=45.0)? * DEG,
            face_width: c.range("face_width_mm", self.face_width_mm, 0.5..=1000.0)? * MM,
            addendum_coefficient: c.range(
                "addendum_coefficient",
                self.addendum_coefficient,
                0.5..=1.5,
            )?,
            dedendum_coefficient: c.range(
                "dedendum_coefficient",
                self.dedendum_coefficient,
                0.8..=1.6,
            )?,
            bore_radius_1: c.range(
                "pinion_bore_radius_mm",
                self.pinion_bore_radius_mm,
                above(0.0),
            )? * MM,
            bore_radius_2: c.range(
                "wheel_bore_radius_mm",
                self.wheel_bore_radius_mm,
                above(0.0),
            )? * MM,
            profile_shift_1: c.range(
                "pinion_profile_shift",
                self.pinion_profile_shift,
                -1.0..=1.5,
            )?,
            profile_shift_2: c.range(
                "wheel_profile_shift",
                self.wheel_profile_shift,
                -1.0..=1.5,
            )?,
        };
        if self.dedendum_coefficient <= self.addendum_coefficient {
            return Err(ConfigError::Geometry {
                source_name: c.source("dedendum_coefficient"),
                keys: "addendum_coefficient, dedendum_coefficient".into(),
                reason: format!(
                    "dedendum coefficient {} must exceed the addendum coefficient {} (no bottom clearance)",
                    self.dedendum_coefficient, self.addendum_coefficient
                ),
            });
        }
        Ok(gear)
    }

    fn validate_material(&self, c: &Check<'_>) -> Result<Material, ConfigError> {
        Ok(Material {
            youngs_modulus: c.range("youngs_modulus_gpa", self.youngs_modulus_gpa, 1.0..=1000.0)?
                * 1e9,
            poisson_ratio: c.range("poisson_ratio", self.poisson_ratio, 0.0..0.5)?,
            density: c.range("density_kg_per_m3", self.density_kg_per_m3, 100.0..=30000.0)?,
        })
    }

    fn validate_wear(&self, c: &Check<'_>) -> Result<WearParams, ConfigError> {
        let coefficient = c.range(
            "wear_coefficient_m2_per_n",
            self.wear_coefficient_m2_per_n,
            0.0..=1e-12,
        )?;
        let steps = c.count("wear_steps", self.wear_steps, 1..=1000)?;
        let torque = c.range("wear_load_torque_nm", self.wear_load_torque_nm, 0.0..=1e6)?;
        let min_thickness_fraction = c.range(
            "wear_limit_thickness_fraction",
            self.wear_limit_thickness_fraction,
            0.05..=0.95,
        )?;
        Ok(WearParams {
            coefficient,
            steps,
            // 0: the wear accrued under the operating torque.
            load_torque: (torque > 0.0).then_some(torque),
            min_thickness_fraction,
        })
    }

    fn validate_friction(&self, c: &Check<'_>) -> Result<FrictionParams, ConfigError> {
        Ok(FrictionParams {
            roughness: c.range("surface_roughness_um", self.surface_roughness_um, 0.0..1.13)? * UM,
            viscosity: c.range(
                "lubricant_viscosity_pa_s",
                self.lubricant_viscosity_pa_s,
                above(0.0),
            )?,
            min_sliding_speed: c.range(
                "friction_min_sliding_speed_m_per_s",
                self.friction_min_sliding_speed_m_per_s,
                above(0.0),
            )?,
            mu_max: c.range("friction_mu_max", self.friction_mu_max, 0.0..=1.0)?,
        })
    }

    fn validate_mesh(&self, c: &Check<'_>) -> Result<MeshDiscretisation, ConfigError> {
        Ok(MeshDiscretisation {
            slices: c.count("mesh_slices", self.mesh_slices, 1..=2000)? as usize,
            profile_points: c.count("profile_points", self.profile_points, 8..=20000)? as usize,
            table_points: c.count("mesh_table_points", self.mesh_table_points, 16..=65536)?
                as usize,
        })
    }

    fn validate_operating(&self, c: &Check<'_>) -> Result<Operating, ConfigError> {
        Ok(Operating {
            load_torque: c.range("load_torque_nm", self.load_torque_nm, lo_open(0.0..=1e6))?,
            pinion_speed: rpm_to_rad_per_s(c.range("speed_rpm", self.speed_rpm, 1.0..=1e5)?),
            wear_cycles: c.range("wear_cycles", self.wear_cycles, 0.0..=1e13)?,
        })
    }

    fn validate_dynamics(&self, c: &Check<'_>) -> Result<DynamicsParams, ConfigError> {
        let span = |key: &str, v: f64| c.range(key, v, 5.0..=2000.0).map(|v| v * MM);
        let ratio = |key: &str, v: f64| c.range(key, v, 0.0..=1.0);
        let pinion = RawBearing {
            shaft: "pinion",
            rollers: self.pinion_bearing_rollers,
            contact_angle_deg: self.pinion_bearing_contact_angle_deg,
            roller_length_mm: self.pinion_bearing_roller_length_mm,
            roller_diameter_mm: self.pinion_bearing_roller_diameter_mm,
            pitch_radius_mm: self.pinion_bearing_pitch_radius_mm,
            clearance_um: self.pinion_bearing_clearance_um,
            node_mass_kg: self.pinion_bearing_node_mass_kg,
        };
        let wheel = RawBearing {
            shaft: "wheel",
            rollers: self.wheel_bearing_rollers,
            contact_angle_deg: self.wheel_bearing_contact_angle_deg,
            roller_length_mm: self.wheel_bearing_roller_length_mm,
            roller_diameter_mm: self.wheel_bearing_roller_diameter_mm,
            pitch_radius_mm: self.wheel_bearing_pitch_radius_mm,
            clearance_um: self.wheel_bearing_clearance_um,
            node_mass_kg: self.wheel_bearing_node_mass_kg,
        };
        Ok(DynamicsParams {
            spans: [
                span("bearing1_to_pinion_mm", self.bearing1_to_pinion_mm)?,
                span("bearing2_to_pinion_mm", self.bearing2_to_pinion_mm)?,
                span("bearing3_to_wheel_mm", self.bearing3_to_wheel_mm)?,
                span("bearing4_to_wheel_mm", self.bearing4_to_wheel_mm)?,
            ],
            bearings: [pinion.validate(c)?, wheel.validate(c)?],
            mesh_damping_ratio: ratio("mesh_damping_ratio", self.mesh_damping_ratio)?,
            mesh_damping_model: match self.mesh_damping_model.as_str() {
                "contact" => MeshDampingModel::Contact,
                "ungated" => MeshDampingModel::Ungated,
                other => {
                    return Err(c.err(
                        "mesh_damping_model",
                        format!("\"{other}\""),
                        "must be \"contact\" or \"ungated\"",
                    ))
                }
            },
            shaft_damping_ratio: ratio("shaft_damping_ratio", self.shaft_damping_ratio)?,
            bearing_damping_ratio: ratio("bearing_damping_ratio", self.bearing_damping_ratio)?,
            backlash_half_width: c.range(
                "backlash_half_width_um",
                self.backlash_half_width_um,
                0.0..=1000.0,
            )? * UM,
            static_te_amplitude: c.range(
                "static_te_amplitude_um",
                self.static_te_amplitude_um,
                0.0..=100.0,
            )? * UM,
            speed_regulation_time_constant: c.range(
                "speed_regulation_time_constant_s",
                self.speed_regulation_time_constant_s,
                1e-4..=100.0,
            )?,
            steps_per_mesh_period: c.count(
                "steps_per_mesh_period",
                self.steps_per_mesh_period,
                8..=100_000,
            )?,
            max_step: UM * c.range("max_step_us", self.max_step_us, 0.01..=1000.0)?,
        })
    }

    fn validate_telemetry(&self, c: &Check<'_>) -> Result<TelemetryParams, ConfigError> {
        let fs = c.range("sample_rate_hz", self.sample_rate_hz, 1000.0..=1e6)?;
        let steps = c.count("steps_per_sample", self.steps_per_sample, 2..=64)? as usize;
        let block = c.count("block_samples", self.block_samples, 16..=1 << 20)? as usize;
        let ppr = c.count(
            "tacho_pulses_per_rev",
            self.tacho_pulses_per_rev,
            1..=10_000,
        )?;
        let sensors = self
            .sensors
            .iter()
            .map(|(name, raw)| raw.validate(c, name, fs))
            .collect::<Result<_, _>>()?;
        Ok(TelemetryParams {
            sample_rate: fs,
            steps_per_sample: steps,
            block_samples: block,
            tacho_pulses_per_rev: ppr,
            sensors,
        })
    }

    fn validate_node(&self, c: &Check<'_>) -> Result<NodeParams, ConfigError> {
        let sensor_reliable = match self.sensor_reliability.as_str() {
            "reliable" => true,
            "best_effort" => false,
            other => {
                return Err(c.err(
                    "sensor_reliability",
                    format!("\"{other}\""),
                    "must be \"reliable\" or \"best_effort\"",
                ))
            }
        };
        let end_of_life = match self.end_of_life.as_str() {
            "stop" => EndOfLife::Stop,
            "hold" => EndOfLife::Hold,
            other => {
                return Err(c.err(
                    "end_of_life",
                    format!("\"{other}\""),
                    "must be \"stop\" or \"hold\"",
                ))
            }
        };
        let block_rate = self.sample_rate_hz / self.block_samples.max(1) as f64;
        let indicator_rate_hz = c.range(
            "indicator_rate_hz",
            self.indicator_rate_hz,
            0.0..=block_rate,
        )?;
        let indicator_window_samples = c.count(
            "indicator_window_samples",
            self.indicator_window_samples,
            64..=1 << 22,
        )? as usize;
        let foxglove_port = c.count("foxglove_port", self.foxglove_port, 0..=65535)?;
        let foxglove_address: std::net::IpAddr = self.foxglove_address.parse().map_err(|_| {
            c.err(
                "foxglove_address",
                format!("\"{}\"", self.foxglove_address),
                "must be an IP address (127.0.0.1 = this machine only, 0.0.0.0 = every interface)",
            )
        })?;
        let foxglove = (foxglove_port > 0)
            .then(|| std::net::SocketAddr::new(foxglove_address, foxglove_port as u16));
        let record_compression = match self.record_compression.as_str() {
            "zstd" => Compression::Zstd,
            "lz4" => Compression::Lz4,
            "none" => Compression::None,
            other => {
                return Err(c.err(
                    "record_compression",
                    format!("\"{other}\""),
                    "must be \"zstd\", \"lz4\" or \"none\"",
                ))
            }
        };
        if self.record_dir.trim().is_empty() {
            return Err(c.err("record_dir", "\"\"", "must name a directory"));
        }
        let split_mb = c.range("record_split_size_mb", self.record_split_size_mb, 0.0..=1e7)?;
        let split_s = c.range(
            "record_split_duration_s",
            self.record_split_duration_s,
            0.0..=1e7,
        )?;
        Ok(NodeParams {
            realtime_factor: c.range("realtime_factor", self.realtime_factor, 0.0..=1000.0)?,
            lookahead_s: c.range("lookahead_s", self.lookahead_s, lo_open(0.0..=10.0))?,
            speed_ramp: rpm_to_rad_per_s(c.range(
                "speed_ramp_rpm_per_s",
                self.speed_ramp_rpm_per_s,
                lo_open(0.0..=1e7),
            )?),
            wear_rate: c.range("wear_rate", self.wear_rate, 0.0..=1e9)?,
            end_of_life,
            indicator_rate_hz,
            indicator_window_samples,
            foxglove,
            sensor_reliable,
            record: self.record,
            record_dir: self.record_dir.clone(),
            record_compression,
            record_split_size: (split_mb > 0.0).then_some((split_mb * 1e6) as u64),
            record_split_duration: (split_s > 0.0).then_some(split_s),
        })
    }
}

impl RawSensor {
    /// Checks one accelerometer `name` for output rate `fs` (Hz) and converts it to SI.
    fn validate(&self, c: &Check<'_>, name: &str, fs: f64) -> Result<SensorSpec, ConfigError> {
        use crate::dynamics::dof::Dof;
        let key = |field: &str| format!("sensors.{name}.{field}");
        let ok_name = !name.is_empty()
            && name
                .chars()
                .all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '_')
            && !name.starts_with(|ch: char| ch.is_ascii_digit());
        if !ok_name {
            return Err(c.err(
                &key("name"),
                format!("\"{name}\""),
                "a sensor name must be lower-case letters, digits and _, not starting with a digit (it becomes a ROS topic name)",
            ));
        }
        let axis = match self.direction.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            other => {
                return Err(c.err(
                    &key("direction"),
                    format!("\"{other}\""),
                    "must be x, y or z",
                ));
            }
        };
        let dof = match self.location.as_str() {
            "bearing1" => Dof::ALL[Dof::bearing_x(0) + axis],
            "bearing2" => Dof::ALL[Dof::bearing_x(1) + axis],
            "bearing3" => Dof::ALL[Dof::bearing_x(2) + axis],
            "bearing4" => Dof::ALL[Dof::bearing_x(3) + axis],
            "pinion" => Dof::ALL[Dof::gear_x(0) + axis],
            "wheel" => Dof::ALL[Dof::gear_x(1) + axis],
            other => {
                return Err(c.err(
                    &key("location"),
                    format!("\"{other}\""),
                    "must be bearing1, bearing2, bearing3, bearing4, pinion or wheel",
                ));
            }
        };
        let adc_bits = c.count(&key("adc_bits"), self.adc_bits, 8..=32)?;
        let g = STANDARD_GRAVITY;
        let piezo = crate::sensor::piezo::PiezoConfig {
            sensitivity: c.range(
                &key("sensitivity_mv_per_g"),
                self.sensitivity_mv_per_g,
                0.01..=100_000.0,
            )? * 1e-3
                / g,
            resonance_frequency: c.range(
                &key("resonance_frequency_hz"),
                self.resonance_frequency_hz,
                0.5 * fs..=200_000.0,
            )?,
            resonance_q: c.range(&key("resonance_q"), self.resonance_q, 0.5..=1000.0)?,
            high_pass_corner: c.range(
                &key("high_pass_corner_hz"),
                self.high_pass_corner_hz,
                0.01..=0.05 * fs,
            )?,
            full_scale: c.range(&key("full_scale_g"), self.full_scale_g, 0.01..=1e6)? * g,
            adc_bits,
            noise_density: c.range(
                &key("noise_density_ug_per_sqrt_hz"),
                self.noise_density_ug_per_sqrt_hz,
                0.0..=1e7,
            )? * 1e-6
                * g,
            seed: self.seed,
        };
        Ok(SensorSpec {
            name: name.to_string(),
            location: self.location.clone(),
            dof,
            piezo,
        })
    }
}

/// The parameter keys a geometry error involves, the one to blame first (a gear's profile
/// shift first when it is not zero).
fn geometry_keys(e: &GeometryError) -> Vec<&'static str> {
    use GeometryError as E;
    let gear_keys = |gear: &Member, shift: f64, rest: &[&'static str]| {
        let (teeth, shift_key) = match gear {
            Member::Pinion => ("pinion_teeth", "pinion_profile_shift"),
            Member::Wheel => ("wheel_teeth", "wheel_profile_shift"),
        };
        let mut keys = if shift != 0.0 {
            vec![shift_key, teeth]
        } else {
            vec![teeth, shift_key]
        };
        keys.extend_from_slice(rest);
        keys
    };
    match e {
        E::Undercut { gear, shift, .. } => gear_keys(
            gear,
            *shift,
            &["helix_angle_deg", "normal_pressure_angle_deg"],
        ),
        E::PointedTip {
            gear: Member::Pinion,
            ..
        } => vec!["pinion_profile_shift", "addendum_coefficient"],
        E::PointedTip {
            gear: Member::Wheel,
            ..
        } => vec!["wheel_profile_shift", "addendum_coefficient"],
        E::ThinRim {
            gear: Member::Pinion,
            ..
        } => vec!["pinion_bore_radius_mm"],
        E::ThinRim {
            gear: Member::Wheel,
            ..
        } => vec!["wheel_bore_radius_mm"],
        E::Interference {
            gear: Member::Pinion,
            ..
        } => vec![
            "pinion_profile_shift",
            "wheel_profile_shift",
            "wheel_teeth",
            "addendum_coefficient",
        ],
        E::Interference {
            gear: Member::Wheel,
            ..
        } => vec![
            "wheel_profile_shift",
            "pinion_profile_shift",
            "pinion_teeth",
            "addendum_coefficient",
        ],
        E::NoWorkingPressureAngle { .. } => vec!["pinion_profile_shift", "wheel_profile_shift"],
        E::ContactRatioBelowOne { .. } => vec![
            "addendum_coefficient",
            "normal_pressure_angle_deg",
            "pinion_profile_shift",
            "wheel_profile_shift",
        ],
        E::TooManyPairs { .. } => vec!["face_width_mm", "helix_angle_deg"],
    }
}
