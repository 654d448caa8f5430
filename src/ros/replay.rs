//! Replay: republishes a bag's messages with their original timing, as `ros2 bag play` does.
//! The CDR bytes go out exactly as recorded (any message type, no decoding), on DDS writers
//! whose topic and type names follow the ROS 2 conventions and whose QoS is the one the
//! topic was recorded with.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rustdds::no_key::DataWriter;
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DataWriterStatus, QosPolicies, QosPolicyBuilder, RepresentationIdentifier, StatusEvented,
    TopicKind,
};

use crate::bag::reader::BagReader;
use crate::ros::args::RosEnv;

/// A message as recorded: the CDR payload after the 4-byte encapsulation header.
pub struct RawCdr(pub Vec<u8>);

/// Passes recorded CDR bytes through (little-endian CDR, as rosbag2 records on x86/ARM).
pub struct RawCdrAdapter;

impl rustdds::no_key::SerializerAdapter<RawCdr> for RawCdrAdapter {
    type Error = std::io::Error;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &RawCdr) -> Result<bytes::Bytes, Self::Error> {
        Ok(bytes::Bytes::copy_from_slice(&value.0))
    }
}

/// How to replay.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// Playback rate (2 = twice as fast), > 0.
    pub rate: f64,
    /// Start over at the end, until stopped.
    pub repeat: bool,
    /// Only these topics (all if empty).
    pub topics: Vec<String>,
    /// Wait this long before the first message, s (for subscribers to match).
    pub start_delay: f64,
    /// Before the start delay, wait until every replayed topic has a matched reader.
    pub wait_for_readers: bool,
}

/// What a replay did.
#[derive(Debug, Clone, Default)]
pub struct ReplayReport {
    /// Messages published per topic.
    pub published: BTreeMap<String, u64>,
    /// Loops completed.
    pub loops: u64,
}

/// A replay failure.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{0}")]
    Bag(String),
    #[error("ROS 2: {0}")]
    Ros(String),
    #[error("{bag}: topic `{topic}` is not in the bag (it has: {known})")]
    UnknownTopic {
        bag: String,
        topic: String,
        known: String,
    },
}

/// `pkg/msg/Type` → `pkg::msg::dds_::Type_`.
pub fn dds_type_name(ros_type: &str) -> String {
    let parts: Vec<&str> = ros_type.split('/').collect();
    match parts.as_slice() {
        [pkg, kind, ty] => format!("{pkg}::{kind}::dds_::{ty}_"),
        [pkg, ty] => format!("{pkg}::msg::dds_::{ty}_"),
        _ => ros_type.to_string(),
    }
}

/// The recorded QoS (rosbag2 `offered_qos_profiles` YAML) as DDS QoS: reliability, durability
/// and depth; reliable, volatile, keep-last 10 when not stated.
pub fn qos_from_yaml(yaml: &str) -> QosPolicies {
    let field = |name: &str| {
        yaml.lines()
            .find_map(|l| {
                l.trim()
                    .trim_start_matches("- ")
                    .strip_prefix(&format!("{name}:"))
            })
            .map(|v| v.trim().trim_matches('"').to_string())
    };
    let reliable = !matches!(
        field("reliability").as_deref(),
        Some("best_effort") | Some("2")
    );
    let transient = matches!(
        field("durability").as_deref(),
        Some("transient_local") | Some("1")
    );
    let depth = field("depth")
        .and_then(|d| d.parse::<i32>().ok())
        .filter(|d| *d > 0)
        .unwrap_or(10);
    let mut b = QosPolicyBuilder::new().history(History::KeepLast { depth });
    b = if reliable {
        b.reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
    } else {
        b.reliability(Reliability::BestEffort)
    };
    b = b.durability(if transient {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    });
    b.build()
}

/// Replays `bag` until its end (or forever with `repeat`) or until `stop` is set.
pub fn replay(
    bag: &Path,
    options: &ReplayOptions,
    env: &RosEnv,
    stop: Arc<AtomicBool>,
) -> Result<ReplayReport, ReplayError> {
    let name = bag.display().to_string();
    let bag_err = |e: crate::bag::BagError| ReplayError::Bag(format!("{name}: {e}"));
    let topics = crate::bag::reader::topics(bag).map_err(bag_err)?;
    let known: Vec<String> = topics.iter().map(|t| t.name.clone()).collect();
    for t in &options.topics {
        if !known.contains(t) {
            return Err(ReplayError::UnknownTopic {
                bag: name.clone(),
                topic: t.clone(),
                known: known.join(", "),
            });
        }
    }
    let participant = crate::ros::dds::participant(env).map_err(ReplayError::Ros)?;
    let publisher = participant
        .create_publisher(&QosPolicies::qos_none())
        .map_err(|e| ReplayError::Ros(format!("{e:?}")))?;
    let mut writers: BTreeMap<String, DataWriter<RawCdr, RawCdrAdapter>> = BTreeMap::new();
    let make_writer = |topic: &str, type_name: &str, qos_yaml: &str| {
        let qos = qos_from_yaml(qos_yaml);
        let dds_topic = participant
            .create_topic(
                format!("rt{topic}"),
                dds_type_name(type_name),
                &qos,
                TopicKind::NoKey,
            )
            .map_err(|e| ReplayError::Ros(format!("{topic}: {e:?}")))?;
        publisher
            .create_datawriter_no_key::<RawCdr, RawCdrAdapter>(&dds_topic, Some(qos))
            .map_err(|e| ReplayError::Ros(format!("{topic}: {e:?}")))
    };
    // Writers first, so subscribers match during the start delay and miss nothing.
    for t in &topics {
        if options.topics.is_empty() || options.topics.contains(&t.name) {
            writers.insert(
                t.name.clone(),
                make_writer(&t.name, &t.type_name, &t.qos_yaml)?,
            );
        }
    }
    if options.wait_for_readers && !wait_for_readers(&writers, &stop) {
        return Ok(ReplayReport::default());
    }
    let mut report = ReplayReport::default();
    let started_at = Instant::now() + Duration::from_secs_f64(options.start_delay.max(0.0));
    let mut first_log: Option<u64> = None;
    let mut loop_offset = 0.0f64;
    loop {
        let reader = BagReader::open(bag).map_err(bag_err)?;
        let mut last_rel = 0.0f64;
        for m in reader {
            if stop.load(Ordering::Relaxed) {
                return Ok(report);
            }
            let m = m.map_err(bag_err)?;
            let topic = &m.topic.name;
            if !options.topics.is_empty() && !options.topics.contains(topic) {
                continue;
            }
            if !writers.contains_key(topic) {
                let w = make_writer(topic, &m.topic.type_name, &m.topic.qos_yaml)?;
                writers.insert(topic.clone(), w);
            }
            let l0 = *first_log.get_or_insert(m.log_time_ns);
            let rel = m.log_time_ns.saturating_sub(l0) as f64 * 1e-9;
            last_rel = rel;
            let due = started_at + Duration::from_secs_f64((loop_offset + rel) / options.rate);
            // Sleep in slices so a stop request is seen.
            loop {
                let now = Instant::now();
                if now >= due || stop.load(Ordering::Relaxed) {
                    break;
                }
                std::thread::sleep((due - now).min(Duration::from_millis(50)));
            }
            if m.data.len() < 4 || m.data[1] != 1 {
                return Err(ReplayError::Bag(format!(
                    "{name}: a message on {topic} is not little-endian CDR (encapsulation {:02x?})",
                    &m.data[..m.data.len().min(4)]
                )));
            }
            if let Some(w) = writers.get(topic) {
                if w.write(RawCdr(m.data[4..].to_vec()), None).is_ok() {
                    *report.published.entry(topic.clone()).or_default() += 1;
                }
            }
        }
        report.loops += 1;
        if !options.repeat || stop.load(Ordering::Relaxed) {
            break;
        }
        // The next loop follows one message interval after the last message.
        loop_offset += last_rel + 0.01;
    }
    // Give reliable readers a moment to acknowledge the tail before the writers go away.
    std::thread::sleep(Duration::from_millis(500));
    Ok(report)
}

/// Waits until every writer has matched a reader (DDS PublicationMatched), saying on stderr
/// which topics still wait every 5 s; false if `stop` was set first.
fn wait_for_readers(
    writers: &BTreeMap<String, DataWriter<RawCdr, RawCdrAdapter>>,
    stop: &AtomicBool,
) -> bool {
    let mut matched: BTreeMap<&str, i32> = writers.keys().map(|t| (t.as_str(), 0)).collect();
    let mut told = Instant::now();
    loop {
        for (topic, w) in writers {
            while let Some(status) = w.try_recv_status() {
                if let DataWriterStatus::PublicationMatched { current, .. } = status {
                    matched.insert(topic.as_str(), current.count());
                }
            }
        }
        let waiting: Vec<&str> = matched
            .iter()
            .filter(|(_, n)| **n < 1)
            .map(|(t, _)| *t)
            .collect();
        if waiting.is_empty() {
            return true;
        }
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        if told.elapsed() >= Duration::from_secs(5) {
            eprintln!(
                "gearbox-sim: replay waits for a reader on {}",
                waiting.join(", ")
            );
            told = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_and_qos_names_follow_ros2() {
        assert_eq!(
            dds_type_name("gearbox_msgs/msg/AccelerationBlock"),
            "gearbox_msgs::msg::dds_::AccelerationBlock_"
        );
        let q = qos_from_yaml("- history: keep_last\n  depth: 5\n  reliability: best_effort\n  durability: volatile\n");
        assert!(matches!(q.reliability(), Some(Reliability::BestEffort)));
        assert!(matches!(q.history(), Some(History::KeepLast { depth: 5 })));
        let q = qos_from_yaml("");
        assert!(matches!(
            q.reliability(),
            Some(Reliability::Reliable { .. })
        ));
    }
}
