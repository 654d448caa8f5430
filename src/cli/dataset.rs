//! `gearbox-sim dataset`: a labelled ensemble of runs from a matrix file, one shard of it per
//! job, and `dataset merge` to join the shards' manifests. docs/datasets.md has the layout.
//!
//! Each run: `runs/<id>/bag/` (the rosbag2 bag as `simulate` writes it, with `/faults` and
//! `/state`), `signals.parquet` (one float32 column per sensor), `tacho.parquet` (pulse times)
//! and, written last and atomically, `done.json` (every file's size and XXH64, and the run's
//! manifest row). A rerun skips a run whose `done.json` matches its files and parameters and
//! redoes any other. Each shard's manifest goes to `manifests/<shard>.parquet` and `.csv`,
//! each written to a temporary file and renamed.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Args, Subcommand};
use gearbox_sim::config::{ParamLayers, Params};
use gearbox_sim::dataset::table::{Cell, Kind, SignalWriter, Table};
use gearbox_sim::dataset::{hash_hex, Hasher, Matrix, RunSpec, Shard};
use gearbox_sim::telemetry::{Telemetry, TelemetryMessage};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::analyze::{report, ReportOptions};
use super::CliError;

#[derive(Debug, Clone, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct DatasetArgs {
    #[command(subcommand)]
    pub command: Option<DatasetCommand>,
    /// The run matrix (YAML: seed, duration_s, params_file, set, axes, repeats, runs).
    #[arg(long, value_name = "FILE")]
    pub matrix: Option<PathBuf>,
    /// The dataset folder (shared by all shards).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// This job's shard: I/N (0-based). Default: SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT,
    /// or JOB_COMPLETION_INDEX with --shards, or the whole matrix.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Number of shards, with an index from the environment (SLURM_ARRAY_TASK_ID,
    /// JOB_COMPLETION_INDEX).
    #[arg(long, value_name = "N")]
    pub shards: Option<usize>,
    /// Runs computed at once (one core each; default: the cores available).
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Validate the matrix and every run's parameters, print the shard's runs, and stop.
    #[arg(long)]
    pub dry_run: bool,
    /// Write the shard's timing (model, writing, analysis, verification) as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub report_json: Option<PathBuf>,
}

#[derive(Debug, Clone, Subcommand)]
pub enum DatasetCommand {
    /// Join the shards' manifests of DIR into DIR/manifest.parquet and DIR/manifest.csv,
    /// checking that every run of the matrix is there exactly once.
    Merge {
        /// The dataset folder.
        dir: PathBuf,
    },
}

/// Manifest format version (in the manifests' and markers' metadata).
const FORMAT: u32 = 1;
/// Mesh harmonics in the run's condition report (as `analyze`'s default).
const HARMONICS: usize = 5;

fn input(what: impl std::fmt::Display) -> CliError {
    CliError::Input(what.to_string())
}

fn run_err(what: impl std::fmt::Display) -> CliError {
    CliError::Run(what.to_string())
}

fn io_err(path: &Path, what: &str, e: std::io::Error) -> CliError {
    run_err(format!("{}: cannot {what}: {e}", path.display()))
}

/// A manifest row: (column, cell) pairs.
type Row = Vec<(String, Option<Cell>)>;

/// What computing one run gave: its row and timing, or why it failed.
type RunResult = Result<(Row, Timing), CliError>;

/// One run of this shard, validated.
struct Planned {
    spec: RunSpec,
    params: Params,
    /// The manifest's parameter columns (the schema's `parameters`, in order).
    values: Vec<Option<Cell>>,
    /// Each sensor's `direction` as written (`x`, `y`, `z`).
    directions: BTreeMap<String, Value>,
    params_hash: String,
}

/// The manifest's columns, the same for every shard of a matrix.
struct Schema {
    /// Parameter columns: the varied keys and the operating point, with their kinds.
    parameters: Vec<(String, Kind)>,
    /// Every sensor name of any run (its indicator columns).
    sensors: Vec<String>,
}

impl Schema {
    fn columns(&self) -> Vec<(String, Kind)> {
        let mut c: Vec<(String, Kind)> = [
            ("run_id", Kind::Str),
            ("index", Kind::Int),
            ("seed", Kind::Int),
            ("repeat", Kind::Int),
        ]
        .iter()
        .map(|(n, k)| (n.to_string(), *k))
        .collect();
        c.extend(self.parameters.iter().cloned());
        let f = |n: &str| (n.to_string(), Kind::Float);
        let s = |n: &str| (n.to_string(), Kind::Str);
        let i = |n: &str| (n.to_string(), Kind::Int);
        c.extend([
            f("label_max_wear_depth_pinion_m"),
            f("label_max_wear_depth_wheel_m"),
            i("label_gear_accuracy_grade"),
            i("label_fault_count"),
            s("label_fault_kind"),
            s("label_fault_component"),
            i("label_fault_location"),
            s("label_fault_size_name"),
            f("label_fault_size_m"),
            s("label_faults_json"),
            f("sample_rate_hz"),
            i("samples"),
            f("transient_s"),
            f("recorded_s"),
            f("start_time_s"),
            s("sensors"),
            s("sensors_json"),
            i("tacho_pulses_per_rev"),
            f("pinion_shaft_hz"),
            f("wheel_shaft_hz"),
            f("mesh_frequency_hz"),
        ]);
        for b in 1..=4 {
            for line in ["ftf", "bpfo", "bpfi", "bsf"] {
                c.push(f(&format!("bearing{b}_{line}_hz")));
            }
        }
        for sensor in &self.sensors {
            c.push(f(&format!("{sensor}_rms_m_per_s2")));
            c.push(f(&format!("{sensor}_kurtosis")));
            c.push(f(&format!("{sensor}_fm4_pinion")));
            c.push(f(&format!("{sensor}_ser_pinion")));
        }
        c.extend([
            s("bag_path"),
            s("signals_path"),
            s("tacho_path"),
            s("params_hash"),
            s("gearbox_sim_version"),
        ]);
        c
    }
}

/// `done.json`: the proof that a run is complete.
#[derive(Debug, Serialize, Deserialize)]
struct DoneMarker {
    format: u32,
    run_id: String,
    index: usize,
    seed: u64,
    params_hash: String,
    /// Every file of the run (paths relative to the run's folder), with size and XXH64.
    files: Vec<FileHash>,
    /// The run's manifest row.
    row: Row,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct FileHash {
    path: String,
    bytes: u64,
    xxh64: String,
}

/// Seconds spent per stage of one run (summed over runs in the report).
#[derive(Debug, Clone, Copy, Default, Serialize)]
struct Timing {
    /// The model and its sensors (Telemetry::next_block), transient included.
    model_s: f64,
    /// Bag, Parquet and marker writing, hashing and syncing.
    write_s: f64,
    /// The condition report (reading the bag back, as `analyze`).
    analysis_s: f64,
}

impl std::ops::AddAssign for Timing {
    fn add_assign(&mut self, o: Self) {
        self.model_s += o.model_s;
        self.write_s += o.write_s;
        self.analysis_s += o.analysis_s;
    }
}

pub fn run(args: &DatasetArgs) -> Result<(), CliError> {
    if let Some(DatasetCommand::Merge { dir }) = &args.command {
        return merge(dir);
    }
    let matrix_path = args
        .matrix
        .as_ref()
        .ok_or_else(|| input("--matrix FILE is required (or `dataset merge DIR`)"))?;
    let out = args
        .out
        .as_ref()
        .ok_or_else(|| input("--out DIR is required"))?;
    let source = matrix_path.display().to_string();
    let text = std::fs::read_to_string(matrix_path)
        .map_err(|e| input(format!("{source}: cannot read the matrix: {e}")))?;
    let matrix = Matrix::parse(&source, &text).map_err(input)?;
    let shard = Shard::select(args.shard.as_deref(), args.shards, |k| {
        std::env::var(k).ok()
    })
    .map_err(input)?;
    let jobs = match args.jobs {
        Some(0) => return Err(input("--jobs 0: must be at least 1")),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    // Every run's parameters validated before any run starts, in every shard alike.
    let base = base_layers(&matrix, matrix_path)?;
    let (plan, schema, matrix_hash) = plan(&matrix, &source, &base, shard)?;
    if args.dry_run {
        println!(
            "{source}: {} runs valid; shard {}/{} holds {}: {}",
            matrix.run_count(),
            shard.index,
            shard.count,
            plan.len(),
            plan.iter()
                .map(|p| p.spec.id.as_str())
                .collect::<Vec<_>>()
                .join(" ")
        );
        return Ok(());
    }
    let runs_dir = out.join("runs");
    std::fs::create_dir_all(&runs_dir).map_err(|e| io_err(&runs_dir, "create", e))?;

    let started = Instant::now();
    let mut rows: BTreeMap<usize, Row> = BTreeMap::new();
    let mut todo = Vec::new();
    let mut verify_s = 0.0;
    for p in &plan {
        let t = Instant::now();
        match verified(&runs_dir.join(&p.spec.id), p) {
            Some(row) => {
                rows.insert(p.spec.index, row);
            }
            None => todo.push(p),
        }
        verify_s += t.elapsed().as_secs_f64();
    }
    eprintln!(
        "dataset {source}: shard {}/{}: {} of {} runs, {} verified complete, {} to compute on {jobs} job(s)",
        shard.index,
        shard.count,
        plan.len(),
        matrix.run_count(),
        rows.len(),
        todo.len()
    );
    let bar = indicatif::ProgressBar::new(todo.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "dataset {elapsed_precise} [{bar:40}] {pos}/{len} runs, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let failed = AtomicBool::new(false);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(run_err)?;
    let results: Vec<(usize, RunResult)> = pool.install(|| {
        todo.par_iter()
            .map(|p| {
                let r = execute(p, &matrix, &schema, out, &runs_dir);
                if r.is_err() {
                    failed.store(true, Ordering::Relaxed);
                }
                bar.inc(1);
                (p.spec.index, r)
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut timing = Timing::default();
    let mut errors = Vec::new();
    let computed = results.iter().filter(|(_, r)| r.is_ok()).count();
    for (index, r) in results {
        match r {
            Ok((row, t)) => {
                rows.insert(index, row);
                timing += t;
            }
            Err(e) => errors.push(format!(
                "{}: {}",
                gearbox_sim::dataset::run_id(index),
                e.message()
            )),
        }
    }
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = &args.report_json {
        let busy = timing.model_s + timing.write_s + timing.analysis_s;
        let json = serde_json::json!({
            "runs": plan.len(),
            "computed": computed,
            "skipped": plan.len() - todo.len(),
            "failed": errors.len(),
            "jobs": jobs,
            "wall_s": wall,
            "runs_per_minute": if wall > 0.0 { computed as f64 * 60.0 / wall } else { 0.0 },
            "recorded_s_per_run": matrix.duration_s,
            "transient_s_per_run": matrix.transient_s,
            "model_s": timing.model_s,
            "write_s": timing.write_s,
            "analysis_s": timing.analysis_s,
            "verify_s": verify_s,
            "model_share": if busy > 0.0 { timing.model_s / busy } else { 0.0 },
            "write_share": if busy > 0.0 { timing.write_s / busy } else { 0.0 },
            "analysis_share": if busy > 0.0 { timing.analysis_s / busy } else { 0.0 },
        });
        let text = serde_json::to_string_pretty(&json).map_err(run_err)?;
        super::write_file(path, text.as_bytes())?;
    }
    if !errors.is_empty() {
        return Err(run_err(format!(
            "{} of {} runs failed (the manifest of this shard is not written; rerun the shard to redo them): {}",
            errors.len(),
            todo.len(),
            errors.join("; ")
        )));
    }
    let table = Table::from_rows(
        "manifest",
        schema.columns(),
        &rows.into_values().collect::<Vec<_>>(),
    )
    .map_err(run_err)?;
    let manifests = out.join("manifests");
    std::fs::create_dir_all(&manifests).map_err(|e| io_err(&manifests, "create", e))?;
    let meta = vec![
        ("gearbox_sim.format".to_string(), FORMAT.to_string()),
        ("gearbox_sim.matrix_hash".to_string(), matrix_hash.clone()),
        (
            "gearbox_sim.total_runs".to_string(),
            matrix.run_count().to_string(),
        ),
        ("gearbox_sim.shard".to_string(), shard.index.to_string()),
        (
            "gearbox_sim.shard_count".to_string(),
            shard.count.to_string(),
        ),
        (
            "gearbox_sim.version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
    ];
    let stem = manifests.join(shard.name());
    let pq_path = stem.with_extension("parquet");
    let bytes = table
        .write_parquet("manifest", Vec::new(), &meta)
        .map_err(run_err)?;
    write_atomic(&pq_path, &bytes)?;
    write_atomic(&stem.with_extension("csv"), table.to_csv().as_bytes())?;
    println!(
        "shard {}/{}: {} runs ({computed} computed, {} verified complete) in {wall:.1} s; wrote {}",
        shard.index,
        shard.count,
        plan.len(),
        plan.len() - todo.len(),
        pq_path.display()
    );
    Ok(())
}

/// The defaults with the matrix's params file layered over them (relative to the matrix).
fn base_layers(matrix: &Matrix, matrix_path: &Path) -> Result<ParamLayers, CliError> {
    let mut layers = ParamLayers::defaults();
    if let Some(f) = &matrix.params_file {
        let path = match matrix_path.parent() {
            Some(dir) if Path::new(f).is_relative() => dir.join(f),
            _ => PathBuf::from(f),
        };
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| {
            input(format!(
                "{}: `params_file`: cannot read {name}: {e}",
                matrix_path.display()
            ))
        })?;
        layers.apply_file(&name, &text)?;
    }
    Ok(layers)
}

fn cell_of(v: &Value) -> Option<Cell> {
    match v {
        Value::Bool(b) => Some(Cell::Bool(*b)),
        Value::Number(n) => match n.as_i64() {
            Some(i) => Some(Cell::Int(i)),
            None => n.as_f64().map(Cell::Float),
        },
        Value::String(s) => Some(Cell::Str(s.clone())),
        Value::Null => None,
        other => Some(Cell::Str(other.to_string())),
    }
}

/// The value of `key` (possibly nested, `a.b.c`) in `layers`.
fn layer_value<'a>(layers: &'a ParamLayers, key: &str) -> Option<&'a Value> {
    let mut parts = key.split('.');
    let mut v = layers.get(parts.next()?)?;
    for p in parts {
        v = v.get(p)?;
    }
    Some(v)
}

/// Validates every run of the matrix; returns this shard's runs, the manifest schema and the
/// matrix hash.
fn plan(
    matrix: &Matrix,
    source: &str,
    base: &ParamLayers,
    shard: Shard,
) -> Result<(Vec<Planned>, Schema, String), CliError> {
    let mut keys = matrix.varied_keys();
    for k in ["speed_rpm", "load_torque_nm", "wear_cycles"] {
        if !keys.iter().any(|x| x == k) {
            keys.push(k.to_string());
        }
    }
    let mut kinds: Vec<Option<Kind>> = vec![None; keys.len()];
    let mut sensors: Vec<String> = Vec::new();
    let mut ids = Vec::with_capacity(matrix.run_count());
    let mut planned = Vec::new();
    for spec in matrix.all_runs() {
        let described = || {
            spec.values
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let layers = matrix
            .layers(source, base, &spec)
            .map_err(|e| input(format!("{} ({}): {e}", spec.id, described())))?;
        let params = layers
            .validate()
            .map_err(|e| input(format!("{} ({}): {e}", spec.id, described())))?;
        for (j, k) in keys.iter().enumerate() {
            let kind = match layer_value(&layers, k).and_then(cell_of) {
                Some(Cell::Int(_)) => Kind::Int,
                Some(Cell::Float(_)) => Kind::Float,
                Some(Cell::Bool(_)) => Kind::Bool,
                Some(Cell::Str(_)) | None => Kind::Str,
            };
            kinds[j] = Some(match (kinds[j], kind) {
                (None, k) => k,
                (Some(a), b) if a == b => a,
                (Some(Kind::Int), Kind::Float) | (Some(Kind::Float), Kind::Int) => Kind::Float,
                _ => Kind::Str,
            });
        }
        for s in &params.telemetry.sensors {
            if !sensors.contains(&s.name) {
                sensors.push(s.name.clone());
            }
        }
        let values = keys
            .iter()
            .map(|k| layer_value(&layers, k).and_then(cell_of))
            .collect();
        let directions = params
            .telemetry
            .sensors
            .iter()
            .filter_map(|s| {
                layer_value(&layers, &format!("sensors.{}.direction", s.name))
                    .map(|v| (s.name.clone(), v.clone()))
            })
            .collect();
        let raw = layers.raw()?;
        let params_hash = hash_hex(serde_json::to_string(&raw).map_err(run_err)?.as_bytes());
        ids.push((spec.index, spec.seed, params_hash.clone()));
        if shard.owns(spec.index) {
            planned.push(Planned {
                spec,
                params,
                values,
                directions,
                params_hash,
            });
        }
    }
    let matrix_hash = hash_hex(
        serde_json::to_string(&serde_json::json!({
            "duration_s": matrix.duration_s,
            "transient_s": matrix.transient_s,
            "runs": ids,
        }))
        .map_err(run_err)?
        .as_bytes(),
    );
    let parameters = keys
        .into_iter()
        .zip(kinds)
        .map(|(k, kind)| (k, kind.unwrap_or(Kind::Str)))
        .collect();
    Ok((
        planned,
        Schema {
            parameters,
            sensors,
        },
        matrix_hash,
    ))
}

/// Size and XXH64 of a file.
fn hash_file(path: &Path) -> std::io::Result<(u64, String)> {
    let mut f = File::open(path)?;
    let mut h = Hasher::default();
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        let k = f.read(&mut buf)?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
    Ok((n, h.hex()))
}

/// The run's manifest row if its folder holds a marker that matches the run and its files.
fn verified(dir: &Path, p: &Planned) -> Option<Row> {
    let text = std::fs::read_to_string(dir.join("done.json")).ok()?;
    let m: DoneMarker = serde_json::from_str(&text).ok()?;
    if m.format != FORMAT
        || m.run_id != p.spec.id
        || m.index != p.spec.index
        || m.seed != p.spec.seed
        || m.params_hash != p.params_hash
    {
        return None;
    }
    for f in &m.files {
        let (bytes, hash) = hash_file(&dir.join(&f.path)).ok()?;
        if bytes != f.bytes || hash != f.xxh64 {
            return None;
        }
    }
    Some(m.row)
}

/// Writes `bytes` to `path` through a temporary file in the same folder, synced, then renamed.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let mut f = File::create(&tmp).map_err(|e| io_err(&tmp, "create", e))?;
    f.write_all(bytes).map_err(|e| io_err(&tmp, "write", e))?;
    f.sync_all().map_err(|e| io_err(&tmp, "sync", e))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, "rename into place", e))
}

/// The files under `dir` (relative paths, sorted), without `done.json`.
fn files_under(dir: &Path) -> std::io::Result<Vec<String>> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        for e in std::fs::read_dir(dir.join(&rel))? {
            let e = e?;
            let r = rel.join(e.file_name());
            if e.file_type()?.is_dir() {
                stack.push(r);
            } else if r != Path::new("done.json") {
                out.push(r.to_string_lossy().into_owned());
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Computes one run into `runs_dir/<id>`: bag, signals, tacho, condition report, marker.
fn execute(
    p: &Planned,
    matrix: &Matrix,
    schema: &Schema,
    out: &Path,
    runs_dir: &Path,
) -> RunResult {
    let params = &p.params;
    let dir = runs_dir.join(&p.spec.id);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(|e| io_err(&dir, "remove the unfinished run", e))?;
    }
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, "create", e))?;
    let mut timing = Timing::default();
    let t = Instant::now();
    let wear_cycles = params.operating.wear_cycles;
    let (tables, wear) =
        gearbox_sim::telemetry::mesh_tables_and_wear(params, wear_cycles).map_err(run_err)?;
    let mut tele = Telemetry::new(params, tables).map_err(run_err)?;
    let block = tele.block_duration();
    let transient_blocks = (matrix.transient_s / block - 1e-9).ceil().max(0.0) as u64;
    let blocks = (matrix.duration_s / block - 1e-9).ceil().max(1.0) as u64;
    let mut msgs = Vec::new();
    for _ in 0..transient_blocks {
        msgs.clear();
        tele.next_block(&mut msgs).map_err(run_err)?;
    }
    // The faults' ground truth goes with the first recorded block.
    let faults = tele.faults().clone();
    tele.set_faults(faults.clone());
    timing.model_s += t.elapsed().as_secs_f64();

    let t = Instant::now();
    let bag_dir = dir.join("bag");
    let mut bag = gearbox_sim::bag::TelemetryRecorder::create(
        &bag_dir,
        gearbox_sim::bag::BagOptions::default(),
        "/",
        gearbox_sim::bag::QosProfile::reliable(10),
    )
    .map_err(run_err)?;
    let sensors: Vec<&gearbox_sim::config::SensorSpec> = params.telemetry.sensors.iter().collect();
    let columns: Vec<String> = sensors
        .iter()
        .map(|s| format!("{}_m_per_s2", s.name))
        .collect();
    let sig_path = dir.join("signals.parquet");
    let sig_file = File::create(&sig_path).map_err(|e| io_err(&sig_path, "create", e))?;
    let mut signals = SignalWriter::new(
        &sig_path.display().to_string(),
        BufWriter::with_capacity(1 << 20, sig_file),
        &columns,
    )
    .map_err(run_err)?;
    timing.write_s += t.elapsed().as_secs_f64();
    let mut pulses: Vec<(String, f64)> = Vec::new();
    let mut first: Option<(u64, f64)> = None;
    let mut samples = 0u64;
    // The bag carries the indicator topics as `simulate`'s and the node's do.
    let mut indicators =
        gearbox_sim::diagnosis::LiveIndicators::for_recording(params).map_err(run_err)?;
    for _ in 0..blocks {
        let t = Instant::now();
        msgs.clear();
        tele.next_block(&mut msgs).map_err(run_err)?;
        let t_ns = (tele.simulation().time() * 1e9).round() as u64;
        timing.model_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        if let Some(i) = indicators.as_mut() {
            i.append_to(&mut msgs);
        }
        timing.analysis_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        bag.write_block(t_ns, &msgs).map_err(run_err)?;
        let mut cols: Vec<&[f32]> = Vec::with_capacity(sensors.len());
        let mut head: Option<(u64, f64, f64)> = None;
        for s in &sensors {
            let a = msgs.iter().find_map(|m| match m {
                TelemetryMessage::Acceleration(a) if a.sensor_id == s.name => Some(a),
                _ => None,
            });
            let a =
                a.ok_or_else(|| run_err(format!("{}: no block of sensor {}", p.spec.id, s.name)))?;
            head.get_or_insert((
                a.first_sample_index,
                a.header.stamp.as_nanos() as f64 * 1e-9,
                a.sample_rate,
            ));
            cols.push(&a.samples);
        }
        for m in &msgs {
            if let TelemetryMessage::Tacho(tp) = m {
                pulses.extend(
                    tp.pulse_times
                        .iter()
                        .map(|t| (tp.shaft.clone(), t.as_nanos() as f64 * 1e-9)),
                );
            }
        }
        if let Some((i0, t0, fs)) = head {
            first.get_or_insert((i0, t0));
            signals.push(i0, t0, fs, &cols).map_err(run_err)?;
            samples += cols.first().map_or(0, |c| c.len() as u64);
        }
        timing.write_s += t.elapsed().as_secs_f64();
    }
    let t = Instant::now();
    bag.finish().map_err(run_err)?;
    let (first_index, start_time) = first.unwrap_or((0, 0.0));
    let fs = tele.sample_rate();
    let sensors_json = serde_json::to_string(
        &sensors
            .iter()
            .zip(&columns)
            .map(|(s, c)| {
                serde_json::json!({
                    "name": s.name,
                    "column": c,
                    "location": s.location,
                    "direction": p.directions.get(&s.name),
                    "dof": s.dof.name(),
                    "unit": "m/s^2",
                    "sensitivity_v_per_m_s2": s.piezo.sensitivity,
                    "resonance_frequency_hz": s.piezo.resonance_frequency,
                    "full_scale_m_per_s2": s.piezo.full_scale,
                    "noise_density_m_per_s2_per_sqrt_hz": s.piezo.noise_density,
                    "noise_seed": s.piezo.seed,
                })
            })
            .collect::<Vec<_>>(),
    )
    .map_err(run_err)?;
    let faults_json = serde_json::to_string(&faults.faults).map_err(run_err)?;
    let meta = |extra: Vec<(&str, String)>| -> Vec<(String, String)> {
        let mut m = vec![
            ("gearbox_sim.run_id".to_string(), p.spec.id.clone()),
            ("gearbox_sim.seed".to_string(), p.spec.seed.to_string()),
            ("gearbox_sim.params_hash".to_string(), p.params_hash.clone()),
            (
                "gearbox_sim.version".to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
        ];
        m.extend(
            extra
                .into_iter()
                .map(|(k, v)| (format!("gearbox_sim.{k}"), v)),
        );
        m
    };
    let (w, _) = signals
        .finish(&meta(vec![
            ("sample_rate_hz", format!("{fs:?}")),
            ("unit", "m/s^2".into()),
            ("first_sample_index", first_index.to_string()),
            ("start_time_s", format!("{start_time:?}")),
            (
                "transient_s",
                format!("{:?}", transient_blocks as f64 * block),
            ),
            ("sensors", sensors_json.clone()),
            ("faults", faults_json.clone()),
            (
                "time_note",
                "time_s: simulated time since the start of the run, s; sample k is the \
                 chain's output after its anti-alias FIR (group delay in docs/datasets.md)"
                    .into(),
            ),
        ]))
        .map_err(run_err)?;
    let f = w
        .into_inner()
        .map_err(|e| io_err(&sig_path, "write", e.into_error()))?;
    f.sync_all().map_err(|e| io_err(&sig_path, "sync", e))?;
    let tacho = Table::from_rows(
        "tacho",
        vec![("shaft".into(), Kind::Str), ("time_s".into(), Kind::Float)],
        &pulses
            .iter()
            .map(|(s, t)| {
                vec![
                    ("shaft".to_string(), Some(Cell::Str(s.clone()))),
                    ("time_s".to_string(), Some(Cell::Float(*t))),
                ]
            })
            .collect::<Vec<_>>(),
    )
    .map_err(run_err)?;
    let tacho_bytes = tacho
        .write_parquet(
            "tacho",
            Vec::new(),
            &meta(vec![(
                "pulses_per_rev",
                params.telemetry.tacho_pulses_per_rev.to_string(),
            )]),
        )
        .map_err(run_err)?;
    write_atomic(&dir.join("tacho.parquet"), &tacho_bytes)?;
    timing.write_s += t.elapsed().as_secs_f64();

    let t = Instant::now();
    let rep = report(
        &bag_dir,
        params,
        &ReportOptions {
            skip: 0.0,
            duration: None,
            band: None,
            harmonics: HARMONICS,
        },
    )
    .map_err(|e| run_err(format!("condition report: {}", e.message())))?;
    timing.analysis_s += t.elapsed().as_secs_f64();

    let t = Instant::now();
    let mut row: Row = Vec::new();
    let mut put = |k: &str, c: Option<Cell>| row.push((k.to_string(), c));
    put("run_id", Some(Cell::Str(p.spec.id.clone())));
    put("index", Some(Cell::Int(p.spec.index as i64)));
    put("seed", Some(Cell::Int(p.spec.seed as i64)));
    put("repeat", Some(Cell::Int(p.spec.repeat as i64)));
    for ((k, _), v) in schema.parameters.iter().zip(&p.values) {
        put(k, v.clone());
    }
    let max = |v: &[f64]| v.iter().fold(0.0f64, |a, &b| a.max(b));
    put(
        "label_max_wear_depth_pinion_m",
        Some(Cell::Float(max(&wear.pinion))),
    );
    put(
        "label_max_wear_depth_wheel_m",
        Some(Cell::Float(max(&wear.wheel))),
    );
    put(
        "label_gear_accuracy_grade",
        Some(Cell::Int(faults.gear_accuracy_grade as i64)),
    );
    put(
        "label_fault_count",
        Some(Cell::Int(faults.faults.len() as i64)),
    );
    let first_fault = faults.faults.first();
    put(
        "label_fault_kind",
        Some(Cell::Str(
            first_fault.map_or("healthy".into(), |f| f.kind.clone()),
        )),
    );
    put(
        "label_fault_component",
        first_fault.map(|f| Cell::Str(f.component.clone())),
    );
    put(
        "label_fault_location",
        first_fault.map(|f| Cell::Int(f.index as i64)),
    );
    let size = first_fault.and_then(|f| f.sizes.first());
    put(
        "label_fault_size_name",
        size.map(|s| Cell::Str(s.name.clone())),
    );
    put("label_fault_size_m", size.map(|s| Cell::Float(s.value)));
    put("label_faults_json", Some(Cell::Str(faults_json)));
    put("sample_rate_hz", Some(Cell::Float(fs)));
    put("samples", Some(Cell::Int(samples as i64)));
    put(
        "transient_s",
        Some(Cell::Float(transient_blocks as f64 * block)),
    );
    put("recorded_s", Some(Cell::Float(blocks as f64 * block)));
    put("start_time_s", Some(Cell::Float(start_time)));
    put(
        "sensors",
        Some(Cell::Str(
            sensors
                .iter()
                .map(|s| s.name.as_str())
                .collect::<Vec<_>>()
                .join(";"),
        )),
    );
    put("sensors_json", Some(Cell::Str(sensors_json)));
    put(
        "tacho_pulses_per_rev",
        Some(Cell::Int(params.telemetry.tacho_pulses_per_rev as i64)),
    );
    let f1 = params.operating.pinion_speed / (2.0 * std::f64::consts::PI);
    let f2 = f1 * params.gear.z1 as f64 / params.gear.z2 as f64;
    put("pinion_shaft_hz", Some(Cell::Float(f1)));
    put("wheel_shaft_hz", Some(Cell::Float(f2)));
    put(
        "mesh_frequency_hz",
        Some(Cell::Float(f1 * params.gear.z1 as f64)),
    );
    for b in super::bearings::infos(params, [f1, f2]) {
        put(
            &format!("{}_ftf_hz", b.bearing),
            Some(Cell::Float(b.ftf_hz)),
        );
        put(
            &format!("{}_bpfo_hz", b.bearing),
            Some(Cell::Float(b.bpfo_hz)),
        );
        put(
            &format!("{}_bpfi_hz", b.bearing),
            Some(Cell::Float(b.bpfi_hz)),
        );
        put(
            &format!("{}_bsf_hz", b.bearing),
            Some(Cell::Float(b.bsf_hz)),
        );
    }
    for s in &rep.sensors {
        let c = &s.report;
        let name = &s.sensor_id;
        put(
            &format!("{name}_rms_m_per_s2"),
            Some(Cell::Float(c.statistics.rms)),
        );
        put(
            &format!("{name}_kurtosis"),
            Some(Cell::Float(c.statistics.kurtosis)),
        );
        put(
            &format!("{name}_fm4_pinion"),
            c.synchronous
                .iter()
                .find(|v| v.shaft == "pinion")
                .map(|v| Cell::Float(v.fm4)),
        );
        put(
            &format!("{name}_ser_pinion"),
            c.sideband_energy_ratio
                .iter()
                .find(|v| v.shaft == "pinion")
                .map(|v| Cell::Float(v.ratio)),
        );
    }
    let rel = |path: &Path| {
        path.strip_prefix(out)
            .unwrap_or(path)
            .to_string_lossy()
            .into_owned()
    };
    put("bag_path", Some(Cell::Str(rel(&bag_dir))));
    put("signals_path", Some(Cell::Str(rel(&sig_path))));
    put(
        "tacho_path",
        Some(Cell::Str(rel(&dir.join("tacho.parquet")))),
    );
    put("params_hash", Some(Cell::Str(p.params_hash.clone())));
    put(
        "gearbox_sim_version",
        Some(Cell::Str(env!("CARGO_PKG_VERSION").to_string())),
    );
    let mut files = Vec::new();
    for f in files_under(&dir).map_err(|e| io_err(&dir, "list", e))? {
        let path = dir.join(&f);
        if let Ok(file) = File::open(&path) {
            file.sync_all().map_err(|e| io_err(&path, "sync", e))?;
        }
        let (bytes, xxh64) = hash_file(&path).map_err(|e| io_err(&path, "read", e))?;
        files.push(FileHash {
            path: f,
            bytes,
            xxh64,
        });
    }
    let marker = DoneMarker {
        format: FORMAT,
        run_id: p.spec.id.clone(),
        index: p.spec.index,
        seed: p.spec.seed,
        params_hash: p.params_hash.clone(),
        files,
        row: row.clone(),
    };
    let text = serde_json::to_string_pretty(&marker).map_err(run_err)?;
    write_atomic(&dir.join("done.json"), text.as_bytes())?;
    timing.write_s += t.elapsed().as_secs_f64();
    Ok((row, timing))
}

/// One shard manifest read back.
struct ShardManifest {
    path: PathBuf,
    meta: BTreeMap<String, String>,
    table: Table,
}

fn read_manifest(path: &Path) -> Result<ShardManifest, CliError> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let bad = |e: String| input(format!("{}: {e}", path.display()));
    let file = File::open(path).map_err(|e| bad(e.to_string()))?;
    let reader = SerializedFileReader::new(file).map_err(|e| bad(e.to_string()))?;
    let md = reader.metadata().file_metadata();
    let meta: BTreeMap<String, String> = md
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .filter_map(|k| Some((k.key.clone(), k.value.clone()?)))
                .collect()
        })
        .unwrap_or_default();
    let columns: Vec<(String, Kind)> = md
        .schema_descr()
        .columns()
        .iter()
        .map(|c| {
            use parquet::basic::Type as T;
            let kind = match c.physical_type() {
                T::BOOLEAN => Kind::Bool,
                T::INT64 | T::INT32 => Kind::Int,
                T::DOUBLE | T::FLOAT => Kind::Float,
                _ => Kind::Str,
            };
            (c.name().to_string(), kind)
        })
        .collect();
    let mut rows = Vec::new();
    for r in reader.get_row_iter(None).map_err(|e| bad(e.to_string()))? {
        let r = r.map_err(|e| bad(e.to_string()))?;
        let cells = r
            .get_column_iter()
            .map(|(_, f)| match f {
                Field::Null => None,
                Field::Bool(b) => Some(Cell::Bool(*b)),
                Field::Long(i) => Some(Cell::Int(*i)),
                Field::Int(i) => Some(Cell::Int(*i as i64)),
                Field::Double(d) => Some(Cell::Float(*d)),
                Field::Float(d) => Some(Cell::Float(*d as f64)),
                Field::Str(s) => Some(Cell::Str(s.clone())),
                other => Some(Cell::Str(other.to_string())),
            })
            .collect();
        rows.push(cells);
    }
    Ok(ShardManifest {
        path: path.to_path_buf(),
        meta,
        table: Table { columns, rows },
    })
}

/// `dataset merge DIR`.
fn merge(dir: &Path) -> Result<(), CliError> {
    let mdir = dir.join("manifests");
    let entries = std::fs::read_dir(&mdir)
        .map_err(|e| input(format!("{}: no shard manifests: {e}", mdir.display())))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "parquet")
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("shard-"))
        })
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(input(format!(
            "{}: no shard-*.parquet manifests",
            mdir.display()
        )));
    }
    let shards = paths
        .iter()
        .map(|p| read_manifest(p))
        .collect::<Result<Vec<_>, _>>()?;
    let key = |m: &ShardManifest, k: &str| -> Result<String, CliError> {
        m.meta
            .get(&format!("gearbox_sim.{k}"))
            .cloned()
            .ok_or_else(|| {
                input(format!(
                    "{}: no `gearbox_sim.{k}` metadata",
                    m.path.display()
                ))
            })
    };
    let first = &shards[0];
    let (hash, total) = (key(first, "matrix_hash")?, key(first, "total_runs")?);
    let total: usize = total
        .parse()
        .map_err(|_| input(format!("{}: bad total_runs", first.path.display())))?;
    let mut by_count: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for m in &shards {
        if key(m, "matrix_hash")? != hash {
            return Err(run_err(format!(
                "{}: another matrix (hash {}) than {} ({hash})",
                m.path.display(),
                key(m, "matrix_hash")?,
                first.path.display()
            )));
        }
        if m.table.columns != first.table.columns {
            return Err(run_err(format!(
                "{}: its columns differ from {}'s",
                m.path.display(),
                first.path.display()
            )));
        }
        by_count
            .entry(key(m, "shard_count")?)
            .or_default()
            .push(key(m, "shard")?);
    }
    let index_col = first
        .table
        .column("index")
        .ok_or_else(|| input(format!("{}: no `index` column", first.path.display())))?;
    let mut seen: BTreeMap<usize, (usize, &Vec<Option<Cell>>)> = BTreeMap::new();
    let mut duplicates = Vec::new();
    for m in &shards {
        for r in &m.table.rows {
            let Some(Cell::Int(i)) = r[index_col] else {
                return Err(input(format!("{}: a row without index", m.path.display())));
            };
            let i = i as usize;
            let e = seen.entry(i).or_insert((0, r));
            e.0 += 1;
            if e.0 == 2 {
                duplicates.push(gearbox_sim::dataset::run_id(i));
            }
        }
    }
    let missing: Vec<String> = (0..total)
        .filter(|i| !seen.contains_key(i))
        .map(gearbox_sim::dataset::run_id)
        .collect();
    let extra: Vec<String> = seen
        .keys()
        .filter(|&&i| i >= total)
        .map(|&i| gearbox_sim::dataset::run_id(i))
        .collect();
    if !missing.is_empty() || !duplicates.is_empty() || !extra.is_empty() {
        let list = |v: &[String]| {
            let mut s = v.iter().take(10).cloned().collect::<Vec<_>>().join(", ");
            if v.len() > 10 {
                s.push_str(&format!(" and {} more", v.len() - 10));
            }
            s
        };
        let shards_seen: Vec<String> = by_count
            .iter()
            .map(|(n, v)| format!("{} of {n}", v.join(",")))
            .collect();
        return Err(run_err(format!(
            "{}: {total} runs expected; missing {}: [{}]; more than once {}: [{}]; beyond the matrix {}: [{}] (shards found: {})",
            dir.display(),
            missing.len(),
            list(&missing),
            duplicates.len(),
            list(&duplicates),
            extra.len(),
            list(&extra),
            shards_seen.join("; ")
        )));
    }
    let table = Table {
        columns: first.table.columns.clone(),
        rows: seen.into_values().map(|(_, r)| r.clone()).collect(),
    };
    let mut meta: Vec<(String, String)> = first
        .meta
        .iter()
        .filter(|(k, _)| {
            k.starts_with("gearbox_sim.") && !k.ends_with(".shard") && !k.ends_with(".shard_count")
        })
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    meta.push((
        "gearbox_sim.merged_shards".to_string(),
        shards.len().to_string(),
    ));
    let bytes = table
        .write_parquet("manifest", Vec::new(), &meta)
        .map_err(run_err)?;
    write_atomic(&dir.join("manifest.parquet"), &bytes)?;
    write_atomic(&dir.join("manifest.csv"), table.to_csv().as_bytes())?;
    println!(
        "merged {} shard manifest(s): {total} runs, each once; wrote {}",
        shards.len(),
        dir.join("manifest.parquet").display()
    );
    Ok(())
}
