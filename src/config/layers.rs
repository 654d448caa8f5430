//! Layering: the built-in defaults, parameter files in the ROS 2 form and `name=value`
//! overrides, each value remembering the source that set it; YAML parse errors with their
//! line; the closest known key for a misspelt one.

use super::*;

/// A parameter set being assembled from layers: defaults, files, overrides.
#[derive(Debug, Clone)]
pub struct ParamLayers {
    values: Map<String, Value>,
    sources: BTreeMap<String, String>,
}

/// The first line of a serde-saphyr error without its `error: ` prefix: the message the
/// parsers of this crate (params files, fleet files, dataset matrices) give.
pub(crate) fn yaml_message(err: &serde_saphyr::Error) -> String {
    let full = err.to_string();
    let first = full.lines().next().unwrap_or("").trim();
    first.strip_prefix("error: ").unwrap_or(first).to_string()
}

/// One-line message of a serde-saphyr error, with the key of the offending line when the
/// error has a line number.
fn yaml_error(source_name: &str, text: &str, err: &serde_saphyr::Error) -> ConfigError {
    let first = yaml_message(err);
    let key = first
        .strip_prefix("line ")
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse::<usize>().ok())
        .and_then(|n| text.lines().nth(n.wrapping_sub(1)))
        .and_then(|line| line.split_once(':'))
        .map(|(k, _)| k.trim().trim_start_matches("- ").to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('#'));
    ConfigError::Syntax {
        source_name: source_name.to_string(),
        message: match key {
            Some(k) => format!("{first} (key `{k}`)"),
            None => first,
        },
    }
}

/// The `ros__parameters` map of a parameter-file document. Accepts the node name, `/**`, or
/// a single node key of any name (ROS 2 tools write `/gearbox_sim` too).
fn ros_parameters(source_name: &str, doc: Value) -> Result<Map<String, Value>, ConfigError> {
    let shape = |message: String| ConfigError::Shape {
        source_name: source_name.to_string(),
        message,
    };
    let Value::Object(top) = doc else {
        return Err(shape(format!(
            "expected a map `{NODE_NAME}: {{ros__parameters: {{...}}}}` at the top level"
        )));
    };
    let node = top
        .iter()
        .find(|(k, _)| {
            let k = k.trim_start_matches('/');
            k == NODE_NAME || k == "**"
        })
        .or_else(|| {
            if top.len() == 1 {
                top.iter().next()
            } else {
                None
            }
        })
        .ok_or_else(|| {
            shape(format!(
                "no `{NODE_NAME}:` (or `/**:`) node at the top level"
            ))
        })?;
    let Value::Object(inner) = node.1 else {
        return Err(shape(format!(
            "`{}` must hold a map with `ros__parameters`",
            node.0
        )));
    };
    match inner.get("ros__parameters") {
        Some(Value::Object(p)) => Ok(p.clone()),
        Some(_) => Err(shape(
            "`ros__parameters` must be a map of name: value".into(),
        )),
        None => Err(shape(format!("`{}` has no `ros__parameters` map", node.0))),
    }
}

impl ParamLayers {
    /// The built-in defaults.
    pub fn defaults() -> Self {
        let doc: Value = serde_saphyr::from_str(DEFAULT_PARAMS_YAML)
            .expect("the compiled-in params/default.yaml parses (checked by tests)");
        let values = ros_parameters(DEFAULT_PARAMS_NAME, doc)
            .expect("the compiled-in params/default.yaml has the ROS 2 form (checked by tests)");
        let sources = values
            .keys()
            .map(|k| (k.clone(), DEFAULT_PARAMS_NAME.to_string()))
            .collect();
        Self { values, sources }
    }

    /// Layers a params-file text (ROS 2 form) over the current values.
    pub fn apply_file(&mut self, source_name: &str, text: &str) -> Result<(), ConfigError> {
        let doc: Value =
            serde_saphyr::from_str(text).map_err(|e| yaml_error(source_name, text, &e))?;
        let map = ros_parameters(source_name, doc)?;
        for (k, v) in map {
            self.set_value(source_name, &k, v)?;
        }
        Ok(())
    }

    /// Applies one `name=value` override; the value is read as a YAML scalar.
    pub fn apply_override(&mut self, argument: &str) -> Result<(), ConfigError> {
        let (name, text) = argument
            .split_once('=')
            .ok_or_else(|| ConfigError::BadOverride {
                argument: argument.to_string(),
            })?;
        let name = name.trim();
        let source = format!("--set {name}");
        let value: Value =
            serde_saphyr::from_str(text.trim()).map_err(|e| ConfigError::OutOfRange {
                source_name: source.clone(),
                key: name.to_string(),
                value: text.to_string(),
                reason: yaml_message(&e),
            })?;
        self.set_value(&source, name, value)
    }

    /// Sets one parameter from an already-typed value (ROS parameter updates use this).
    pub fn set_value(
        &mut self,
        source_name: &str,
        key: &str,
        value: Value,
    ) -> Result<(), ConfigError> {
        if let Some((head, path)) = key.split_once('.') {
            // A nested parameter, e.g. `sensors.bearing1_radial.noise_density_ug_per_sqrt_hz`.
            let unknown = || ConfigError::UnknownKey {
                source_name: source_name.to_string(),
                key: key.to_string(),
                hint: String::new(),
            };
            let mut node = self.values.get_mut(head).ok_or_else(unknown)?;
            let parts: Vec<&str> = path.split('.').collect();
            for (i, part) in parts.iter().enumerate() {
                let Value::Object(map) = node else {
                    return Err(unknown());
                };
                if i + 1 == parts.len() {
                    if !map.contains_key(*part) {
                        return Err(unknown());
                    }
                    map.insert(part.to_string(), value);
                    break;
                }
                node = map.get_mut(*part).ok_or_else(unknown)?;
            }
            self.sources
                .insert(head.to_string(), source_name.to_string());
            return Ok(());
        }
        if !self.values.contains_key(key) {
            let hint = closest_key(key, self.values.keys().map(String::as_str))
                .map(|k| format!(" (did you mean `{k}`?)"))
                .unwrap_or_default();
            return Err(ConfigError::UnknownKey {
                source_name: source_name.to_string(),
                key: key.to_string(),
                hint,
            });
        }
        self.values.insert(key.to_string(), value);
        self.sources
            .insert(key.to_string(), source_name.to_string());
        Ok(())
    }

    /// The current raw value of a key.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.values.get(key)
    }

    /// All keys, sorted.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.values.keys().map(String::as_str)
    }

    /// Typed raw parameters (types checked, ranges not yet).
    pub fn raw(&self) -> Result<RawParams, ConfigError> {
        let value = Value::Object(self.values.clone());
        serde_path_to_error::deserialize::<_, RawParams>(value).map_err(|e| {
            let key = e.path().to_string();
            // Nested keys (`sensors.NAME.FIELD`) are looked up along their path.
            let mut node = None;
            for (i, part) in key.split('.').enumerate() {
                node = if i == 0 {
                    self.values.get(part)
                } else {
                    node.and_then(|v: &Value| v.get(part))
                };
            }
            let value = node.map(value_text).unwrap_or_default();
            let head = key.split('.').next().unwrap_or("").to_string();
            ConfigError::WrongType {
                source_name: self
                    .sources
                    .get(&head)
                    .cloned()
                    .unwrap_or_else(|| DEFAULT_PARAMS_NAME.to_string()),
                key,
                value,
                reason: e.into_inner().to_string(),
            }
        })
    }

    /// Types, ranges and geometry checked; SI.
    pub fn validate(&self) -> Result<Params, ConfigError> {
        self.raw()?.validate_with_sources(&self.sources)
    }
}

/// The known key nearest to an unknown one (edit distance ≤ 3), for "did you mean".
fn closest_key<'a>(key: &str, known: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    fn dist(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut prev: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut cur = vec![i + 1];
            for (j, cb) in b.iter().enumerate() {
                let sub = prev[j] + usize::from(ca != *cb);
                cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
            }
            prev = cur;
        }
        prev[b.len()]
    }
    known
        .map(|k| (dist(key, k), k))
        .filter(|(d, _)| *d <= 3)
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

/// Loads the defaults, an optional params file `(name, text)`, and overrides; validates.
pub fn load(file: Option<(&str, &str)>, overrides: &[String]) -> Result<Params, ConfigError> {
    let mut layers = ParamLayers::defaults();
    if let Some((name, text)) = file {
        layers.apply_file(name, text)?;
    }
    for o in overrides {
        layers.apply_override(o)?;
    }
    layers.validate()
}
