//! `gearbox-sim run`: the real-time ROS 2 node (the project's main job).

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use gearbox_sim::ros::args::{ros_env, RosArgs, ServiceFlavour};
use gearbox_sim::ros::fleet::parse_fleet;
use gearbox_sim::ros::node::{self, NodeSettings, StopReason};

use super::{write_file, CliError, ParamArgs};

/// Which parameter-service request mapping to speak.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RmwChoice {
    /// From RMW_IMPLEMENTATION, as ROS 2 does (rmw_cyclonedds_cpp → cyclone, else fastdds).
    Auto,
    /// rmw_fastrtps_cpp (ROS 2's default): the "Enhanced" RPC-over-DDS mapping.
    Fastdds,
    /// rmw_cyclonedds_cpp: 16-byte request header.
    Cyclone,
}

#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    /// Stop after this much simulated time, s (default: until SIGINT or SIGTERM).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Parameter-service request mapping (which ROS 2 middleware the `ros2 param` users run).
    #[arg(long, value_enum, default_value_t = RmwChoice::Auto)]
    pub rmw: RmwChoice,
    /// Write a JSON report of the run (blocks, deadline misses, lateness, bags) to FILE.
    #[arg(long, value_name = "FILE")]
    pub report_json: Option<PathBuf>,
    /// Start the live Foxglove view (Foxglove WebSocket protocol) on [ADDR:]PORT, e.g.
    /// 8765 (this machine only) or 0.0.0.0:8765; sets foxglove_port and foxglove_address.
    #[arg(long, value_name = "[ADDR:]PORT")]
    pub foxglove: Option<String>,
    /// Run a fleet of gearboxes in this process, one node per entry of FILE
    /// (`instances: [{namespace: /gb1, params_file: …, set: {speed_rpm: 3000}}, …]`), on one DDS
    /// participant; the other parameter options apply to every instance (docs/node.md "Fleet").
    #[arg(long, value_name = "FILE", conflicts_with = "foxglove")]
    pub fleet: Option<PathBuf>,
}

impl Default for RunArgs {
    fn default() -> Self {
        Self {
            params: ParamArgs {
                params_file: Vec::new(),
                set: Vec::new(),
            },
            duration: None,
            rmw: RmwChoice::Auto,
            report_json: None,
            foxglove: None,
            fleet: None,
        }
    }
}

pub fn run(args: &RunArgs, ros: &RosArgs) -> Result<(), CliError> {
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::Input(format!(
                "--duration {d}: must be a finite positive number of seconds"
            )));
        }
    }
    // defaults → --params-file → ROS --params-file → --set → ROS -p
    let mut layers = args.params.layers_without_overrides()?;
    for f in &ros.params_files {
        let name = f.display().to_string();
        let text = std::fs::read_to_string(f)
            .map_err(|e| CliError::Input(format!("{name}: cannot read the params file: {e}")))?;
        layers.apply_file(&name, &text)?;
    }
    for s in &args.params.set {
        layers.apply_override(s)?;
    }
    for (k, v) in &ros.params {
        layers
            .apply_override(&format!("{k}={v}"))
            .map_err(|e| CliError::Input(format!("-p {k}:={v}: {e}")))?;
    }
    if let Some(f) = &args.foxglove {
        for s in gearbox_sim::ros::foxglove::foxglove_overrides(f).map_err(CliError::Input)? {
            layers.apply_override(&s)?;
        }
    }
    let mut env = ros_env(|k| std::env::var(k).ok()).map_err(CliError::Input)?;
    match args.rmw {
        RmwChoice::Auto => {}
        RmwChoice::Fastdds => env.flavour = ServiceFlavour::FastDds,
        RmwChoice::Cyclone => env.flavour = ServiceFlavour::Cyclone,
    }
    let node_name = ros
        .node_name
        .clone()
        .unwrap_or_else(|| node::NODE_NAME.into());
    if let Some(path) = &args.fleet {
        if ros.namespace.is_some() {
            return Err(CliError::Input(
                "--fleet: each instance names its namespace in the fleet file; drop -r __ns:="
                    .into(),
            ));
        }
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| CliError::Input(format!("{name}: cannot read the fleet file: {e}")))?;
        let dir = path.parent().unwrap_or(std::path::Path::new("."));
        let fleet =
            parse_fleet(&name, &text, dir, &layers).map_err(|e| CliError::Input(e.to_string()))?;
        let settings: Vec<NodeSettings> = fleet
            .into_iter()
            .enumerate()
            .map(|(i, f)| NodeSettings {
                layers: f.layers,
                params: f.params,
                namespace: f.namespace,
                node_name: node_name.clone(),
                env: env.clone(),
                duration: args.duration,
                remaps: ros.remaps.clone(),
                clock: i == 0,
            })
            .collect();
        let namespaces: Vec<String> = settings.iter().map(|s| s.namespace.clone()).collect();
        eprintln!("gearbox-sim: fleet of {} from {name}", settings.len());
        let started = std::time::Instant::now();
        let results = node::run_fleet(settings, |ns, m| eprintln!("gearbox-sim {ns}: {m}"))
            .map_err(|e| CliError::Run(e.to_string()))?;
        let wall_s = started.elapsed().as_secs_f64();
        let mut entries = Vec::new();
        let mut failed = Vec::new();
        for (ns, r) in namespaces.iter().zip(&results) {
            match r {
                Ok(report) => {
                    eprintln!("gearbox-sim {ns}: {}", summary(report));
                    match &report.stop {
                        StopReason::ModelError(e) => {
                            failed.push(format!("{ns}: the model stopped: {e}"))
                        }
                        StopReason::Resumed => {
                            failed.push(format!("{ns}: {}", node::resumed_message()))
                        }
                        _ => {}
                    }
                    let mut j = report_json(report);
                    j["namespace"] = serde_json::json!(ns);
                    entries.push(j);
                }
                Err(e) => {
                    eprintln!("gearbox-sim {ns}: did not start: {e}");
                    failed.push(format!("{ns}: did not start: {e}"));
                    entries
                        .push(serde_json::json!({"namespace": ns, "start_error": e.to_string()}));
                }
            }
        }
        let reports: Vec<&node::RunReport> =
            results.iter().filter_map(|r| r.as_ref().ok()).collect();
        if let Some(path) = &args.report_json {
            let json = serde_json::json!({
                "instances": entries,
                "wall_s": wall_s,
                "deadline_misses": reports.iter().map(|r| r.deadline_misses).sum::<u64>(),
                "dropped_blocks": reports.iter().map(|r| r.dropped_blocks).sum::<u64>(),
                "blocks_published": reports.iter().map(|r| r.blocks_published).sum::<u64>(),
            });
            write_file(
                path,
                serde_json::to_string_pretty(&json)
                    .unwrap_or_default()
                    .as_bytes(),
            )?;
        }
        return if failed.is_empty() {
            Ok(())
        } else {
            Err(CliError::Run(failed.join("; ")))
        };
    }
    let params = layers.validate()?;
    let settings = NodeSettings {
        layers,
        params,
        namespace: ros.namespace.clone().unwrap_or_else(|| "/".into()),
        node_name,
        env,
        duration: args.duration,
        remaps: ros.remaps.clone(),
        clock: true,
    };
    let report = node::run(settings, |m| eprintln!("gearbox-sim: {m}"))
        .map_err(|e| CliError::Run(e.to_string()))?;
    eprintln!("gearbox-sim: {}", summary(&report));
    if let Some(e) = &report.recording.error {
        eprintln!("gearbox-sim: recording: {e}");
    }
    if let Some(path) = &args.report_json {
        write_file(
            path,
            serde_json::to_string_pretty(&report_json(&report))
                .unwrap_or_default()
                .as_bytes(),
        )?;
    }
    match report.stop {
        StopReason::ModelError(e) => Err(CliError::Run(format!("the model stopped: {e}"))),
        StopReason::Resumed => Err(CliError::Run(node::resumed_message())),
        _ => Ok(()),
    }
}

/// One line on how a run ended: why, blocks, time, misses, lateness, bags.
fn summary(report: &node::RunReport) -> String {
    format!(
        "stopped ({}): {} blocks, {:.3} s simulated in {:.3} s (compute factor {:.2}), {} deadline misses, {} dropped, publish lateness p99 {:.3} ms (max {:.3} ms){}",
        match &report.stop {
            StopReason::Duration => "duration reached".to_string(),
            StopReason::Signal(s) => s.to_string(),
            StopReason::ModelError(e) => format!("model error: {e}"),
            StopReason::EndOfLife(e) => format!("end of life: {e}"),
            StopReason::Resumed => "the process was stopped and continued".to_string(),
        },
        report.blocks_published,
        report.simulated_s,
        report.wall_s,
        report.compute_realtime_factor,
        report.deadline_misses,
        report.dropped_blocks,
        report.publish_lateness_p99_s * 1e3,
        report.publish_lateness_max_s * 1e3,
        if report.recording.finished.is_empty() {
            String::new()
        } else {
            format!(
                "; bags: {}",
                report.recording.finished
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    )
}

/// The `--report-json` object of one node's run.
fn report_json(report: &node::RunReport) -> serde_json::Value {
    serde_json::json!({
        "stop": match &report.stop {
            StopReason::Duration => "duration".to_string(),
            StopReason::Signal(s) => s.to_string(),
            StopReason::ModelError(_) => "model_error".to_string(),
            StopReason::EndOfLife(_) => "end_of_life".to_string(),
            StopReason::Resumed => "resumed".to_string(),
        },
        "model_error": match &report.stop { StopReason::ModelError(e) => Some(e.clone()), _ => None },
        "end_of_life": match &report.stop { StopReason::EndOfLife(e) => Some(e.clone()), _ => None },
        "blocks_published": report.blocks_published,
        "deadline_misses": report.deadline_misses,
        "dropped_blocks": report.dropped_blocks,
        "simulated_s": report.simulated_s,
        "wall_s": report.wall_s,
        "publish_lateness_p99_s": report.publish_lateness_p99_s,
        "publish_lateness_max_s": report.publish_lateness_max_s,
        "max_block_compute_s": report.max_block_compute_s,
        "max_block_publish_s": report.max_block_publish_s,
        "min_block_lead_s": report.min_block_lead_s,
        "compute_s": report.compute_s,
        "compute_realtime_factor": report.compute_realtime_factor,
        "refused_requests": report.refused_requests,
        "indicators_published": report.indicators_published,
        "indicator_dropped_blocks": report.indicator_dropped_blocks,
        "indicator_busy_s": report.indicator_busy_s,
        "foxglove": report.foxglove.as_ref().map(|v| serde_json::json!({
            "address": v.address.map(|a| a.to_string()),
            "messages_logged": v.messages_logged,
            "dropped_batches": v.dropped_batches,
            "busy_s": v.busy_s,
        })),
        "bags": report.recording.finished.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "recording_error": report.recording.error,
        "recording_dropped_blocks": report.recording.dropped_blocks,
    })
}
