//! [`TelemetryRecorder`]: the messages of a [`Telemetry`](crate::telemetry::Telemetry) run
//! into a bag, one topic per sensor, shaft and the state, named as the node publishes them in a
//! namespace (`/` by default: `/accel/<sensor>`, `/tacho/<shaft>`, `/state`, `/faults`).

use std::collections::BTreeMap;
use std::path::Path;

use super::writer::{BagOptions, BagSummary, BagWriter, QosProfile, TopicId};
use super::BagError;
use crate::msgs::{
    AccelerationBlock, FaultState, GearboxState, StringMsg, TachoPulses, VibrationIndicators,
};
use crate::telemetry::TelemetryMessage;

/// Records telemetry blocks into a bag directory.
pub struct TelemetryRecorder {
    writer: BagWriter,
    namespace: String,
    qos: QosProfile,
    topics: BTreeMap<String, TopicId>,
    /// The `gearbox_description` text still to be written (with the first block).
    description: Option<String>,
}

impl TelemetryRecorder {
    /// Creates the bag at `dir` (see [`BagWriter::create`]); topics are added as their first
    /// message comes, under `namespace` (`/` or e.g. `/gearbox`), offered with `qos`.
    pub fn create(
        dir: &Path,
        options: BagOptions,
        namespace: &str,
        qos: QosProfile,
    ) -> Result<Self, BagError> {
        let mut namespace = namespace.trim_end_matches('/').to_string();
        namespace.push('/');
        if !namespace.starts_with('/') {
            namespace.insert(0, '/');
        }
        Ok(Self {
            writer: BagWriter::create(dir, options)?,
            namespace,
            qos,
            topics: BTreeMap::new(),
            description: None,
        })
    }

    /// Sets the bag's gearbox description: the record ([`BagWriter::set_description`]) and,
    /// logged with the next block, one `std_msgs/msg/String` message on
    /// `<namespace>gearbox_description` with the node topic's text
    /// ([`crate::description::topic_text_of_record`]), offered latched (transient local).
    pub fn set_description(
        &mut self,
        record: std::collections::BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        self.description = Some(crate::description::topic_text_of_record(&record));
        self.writer.set_description(record)
    }

    /// Writes the messages of one block, all logged (and published) at `t_ns`.
    pub fn write_block(
        &mut self,
        t_ns: u64,
        messages: &[TelemetryMessage],
    ) -> Result<(), BagError> {
        for m in messages {
            let topic = format!("{}{}", self.namespace, m.topic());
            self.write_message(&topic, t_ns, m)?;
        }
        Ok(())
    }

    /// Writes one message on the full topic name `topic` (e.g. a remapped one), logged and
    /// published at `t_ns`; the topic is added with its first message.
    pub fn write_message(
        &mut self,
        topic: &str,
        t_ns: u64,
        m: &TelemetryMessage,
    ) -> Result<(), BagError> {
        if let Some(text) = self.description.take() {
            let topic = format!("{}gearbox_description", self.namespace);
            let id = match self.topics.get(&topic) {
                Some(id) => *id,
                None => {
                    let id = self
                        .writer
                        .add_topic::<StringMsg>(&topic, QosProfile::latched())?;
                    self.topics.insert(topic, id);
                    id
                }
            };
            self.writer
                .write(id, t_ns, t_ns, &StringMsg { data: text })?;
        }
        let id = match self.topics.get(topic) {
            Some(id) => *id,
            None => {
                let (w, qos) = (&mut self.writer, self.qos);
                let id = match m {
                    TelemetryMessage::Acceleration(_) => {
                        w.add_topic::<AccelerationBlock>(topic, qos)
                    }
                    TelemetryMessage::Tacho(_) => w.add_topic::<TachoPulses>(topic, qos),
                    TelemetryMessage::State(_) => w.add_topic::<GearboxState>(topic, qos),
                    // Offered as the node offers it: reliable, transient local, keep last 1.
                    TelemetryMessage::Faults(_) => {
                        w.add_topic::<FaultState>(topic, QosProfile::latched())
                    }
                    TelemetryMessage::Indicators(_) => {
                        w.add_topic::<VibrationIndicators>(topic, qos)
                    }
                }?;
                self.topics.insert(topic.to_string(), id);
                id
            }
        };
        match m {
            TelemetryMessage::Acceleration(a) => self.writer.write(id, t_ns, t_ns, a),
            TelemetryMessage::Tacho(t) => self.writer.write(id, t_ns, t_ns, t),
            TelemetryMessage::State(s) => self.writer.write(id, t_ns, t_ns, s),
            TelemetryMessage::Faults(f) => self.writer.write(id, t_ns, t_ns, f),
            TelemetryMessage::Indicators(i) => self.writer.write(id, t_ns, t_ns, i),
        }
    }

    /// The bag directory.
    pub fn dir(&self) -> &Path {
        self.writer.dir()
    }

    /// Finishes the bag (summary, metadata.yaml).
    pub fn finish(self) -> Result<BagSummary, BagError> {
        self.writer.finish()
    }
}
