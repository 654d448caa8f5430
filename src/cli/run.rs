//! `gearbox-sim run`: the real-time ROS 2 node (the project's main job).

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use gearbox_sim::ros::args::{ros_env, RosArgs, ServiceFlavour};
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
}

impl Default for RunArgs {
    fn default() -> Self {
        Self {
            params: ParamArgs {
                params_file: None,
                set: Vec::new(),
            },
            duration: None,
            rmw: RmwChoice::Auto,
            report_json: None,
            foxglove: None,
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
    let params = layers.validate()?;
    let mut env = ros_env(|k| std::env::var(k).ok()).map_err(CliError::Input)?;
    match args.rmw {
        RmwChoice::Auto => {}
        RmwChoice::Fastdds => env.flavour = ServiceFlavour::FastDds,
        RmwChoice::Cyclone => env.flavour = ServiceFlavour::Cyclone,
    }
    let settings = NodeSettings {
        layers,
        params,
        namespace: ros.namespace.clone().unwrap_or_else(|| "/".into()),
        node_name: ros
            .node_name
            .clone()
            .unwrap_or_else(|| node::NODE_NAME.into()),
        env,
        duration: args.duration,
        remaps: ros.remaps.clone(),
    };
    let report = node::run(settings, |m| eprintln!("gearbox-sim: {m}"))
        .map_err(|e| CliError::Run(e.to_string()))?;
    let rec = &report.recording;
    eprintln!(
        "gearbox-sim: stopped ({}): {} blocks, {:.3} s simulated in {:.3} s, {} deadline misses, {} dropped, publish lateness p99 {:.3} ms (max {:.3} ms){}",
        match &report.stop {
            StopReason::Duration => "duration reached".to_string(),
            StopReason::Signal(s) => s.to_string(),
            StopReason::ModelError(e) => format!("model error: {e}"),
            StopReason::EndOfLife(e) => format!("end of life: {e}"),
        },
        report.blocks_published,
        report.simulated_s,
        report.wall_s,
        report.deadline_misses,
        report.dropped_blocks,
        report.publish_lateness_p99_s * 1e3,
        report.publish_lateness_max_s * 1e3,
        if rec.finished.is_empty() {
            String::new()
        } else {
            format!(
                "; bags: {}",
                rec.finished
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    );
    if let Some(e) = &rec.error {
        eprintln!("gearbox-sim: recording: {e}");
    }
    if let Some(path) = &args.report_json {
        let json = serde_json::json!({
            "stop": match &report.stop {
                StopReason::Duration => "duration".to_string(),
                StopReason::Signal(s) => s.to_string(),
                StopReason::ModelError(_) => "model_error".to_string(),
                StopReason::EndOfLife(_) => "end_of_life".to_string(),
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
            "bags": rec.finished.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "recording_error": rec.error,
            "recording_dropped_blocks": rec.dropped_blocks,
        });
        write_file(
            path,
            serde_json::to_string_pretty(&json)
                .unwrap_or_default()
                .as_bytes(),
        )?;
    }
    match report.stop {
        StopReason::ModelError(e) => Err(CliError::Run(format!("the model stopped: {e}"))),
        _ => Ok(()),
    }
}
