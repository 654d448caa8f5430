//! The node's `/diagnostics` status and the publish-lateness histogram.

use super::*;

/// Width of a lateness histogram bin, s.
pub(super) const LATENESS_BIN_S: f64 = 1e-4;
/// Bins of the lateness histogram (0 … 100 ms, then one overflow bin).
pub(super) const LATENESS_BINS: usize = 1000;

/// The 99th percentile of a lateness histogram (upper edge of its bin), s.
pub(super) fn p99(hist: &[u64]) -> f64 {
    let total: u64 = hist.iter().sum();
    if total == 0 {
        return 0.0;
    }
    let rank = (total as f64 * 0.99).ceil() as u64;
    let mut seen = 0;
    for (i, n) in hist.iter().enumerate() {
        seen += n;
        if seen >= rank {
            return (i + 1) as f64 * LATENESS_BIN_S;
        }
    }
    hist.len() as f64 * LATENESS_BIN_S
}

pub(super) fn kv(key: &str, value: impl ToString) -> KeyValue {
    KeyValue {
        key: key.to_string(),
        value: value.to_string(),
    }
}

/// The node's one diagnostic status (`<node>: simulation`) at this moment; `measured` is the
/// real-time factor over the last interval.
pub(super) fn diagnostic_array(
    fqn: &str,
    stats: &Stats,
    rec: &RecordState,
    realtime_factor: f64,
    measured: f64,
    end_of_life: Option<&str>,
) -> DiagnosticArray {
    let published = stats.sim_published_ns.load(Ordering::Relaxed);
    let misses = stats.deadline_misses.load(Ordering::Relaxed);
    let dropped = stats.dropped_blocks.load(Ordering::Relaxed);
    let model_error = stats.model_error.get();
    let (level, message) = if let Some(e) = &model_error {
        (DiagnosticStatus::ERROR, format!("model stopped: {e}"))
    } else if let Some(e) = end_of_life {
        (DiagnosticStatus::ERROR, e.to_string())
    } else if rec.error.is_some() {
        (DiagnosticStatus::WARN, "recording failed".to_string())
    } else if rec.dropped_blocks > 0 {
        (
            DiagnosticStatus::WARN,
            format!(
                "{} blocks left out of the recording (the disk is too slow)",
                rec.dropped_blocks
            ),
        )
    } else if misses > 0 || dropped > 0 {
        (
            DiagnosticStatus::WARN,
            format!("{misses} deadline misses, {dropped} dropped blocks"),
        )
    } else {
        (DiagnosticStatus::OK, "running".to_string())
    };
    let stamp = Time::from_nanos(epoch_ns());
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{}: simulation", fqn.trim_start_matches('/')),
            message,
            hardware_id: "gearbox-sim".into(),
            values: vec![
                kv("realtime_factor_target", realtime_factor),
                kv("realtime_factor_measured", format!("{measured:.4}")),
                kv(
                    "compute_realtime_factor",
                    format!("{:.3}", stats.compute_realtime_factor()),
                ),
                kv(
                    "blocks_published",
                    stats.blocks_published.load(Ordering::Relaxed),
                ),
                kv("deadline_misses", misses),
                kv(
                    "publish_lateness_max_s",
                    format!(
                        "{:.4}",
                        stats.max_lateness_ns.load(Ordering::Relaxed) as f64 * 1e-9
                    ),
                ),
                kv("dropped_blocks", dropped),
                kv(
                    "simulated_time_s",
                    format!("{:.3}", published as f64 * 1e-9),
                ),
                kv(
                    "mesh_table_swaps",
                    stats.table_swaps.load(Ordering::Relaxed),
                ),
                kv(
                    "refused_requests",
                    stats.refused_requests.load(Ordering::Relaxed),
                ),
                kv(
                    "indicators_published",
                    stats.indicators_published.load(Ordering::Relaxed),
                ),
                kv(
                    "indicator_dropped_blocks",
                    stats.indicator_dropped_blocks.load(Ordering::Relaxed),
                ),
                kv(
                    "recording",
                    match (&rec.current, &rec.error) {
                        (Some(p), _) => format!("recording {}", p.display()),
                        (None, Some(e)) => format!("failed: {e}"),
                        (None, None) => "off".to_string(),
                    },
                ),
                kv("recorded_messages", rec.messages),
                kv("recording_dropped_blocks", rec.dropped_blocks),
                kv(
                    "dropped_log_notes",
                    stats.dropped_notes.load(Ordering::Relaxed),
                ),
                kv(
                    "numerical_health",
                    model_error.map_or("ok (state finite)", |e| e.as_str()),
                ),
                kv(
                    "end_of_life",
                    end_of_life.unwrap_or("no (gears within their wear limit)"),
                ),
            ],
        }],
    }
}

impl RunReport {
    /// The report of a run that stopped for `stop` after `wall_s` seconds, from the counters.
    pub(super) fn from_stats(
        stop: StopReason,
        stats: &Stats,
        wall_s: f64,
        recording: RecordState,
        foxglove: Option<ViewReport>,
    ) -> Self {
        let lateness = stats.lateness_counts();
        RunReport {
            stop,
            blocks_published: stats.blocks_published.load(Ordering::Relaxed),
            deadline_misses: stats.deadline_misses.load(Ordering::Relaxed),
            dropped_blocks: stats.dropped_blocks.load(Ordering::Relaxed),
            simulated_s: stats.sim_published_ns.load(Ordering::Relaxed) as f64 * 1e-9,
            wall_s,
            publish_lateness_p99_s: p99(&lateness),
            publish_lateness_max_s: stats.max_lateness_ns.load(Ordering::Relaxed) as f64 * 1e-9,
            max_block_compute_s: stats.max_compute_ns.load(Ordering::Relaxed) as f64 * 1e-9,
            max_block_publish_s: stats.max_publish_ns.load(Ordering::Relaxed) as f64 * 1e-9,
            min_block_lead_s: match stats.min_lead_ns.load(Ordering::Relaxed) {
                i64::MAX => 0.0,
                l => l as f64 * 1e-9,
            },
            compute_s: stats.compute_ns.load(Ordering::Relaxed) as f64 * 1e-9,
            compute_realtime_factor: stats.compute_realtime_factor(),
            refused_requests: stats.refused_requests.load(Ordering::Relaxed),
            indicators_published: stats.indicators_published.load(Ordering::Relaxed),
            indicator_dropped_blocks: stats.indicator_dropped_blocks.load(Ordering::Relaxed),
            indicator_busy_s: stats.indicator_busy_ns.load(Ordering::Relaxed) as f64 * 1e-9,
            recording,
            foxglove,
        }
    }
}
