//! The node's topics: names in the namespace with remaps, QoS, the publishers.

use super::*;

/// Now as nanoseconds since the Unix epoch (ROS time at real time).
pub(crate) fn epoch_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

pub(super) fn full_topic(namespace: &str, rel: &str, remaps: &[(String, String)]) -> String {
    let full = if rel.starts_with('/') {
        rel.to_string()
    } else if namespace == "/" {
        format!("/{rel}")
    } else {
        format!("{namespace}/{rel}")
    };
    for (from, to) in remaps {
        if from == rel || *from == full {
            return full_topic(namespace, to, &[]);
        }
    }
    full
}

/// Wall-clock time the sensor topics' writer history covers, s.
///
/// The publisher thread sends a stalled stretch's blocks back to back once it runs again, and
/// rustdds (0.15) stores a sample in the writer's KEEP_LAST history and sends it from there on
/// its event-loop thread; a reliable writer with no reliable reader matched (only best-effort
/// readers) and a best-effort writer trim that history on insert, before the sample is sent.
/// At the former depth of 10 a 200 ms stall of the node lost 9 of its 20 blocks per topic to a
/// best-effort reader (tests/node_interop.rs::a_stalled_node_loses_no_block_to_best_effort_readers).
pub(super) const SENSOR_HISTORY_S: f64 = 1.0;

/// KEEP_LAST depth of the sensor topics: SENSOR_HISTORY_S of blocks at the node's pace
/// (`block_duration` s of simulated time per block, `realtime_factor` simulated s per wall s;
/// 0, as fast as possible, counts as 1), at least 10.
pub(super) fn sensor_history_depth(block_duration: f64, realtime_factor: f64) -> usize {
    let blocks_per_s = realtime_factor.max(1.0) / block_duration;
    (SENSOR_HISTORY_S * blocks_per_s)
        .ceil()
        .clamp(10.0, 10_000.0) as usize
}

pub(super) fn sensor_qos(reliable: bool, depth: usize) -> ros2_client::QosProfile {
    let q = ros2_client::QosProfile::publisher_default()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth });
    if reliable {
        q.reliability_reliable(WhenFull::Wait(Duration::from_millis(2)))
    } else {
        q.reliability_best_effort()
    }
}

/// The sensor topics' QoS for these settings (see [`sensor_history_depth`]).
fn sensor_qos_for(s: &NodeSettings, realtime_factor: f64) -> ros2_client::QosProfile {
    let t = &s.params.telemetry;
    sensor_qos(
        s.params.node.sensor_reliable,
        sensor_history_depth(t.block_samples as f64 / t.sample_rate, realtime_factor),
    )
}

pub(super) struct Publishers {
    pub(super) accel: BTreeMap<String, Publisher<AccelerationBlock>>,
    pub(super) tacho: BTreeMap<String, Publisher<TachoPulses>>,
    pub(super) state: Publisher<GearboxState>,
    /// `faults`: reliable, transient local, keep last 1 (a late subscriber gets the current
    /// state, like `robot_description`).
    pub(super) faults: Publisher<FaultState>,
    pub(super) clock: Option<Publisher<Clock>>,
    /// Full topic names per relative topic.
    pub(super) names: BTreeMap<String, String>,
}

pub(super) fn make_topic(
    node: &mut Node,
    full: &str,
    pkg: &str,
    ty: &str,
    qos: &ros2_client::QosProfile,
) -> Result<rustdds::Topic, NodeError> {
    let name = Name::parse(full).map_err(|e| NodeError::Setup(format!("topic `{full}`: {e:?}")))?;
    node.create_topic(&name, MessageTypeName::new(pkg, ty), qos)
        .map_err(ros_err)
}

pub(super) fn make_publishers(
    node: &mut Node,
    s: &NodeSettings,
    realtime_factor: f64,
) -> Result<Publishers, NodeError> {
    let qos = sensor_qos_for(s, realtime_factor);
    let mut names = BTreeMap::new();
    let mut accel = BTreeMap::new();
    for sensor in &s.params.telemetry.sensors {
        let rel = format!("accel/{}", sensor.name);
        let full = full_topic(&s.namespace, &rel, &s.remaps);
        let t = make_topic(node, &full, "gearbox_msgs", "AccelerationBlock", &qos)?;
        accel.insert(
            sensor.name.clone(),
            node.create_publisher(&t, Some(qos.clone()))
                .map_err(ros_err)?,
        );
        names.insert(rel, full);
    }
    let mut tacho = BTreeMap::new();
    for shaft in ["pinion", "wheel"] {
        let rel = format!("tacho/{shaft}");
        let full = full_topic(&s.namespace, &rel, &s.remaps);
        let t = make_topic(node, &full, "gearbox_msgs", "TachoPulses", &qos)?;
        tacho.insert(
            shaft.to_string(),
            node.create_publisher(&t, Some(qos.clone()))
                .map_err(ros_err)?,
        );
        names.insert(rel, full);
    }
    let full = full_topic(&s.namespace, "state", &s.remaps);
    let t = make_topic(node, &full, "gearbox_msgs", "GearboxState", &qos)?;
    let state = node
        .create_publisher(&t, Some(qos.clone()))
        .map_err(ros_err)?;
    names.insert("state".into(), full);
    let full = full_topic(&s.namespace, "faults", &s.remaps);
    let q = ros2_client::QosProfile::publisher_default()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(2)));
    let t = make_topic(node, &full, "gearbox_msgs", "FaultState", &q)?;
    let faults = node
        .create_publisher(&t, Some(q.clone()))
        .map_err(ros_err)?;
    names.insert("faults".into(), full);
    let clock = if realtime_factor != 1.0 && s.clock {
        let q = ros2_client::QosProfile::publisher_default()
            .history(History::KeepLast { depth: 1 })
            .reliability_best_effort();
        let t = make_topic(node, "/clock", "rosgraph_msgs", "Clock", &q)?;
        Some(
            node.create_publisher(&t, Some(q.clone()))
                .map_err(ros_err)?,
        )
    } else {
        None
    };
    Ok(Publishers {
        accel,
        tacho,
        state,
        faults,
        clock,
        names,
    })
}

/// Every topic the node publishes (full name, `pkg/msg/Type`), as the publishers above and the
/// main thread's name them: what the live Foxglove view advertises.
pub(super) fn published_topics(
    s: &NodeSettings,
    realtime_factor: f64,
) -> Vec<(String, &'static str)> {
    let full = |rel: &str| full_topic(&s.namespace, rel, &s.remaps);
    let mut out = Vec::new();
    for sensor in &s.params.telemetry.sensors {
        out.push((
            full(&format!("accel/{}", sensor.name)),
            AccelerationBlock::TYPE_NAME,
        ));
        if s.params.node.indicator_rate_hz > 0.0 {
            out.push((
                full(&format!("accel/{}/indicators", sensor.name)),
                VibrationIndicators::TYPE_NAME,
            ));
        }
    }
    for shaft in ["pinion", "wheel"] {
        out.push((full(&format!("tacho/{shaft}")), TachoPulses::TYPE_NAME));
    }
    out.push((full("state"), GearboxState::TYPE_NAME));
    out.push((full("faults"), FaultState::TYPE_NAME));
    out.push((full("gearbox_description"), StringMsg::TYPE_NAME));
    out.push(("/diagnostics".into(), DiagnosticArray::TYPE_NAME));
    out.push(("/rosout".into(), "rcl_interfaces/msg/Log"));
    out.push((
        "/parameter_events".into(),
        "rcl_interfaces/msg/ParameterEvent",
    ));
    if realtime_factor != 1.0 && s.clock {
        out.push(("/clock".into(), Clock::TYPE_NAME));
    }
    out
}

/// `accel/<sensor>/indicators` per sensor: (full topic name, publisher), offered with the
/// sensors' QoS.
pub(super) fn make_indicator_publishers(
    node: &mut Node,
    s: &NodeSettings,
    realtime_factor: f64,
) -> Result<BTreeMap<String, (String, Publisher<VibrationIndicators>)>, NodeError> {
    let qos = sensor_qos_for(s, realtime_factor);
    let mut out = BTreeMap::new();
    for sensor in &s.params.telemetry.sensors {
        let full = full_topic(
            &s.namespace,
            &format!("accel/{}/indicators", sensor.name),
            &s.remaps,
        );
        let t = make_topic(node, &full, "gearbox_msgs", "VibrationIndicators", &qos)?;
        let p = node
            .create_publisher(&t, Some(qos.clone()))
            .map_err(ros_err)?;
        out.insert(sensor.name.clone(), (full, p));
    }
    Ok(out)
}

/// The main thread's publishers: `/parameter_events`, `/diagnostics` and
/// `gearbox_description`.
pub(super) struct MainPublishers {
    pub(super) events: Publisher<raw::ParameterEvent>,
    pub(super) diagnostics: Publisher<DiagnosticArray>,
    pub(super) description: DescriptionWriter,
}

/// The `gearbox_description` writer. A late joiner must get the text as it is now, and only
/// that: rustdds keeps a reliable transient-local writer's superseded samples until its cache
/// cleaning (every 6 s, and never while no reader is matched), whatever the KeepLast depth, so
/// a late subscriber would get every earlier text first. Each new text therefore goes out on
/// a new writer, the old one deleted first.
pub(super) struct DescriptionWriter {
    topic: rustdds::Topic,
    qos: ros2_client::QosProfile,
    writer: Option<Publisher<StringMsg>>,
    /// Whether `writer` has published: then the next text needs a new writer.
    used: bool,
}

impl DescriptionWriter {
    /// Publishes `text`, on a fresh writer if this one has published before.
    pub(super) async fn publish(&mut self, node: &mut Node, text: String) -> Result<(), String> {
        if std::mem::replace(&mut self.used, true) {
            drop(self.writer.take());
            let writer = node
                .create_publisher(&self.topic, Some(self.qos.clone()))
                .map_err(|e| format!("gearbox_description writer: {e:?}"))?;
            self.writer = Some(writer);
        }
        let Some(writer) = &self.writer else {
            return Err("gearbox_description writer: none".into());
        };
        writer
            .async_publish(StringMsg { data: text })
            .await
            .map_err(|e| format!("gearbox_description: {e:?}"))
    }
}

impl MainPublishers {
    pub(super) fn create(
        node: &mut Node,
        context: &Context,
        settings: &NodeSettings,
    ) -> Result<Self, NodeError> {
        let events_topic = context.get_parameter_events_topic();
        let events: Publisher<raw::ParameterEvent> = node
            .create_publisher(&events_topic, None)
            .map_err(ros_err)?;
        let diag_qos = ros2_client::QosProfile::publisher_default()
            .reliability_reliable(WhenFull::DEFAULT)
            .history(History::KeepLast { depth: 10 });
        let diag_topic = make_topic(
            node,
            "/diagnostics",
            "diagnostic_msgs",
            "DiagnosticArray",
            &diag_qos,
        )?;
        let diagnostics: Publisher<DiagnosticArray> = node
            .create_publisher(&diag_topic, Some(diag_qos.clone()))
            .map_err(ros_err)?;
        // `gearbox_description` (std_msgs/msg/String, reliable, transient local, keep last 1, like
        // `robot_description`): published at start and whenever a set changes its text.
        let description_qos = ros2_client::QosProfile::publisher_default()
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 })
            .reliability_reliable(WhenFull::Wait(Duration::from_millis(2)));
        let description_name =
            full_topic(&settings.namespace, "gearbox_description", &settings.remaps);
        let description_topic = make_topic(
            node,
            &description_name,
            "std_msgs",
            "String",
            &description_qos,
        )?;
        let writer: Publisher<StringMsg> = node
            .create_publisher(&description_topic, Some(description_qos.clone()))
            .map_err(ros_err)?;
        Ok(Self {
            events,
            diagnostics,
            description: DescriptionWriter {
                topic: description_topic,
                qos: description_qos,
                writer: Some(writer),
                used: false,
            },
        })
    }
}
