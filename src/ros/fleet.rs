//! A fleet: several gearboxes in one process (`gearbox-sim run --fleet FILE`), each a ROS 2
//! node in its own namespace with its own parameters, parameter services, recorder and
//! diagnostics, all on one DDS participant, as ROS 2 nodes in one process share one context.
//!
//! # The file
//! ```yaml
//! instances:
//!   - namespace: /gb1
//!   - namespace: /gb2
//!     params_file: worn.yaml        # relative to this file's folder
//!     set: {speed_rpm: 3000, wear_cycles: 1.0e8}
//! ```
//! Each instance's parameters are the command line's (defaults, `--params-file`, `--set`,
//! `--ros-args -p`: what all instances share), then its `params_file`, then its `set`.
//!
//! # What a fleet holds the instances to
//! - namespaces valid and distinct (they name the nodes: `<namespace>/gearbox_sim`);
//! - one `realtime_factor` for all: they share the wall clock, and only the first publishes
//!   `/clock` (when the pace is not real time);
//! - each records under `record_dir/<namespace>` (the bags of two instances never collide);
//! - a live Foxglove view only on distinct ports.
//!
//! A bad entry is refused at start, naming its index and key; nothing is created.

use std::path::Path;

use serde::Deserialize;
use serde_json::{Map, Value};

use crate::config::{ParamLayers, Params};

/// The most instances one fleet may hold.
pub const MAX_INSTANCES: usize = 64;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFleet {
    instances: Vec<RawInstance>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInstance {
    namespace: String,
    #[serde(default)]
    params_file: Option<String>,
    #[serde(default)]
    set: Map<String, Value>,
}

/// One instance of a fleet, its parameters layered and validated.
#[derive(Debug, Clone)]
pub struct FleetInstance {
    /// Namespace, `/a` or `/a/b`.
    pub namespace: String,
    pub layers: ParamLayers,
    pub params: Params,
}

/// A fleet file that cannot be used, with what is wrong and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FleetError {
    #[error("{file}: {reason}")]
    File { file: String, reason: String },
    #[error("{file}: instances[{index}].{key}: {reason}")]
    Instance {
        file: String,
        index: usize,
        key: String,
        reason: String,
    },
}

/// Parses the fleet file `text` (named `file` in errors; `params_file` entries are read
/// relative to `dir`), each instance layered over `base` (the command line's layers).
pub fn parse_fleet(
    file: &str,
    text: &str,
    dir: &Path,
    base: &ParamLayers,
) -> Result<Vec<FleetInstance>, FleetError> {
    let raw: RawFleet = serde_saphyr::from_str(text).map_err(|e| FleetError::File {
        file: file.to_string(),
        reason: crate::config::yaml_message(&e),
    })?;
    let bad = |index: usize, key: &str, reason: String| FleetError::Instance {
        file: file.to_string(),
        index,
        key: key.to_string(),
        reason,
    };
    if raw.instances.is_empty() || raw.instances.len() > MAX_INSTANCES {
        return Err(FleetError::File {
            file: file.to_string(),
            reason: format!(
                "instances: {} entries; a fleet holds 1 to {MAX_INSTANCES}",
                raw.instances.len()
            ),
        });
    }
    let mut out: Vec<FleetInstance> = Vec::with_capacity(raw.instances.len());
    for (index, entry) in raw.instances.into_iter().enumerate() {
        let ns = entry.namespace;
        if !super::args::valid_namespace(&ns) || ns == "/" {
            return Err(bad(
                index,
                "namespace",
                format!("`{ns}`: must be /name or /a/b (letters, digits, _; not / alone)"),
            ));
        }
        if let Some(j) = out.iter().position(|o| o.namespace == ns) {
            return Err(bad(
                index,
                "namespace",
                format!("`{ns}` is instances[{j}]'s too; each gearbox needs its own"),
            ));
        }
        let mut layers = base.clone();
        if let Some(p) = &entry.params_file {
            let path = dir.join(p);
            let name = path.display().to_string();
            let text = std::fs::read_to_string(&path)
                .map_err(|e| bad(index, "params_file", format!("{name}: {e}")))?;
            layers
                .apply_file(&name, &text)
                .map_err(|e| bad(index, "params_file", e.to_string()))?;
        }
        let source = format!("{file}: instances[{index}].set");
        for (key, value) in entry.set {
            layers
                .set_value(&source, &key, value)
                .map_err(|e| bad(index, &format!("set.{key}"), e.to_string()))?;
        }
        // Its bags under record_dir/<namespace> (a record_dir that is not a string is left to
        // the validation to name).
        if let Some(Value::String(record_dir)) = layers.get("record_dir") {
            let dir = Path::new(record_dir).join(ns.trim_start_matches('/'));
            layers
                .set_value(
                    "fleet (record_dir/<namespace>)",
                    "record_dir",
                    Value::String(dir.display().to_string()),
                )
                .map_err(|e| bad(index, "record_dir", e.to_string()))?;
        }
        // A value of this entry's `set` is named by its source already (the file and entry):
        // said once, not twice.
        let params = layers.validate().map_err(|e| {
            let m = e.to_string();
            let m = m
                .strip_prefix(&format!("{source}: "))
                .map_or(m.clone(), str::to_string);
            bad(index, "set", m)
        })?;
        if let Some(o) = out.first() {
            let (a, b) = (o.params.node.realtime_factor, params.node.realtime_factor);
            if a != b {
                return Err(bad(
                    index,
                    "set.realtime_factor",
                    format!("{b}, but instances[0] runs at {a}: a fleet shares one pace"),
                ));
            }
        }
        if let Some(addr) = params.node.foxglove {
            if let Some(j) = out
                .iter()
                .position(|o| o.params.node.foxglove == Some(addr))
            {
                return Err(bad(
                    index,
                    "set.foxglove_port",
                    format!("{addr} is instances[{j}]'s live view too; give each its own port"),
                ));
            }
        }
        out.push(FleetInstance {
            namespace: ns,
            layers,
            params,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<FleetInstance>, FleetError> {
        parse_fleet("fleet.yaml", text, Path::new("."), &ParamLayers::defaults())
    }

    #[test]
    fn instances_take_their_own_parameters_over_the_shared_ones() {
        let mut base = ParamLayers::defaults();
        base.apply_override("wear_cycles=2e8").unwrap();
        let f = parse_fleet(
            "fleet.yaml",
            "instances:\n  - namespace: /gb1\n  - namespace: /line/gb2\n    set: {speed_rpm: 3000, wear_cycles: 1.0e8}\n",
            Path::new("."),
            &base,
        )
        .unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].namespace, "/gb1");
        assert_eq!(f[0].params.operating.wear_cycles, 2e8, "the shared layer");
        assert_eq!(f[1].params.operating.wear_cycles, 1e8, "its own set wins");
        let rpm = f[1].params.operating.pinion_speed * 60.0 / (2.0 * std::f64::consts::PI);
        assert!((rpm - 3000.0).abs() < 1e-9, "{rpm}");
        assert_eq!(f[0].params.node.record_dir, "bags/gb1");
        assert_eq!(f[1].params.node.record_dir, "bags/line/gb2");
    }

    #[test]
    fn a_bad_entry_is_refused_with_its_index_and_key() {
        let cases = [
            (
                "instances:\n  - namespace: /a\n  - namespace: /a\n",
                "instances[1].namespace",
            ),
            ("instances:\n  - namespace: gb1\n", "instances[0].namespace"),
            (
                "instances:\n  - namespace: /a\n  - namespace: /b\n    set: {speed_rpm: -5}\n",
                "instances[1].set",
            ),
            (
                "instances:\n  - namespace: /a\n  - namespace: /b\n    set: {sped_rpm: 5}\n",
                "instances[1].set.sped_rpm",
            ),
            (
                "instances:\n  - namespace: /a\n  - namespace: /b\n    set: {realtime_factor: 2}\n",
                "instances[1].set.realtime_factor",
            ),
            (
                "instances:\n  - namespace: /a\n    set: {foxglove_port: 8765}\n  - namespace: /b\n    set: {foxglove_port: 8765}\n",
                "instances[1].set.foxglove_port",
            ),
            (
                "instances:\n  - namespace: /a\n    params_file: missing.yaml\n",
                "instances[0].params_file",
            ),
        ];
        for (text, want) in cases {
            let e = parse(text).expect_err(text).to_string();
            assert!(e.starts_with("fleet.yaml: "), "{e}");
            assert!(e.contains(want), "{text}: {e} (want {want})");
        }
        // An out-of-range value of an entry's `set`: where, then what, once.
        let e = parse("instances:\n  - namespace: /a\n    set: {lookahead_s: 0}\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "fleet.yaml: instances[0].set: parameter `lookahead_s` = 0: must be in (0, 10]"
        );
        for text in ["instances: []\n", "instance:\n  - namespace: /a\n"] {
            let e = parse(text).expect_err(text).to_string();
            assert!(
                e.starts_with("fleet.yaml: ") && e.contains("instance"),
                "{e}"
            );
        }
    }
}
