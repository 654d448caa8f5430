//! The run matrix of a dataset: its YAML form, its expansion into numbered runs, and each run's
//! seed.
//!
//! # The matrix file
//! ```yaml
//! seed: 42                 # master seed (0 … 2⁶³ − 1)
//! duration_s: 2.0          # recorded per run, s (after the transient)
//! transient_s: 0.05        # optional: computed and discarded before recording, s
//! params_file: base.yaml   # optional: layered over params/default.yaml, as --params-file
//! set: {load_torque_nm: 150}          # optional fixed overrides of every run
//! axes:                    # optional: the full factorial of these parameter keys
//!   speed_rpm: [1500, 3000]
//!   wear_cycles: [0, 1e8, 3e8]
//! repeats: 2               # optional (default 1): runs per combination, seeds differ
//! runs:                    # optional: hand-picked combinations, after the factorial
//!   - {pinion_crack_depth_mm: 0.5, speed_rpm: 3000}
//! ```
//!
//! # Run numbering
//! The factorial's combinations come first, in row-major order of the axes as written (the
//! last axis varies fastest), then the `runs:` entries in order; each combination gives
//! `repeats` consecutive runs. Run `index` is 0-based; its id is `run-NNNNNN`.
//!
//! # Seeds
//! Run `i` has the seed s_i = SplitMix64(master + (i + 1)·γ) mod 2⁶³, γ = 0x9E3779B97F4A7C15
//! (the (i + 1)-th output of a SplitMix64 stream started at the master seed, Steele, Lea &
//! Flood 2014, with its top bit cleared so it is a non-negative int64 in every reader). It
//! becomes the run's `manufacturing_seed` (pitch deviations, run-out phases, bearing cage
//! slip), and sensor k (0-based, in name order) gets `sensors.<name>.seed` = the (k + 1)-th
//! output of a SplitMix64 stream started at s_i, also mod 2⁶³. These are every random input
//! of a run. A key given in `set:`, `axes:` or `runs:` (e.g. `manufacturing_seed`) wins over
//! the derived value.

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use serde_json::Value;

use super::DatasetError;
use crate::config::ParamLayers;

/// SplitMix64's increment γ (the golden ratio × 2⁶⁴).
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;
/// Seeds are kept below 2⁶³ (non-negative int64 in ROS parameters, Parquet and pandas).
const SEED_MASK: u64 = (1 << 63) - 1;

/// SplitMix64's output function (Steele, Lea & Flood 2014, "Fast splittable pseudorandom
/// number generators").
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The k-th output (k ≥ 1) of a SplitMix64 stream started at `seed`, mod 2⁶³.
pub fn splitmix64(seed: u64, k: u64) -> u64 {
    mix(seed.wrapping_add(k.wrapping_mul(GAMMA))) & SEED_MASK
}

/// The seed of run `index` of a matrix with master seed `master`.
pub fn run_seed(master: u64, index: usize) -> u64 {
    splitmix64(master, index as u64 + 1)
}

/// The noise seed of sensor `k` (0-based, in name order) of a run with seed `run_seed`.
pub fn sensor_seed(run_seed: u64, k: usize) -> u64 {
    splitmix64(run_seed, k as u64 + 1)
}

/// A YAML map read in the order it is written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ordered(pub Vec<(String, Value)>);

impl<'de> Deserialize<'de> for Ordered {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Ordered;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map of parameter: value")
            }
            fn visit_unit<E: de::Error>(self) -> Result<Ordered, E> {
                Ok(Ordered::default())
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Ordered, A::Error> {
                let mut v = Vec::new();
                while let Some((k, val)) = m.next_entry::<String, Value>()? {
                    if v.iter().any(|(key, _)| *key == k) {
                        return Err(de::Error::custom(format!("`{k}` is given twice")));
                    }
                    v.push((k, val));
                }
                Ok(Ordered(v))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMatrix {
    seed: u64,
    duration_s: f64,
    #[serde(default)]
    transient_s: Option<f64>,
    #[serde(default)]
    params_file: Option<String>,
    #[serde(default)]
    set: Ordered,
    #[serde(default)]
    axes: Ordered,
    #[serde(default)]
    repeats: Option<u64>,
    #[serde(default)]
    runs: Vec<Ordered>,
}

/// Simulated time discarded before recording when the matrix gives no `transient_s`, s:
/// five time constants of the speed regulation (`speed_regulation_time_constant_s` = 10 ms:
/// the start-up's speed error has decayed to e⁻⁵ < 1 %) and ten of the lateral modes' decay
/// (a few ms); rounded up to whole telemetry blocks (10 ms at the defaults).
pub const DEFAULT_TRANSIENT_S: f64 = 0.05;

/// Most runs a matrix may expand to.
pub const MAX_RUNS: usize = 1_000_000;

/// A validated matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    /// Master seed (< 2⁶³).
    pub seed: u64,
    /// Recorded simulated time per run, s (rounded up to whole blocks when run).
    pub duration_s: f64,
    /// Simulated time discarded before recording, s (rounded up to whole blocks).
    pub transient_s: f64,
    /// Base params file, as written (relative paths are relative to the matrix file).
    pub params_file: Option<String>,
    /// Fixed overrides of every run.
    pub set: Vec<(String, Value)>,
    /// The factorial's axes, in order, each with its values.
    pub axes: Vec<(String, Vec<Value>)>,
    /// Runs per combination.
    pub repeats: usize,
    /// Hand-picked combinations.
    pub runs: Vec<Vec<(String, Value)>>,
}

/// One run of a matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// 0-based run index.
    pub index: usize,
    /// `run-NNNNNN`.
    pub id: String,
    /// The run's seed ([`run_seed`]).
    pub seed: u64,
    /// The combination's parameter values (axes, or a `runs:` entry), in order.
    pub values: Vec<(String, Value)>,
    /// Which repeat of its combination (0-based).
    pub repeat: usize,
}

fn bad(source: &str, key: impl Into<String>, reason: impl Into<String>) -> DatasetError {
    DatasetError::Matrix {
        source_name: source.to_string(),
        key: key.into(),
        reason: reason.into(),
    }
}

impl Matrix {
    /// Parses and checks a matrix text (`source_name` names it in errors).
    pub fn parse(source_name: &str, text: &str) -> Result<Self, DatasetError> {
        let raw: RawMatrix = serde_saphyr::from_str(text).map_err(|e| {
            let first = crate::config::yaml_message(&e);
            let first = first.as_str();
            // serde's "unknown field `x`" and "missing field `x`" name the key.
            let key = first
                .split('`')
                .nth(1)
                .filter(|_| first.contains("field"))
                .unwrap_or("")
                .to_string();
            bad(source_name, key, first)
        })?;
        if raw.seed > SEED_MASK {
            return Err(bad(source_name, "seed", "must be below 2^63"));
        }
        if !(raw.duration_s.is_finite() && raw.duration_s > 0.0 && raw.duration_s <= 3600.0) {
            return Err(bad(
                source_name,
                "duration_s",
                format!(
                    "{}: must be a number of seconds in (0, 3600]",
                    raw.duration_s
                ),
            ));
        }
        let transient_s = raw.transient_s.unwrap_or(DEFAULT_TRANSIENT_S);
        if !(transient_s.is_finite() && (0.0..=60.0).contains(&transient_s)) {
            return Err(bad(
                source_name,
                "transient_s",
                format!("{transient_s}: must be a number of seconds in [0, 60]"),
            ));
        }
        let repeats = raw.repeats.unwrap_or(1);
        if !(1..=10_000).contains(&repeats) {
            return Err(bad(
                source_name,
                "repeats",
                format!("{repeats}: must be 1 … 10000"),
            ));
        }
        let mut axes = Vec::new();
        for (key, v) in raw.axes.0 {
            let values = match v {
                Value::Array(a) => a,
                other => {
                    return Err(bad(
                        source_name,
                        format!("axes.{key}"),
                        format!("must be a list of values, not {other}"),
                    ))
                }
            };
            if values.is_empty() {
                return Err(bad(
                    source_name,
                    format!("axes.{key}"),
                    "empty axis (give at least one value)",
                ));
            }
            if let Some(v) = values
                .iter()
                .find(|v| matches!(v, Value::Array(_) | Value::Object(_) | Value::Null))
            {
                return Err(bad(
                    source_name,
                    format!("axes.{key}"),
                    format!("{v}: a value must be a number, a string or a boolean"),
                ));
            }
            if raw.set.0.iter().any(|(k, _)| *k == key) {
                return Err(bad(
                    source_name,
                    format!("axes.{key}"),
                    "also fixed in `set:`",
                ));
            }
            axes.push((key, values));
        }
        let runs: Vec<Vec<(String, Value)>> = raw.runs.into_iter().map(|r| r.0).collect();
        for (i, r) in runs.iter().enumerate() {
            if let Some((k, v)) = r
                .iter()
                .find(|(_, v)| matches!(v, Value::Array(_) | Value::Object(_) | Value::Null))
            {
                return Err(bad(
                    source_name,
                    format!("runs[{i}].{k}"),
                    format!("{v}: a value must be a number, a string or a boolean"),
                ));
            }
        }
        let combos: usize = if axes.is_empty() {
            0
        } else {
            axes.iter()
                .try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()))
                .unwrap_or(usize::MAX)
        };
        let total = combos
            .saturating_add(runs.len())
            .saturating_mul(repeats as usize);
        if total == 0 {
            return Err(bad(
                source_name,
                "axes",
                "no runs: give `axes:` or `runs:` (or both)",
            ));
        }
        if total > MAX_RUNS {
            return Err(bad(
                source_name,
                "axes",
                format!("{total} runs: at most {MAX_RUNS}"),
            ));
        }
        Ok(Self {
            seed: raw.seed,
            duration_s: raw.duration_s,
            transient_s,
            params_file: raw.params_file,
            set: raw.set.0,
            axes,
            repeats: repeats as usize,
            runs,
        })
    }

    /// Combinations of the factorial (0 without axes).
    fn combinations(&self) -> usize {
        if self.axes.is_empty() {
            0
        } else {
            self.axes.iter().map(|(_, v)| v.len()).product()
        }
    }

    /// Number of runs.
    pub fn run_count(&self) -> usize {
        (self.combinations() + self.runs.len()) * self.repeats
    }

    /// The run of index `index` (`None` past the end).
    pub fn run(&self, index: usize) -> Option<RunSpec> {
        if index >= self.run_count() {
            return None;
        }
        let (combo, repeat) = (index / self.repeats, index % self.repeats);
        let n = self.combinations();
        let values = if combo < n {
            // Row-major: the last axis varies fastest.
            let mut rest = combo;
            let mut v: Vec<(String, Value)> = self
                .axes
                .iter()
                .rev()
                .map(|(k, vals)| {
                    let j = rest % vals.len();
                    rest /= vals.len();
                    (k.clone(), vals[j].clone())
                })
                .collect();
            v.reverse();
            v
        } else {
            self.runs[combo - n].clone()
        };
        Some(RunSpec {
            index,
            id: run_id(index),
            seed: run_seed(self.seed, index),
            values,
            repeat,
        })
    }

    /// Every run, in index order.
    pub fn all_runs(&self) -> impl Iterator<Item = RunSpec> + '_ {
        (0..self.run_count()).filter_map(|i| self.run(i))
    }

    /// The keys that vary (the axes, then the `runs:` keys not among them), in order.
    pub fn varied_keys(&self) -> Vec<String> {
        let mut keys: Vec<String> = self.axes.iter().map(|(k, _)| k.clone()).collect();
        for r in &self.runs {
            for (k, _) in r {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        keys
    }

    /// The parameter layers of `run`: `base` (defaults and the params file), the derived seeds,
    /// `set:`, then the run's values (`source_name`: the matrix file, for errors).
    pub fn layers(
        &self,
        source_name: &str,
        base: &ParamLayers,
        run: &RunSpec,
    ) -> Result<ParamLayers, DatasetError> {
        let mut layers = base.clone();
        let derived = format!("{source_name} (seed of {})", run.id);
        layers.set_value(&derived, "manufacturing_seed", Value::from(run.seed))?;
        let sensors: Vec<String> = match layers.get("sensors") {
            Some(Value::Object(m)) => m.keys().cloned().collect(),
            _ => Vec::new(),
        };
        for (k, name) in sensors.iter().enumerate() {
            layers.set_value(
                &derived,
                &format!("sensors.{name}.seed"),
                Value::from(sensor_seed(run.seed, k)),
            )?;
        }
        for (k, v) in &self.set {
            layers.set_value(&format!("{source_name} set"), k, v.clone())?;
        }
        let what = if run.index < self.combinations() * self.repeats {
            "axes"
        } else {
            "runs"
        };
        for (k, v) in &run.values {
            layers.set_value(&format!("{source_name} {what}"), k, v.clone())?;
        }
        Ok(layers)
    }
}

/// The id of run `index`: `run-NNNNNN`.
pub fn run_id(index: usize) -> String {
    format!("run-{index:06}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_stream() {
        // SplitMix64 seeded with 1234567: its first outputs from the reference C code
        // (Vigna, prng.di.unimi.it/splitmix64.c), top bit cleared here.
        let reference: [u64; 3] = [
            6457827717110365317,
            3203168211198807973,
            9817491932198370423,
        ];
        for (k, r) in reference.iter().enumerate() {
            assert_eq!(splitmix64(1234567, k as u64 + 1), r & SEED_MASK, "{k}");
        }
    }

    #[test]
    fn factorial_is_row_major_with_repeats_then_runs() {
        let m = Matrix::parse(
            "m.yaml",
            "seed: 7\nduration_s: 0.1\naxes:\n  speed_rpm: [1000, 2000]\n  wear_cycles: [0, 1e8, 2e8]\nrepeats: 2\nruns:\n  - {pinion_crack_depth_mm: 0.5}\n",
        )
        .unwrap();
        assert_eq!(m.run_count(), (6 + 1) * 2);
        let r = m.run(3).unwrap(); // combination 1 (speed 1000, wear 1e8), repeat 1
        assert_eq!(r.repeat, 1);
        assert_eq!(r.values[0], ("speed_rpm".into(), Value::from(1000)));
        assert_eq!(r.values[1].1.as_f64(), Some(1e8));
        let r = m.run(6).unwrap(); // combination 3: speed 2000, wear 0
        assert_eq!(r.values[0].1, Value::from(2000));
        assert_eq!(r.values[1].1.as_f64(), Some(0.0));
        let r = m.run(13).unwrap();
        assert_eq!(
            r.values,
            vec![("pinion_crack_depth_mm".into(), Value::from(0.5))]
        );
        assert!(m.run(14).is_none());
        assert_eq!(r.seed, run_seed(7, 13));
        assert_ne!(m.run(2).unwrap().seed, m.run(3).unwrap().seed);
        assert_eq!(
            m.varied_keys(),
            ["speed_rpm", "wear_cycles", "pinion_crack_depth_mm"]
        );
    }

    #[test]
    fn bad_matrices_name_their_key() {
        let cases = [
            (
                "seed: 1\nduration_s: 0.1\naxes: {speed_rpm: []}\n",
                "axes.speed_rpm",
            ),
            (
                "seed: 1\nduration_s: 0\naxes: {speed_rpm: [1]}\n",
                "duration_s",
            ),
            ("seed: 1\nduration_s: 1\naxis: {speed_rpm: [1]}\n", "axis"),
            ("seed: 1\nduration_s: 1\n", "axes"),
            (
                "seed: 1\nduration_s: 1\naxes: {speed_rpm: 3}\n",
                "axes.speed_rpm",
            ),
            (
                "seed: 1\nduration_s: 1\nrepeats: 0\nruns: [{speed_rpm: 1}]\n",
                "repeats",
            ),
        ];
        for (text, key) in cases {
            match Matrix::parse("m.yaml", text) {
                Err(DatasetError::Matrix { key: k, .. }) => assert_eq!(k, key, "{text}"),
                other => panic!("{text}: {other:?}"),
            }
        }
    }
}
