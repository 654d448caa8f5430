//! Recording while running: a thread that writes what the node published into a rosbag2
//! (MCAP) bag. A failing disk stops the recording (reported on /diagnostics), never the node.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::bag::telemetry::TelemetryRecorder;
use crate::bag::writer::{BagOptions, QosProfile};
use crate::config::NodeParams;
use crate::telemetry::TelemetryMessage;

/// Blocks the recorder may fall behind the publisher (2.56 s at defaults, ≈ 5 MB): beyond it
/// a slow disk loses blocks from the recording (counted), never memory or the live stream.
pub const RECORD_QUEUE_BLOCKS: usize = 256;

/// What the recorder thread is asked to do.
pub enum RecordCommand {
    /// Start a new bag (finishing the current one, if any) carrying this `gearbox_sim`
    /// description record ([`crate::description::record`]).
    Start(Box<std::collections::BTreeMap<String, String>>),
    /// Finish the current bag.
    Stop,
    /// Messages of one block as published: (full topic name, message), log time ns.
    Block(Vec<(String, TelemetryMessage)>, u64),
    /// Tests: the thread waits here until the sender is dropped or sends (a stalled disk).
    #[cfg(test)]
    Hold(Receiver<()>),
}

/// The recorder's state, for diagnostics.
#[derive(Debug, Clone, Default)]
pub struct RecordState {
    /// The bag being written.
    pub current: Option<PathBuf>,
    /// Bags finished so far.
    pub finished: Vec<PathBuf>,
    /// Messages written into the current bag.
    pub messages: u64,
    /// The last error (the recording stopped there).
    pub error: Option<String>,
    /// Blocks left out of the recordings because the recorder was [`RECORD_QUEUE_BLOCKS`]
    /// behind (a slow disk), over the run.
    pub dropped_blocks: u64,
}

/// The recorder thread and its command channel.
pub struct Recorder {
    tx: RecordSender,
    state: Arc<Mutex<RecordState>>,
    handle: Option<JoinHandle<()>>,
}

/// The bounded way into the recorder thread: nothing sent here ever blocks the sender.
#[derive(Clone)]
pub struct RecordSender {
    tx: SyncSender<RecordCommand>,
    dropped: Arc<AtomicU64>,
}

impl RecordSender {
    /// Offers one block's messages (full topic name, message) at log time `log_ns`: queued,
    /// or — when the recorder is [`RECORD_QUEUE_BLOCKS`] behind — left out of the recording
    /// and counted ([`RecordState::dropped_blocks`]). Returns whether it was queued.
    pub fn block(&self, messages: Vec<(String, TelemetryMessage)>, log_ns: u64) -> bool {
        match self.tx.try_send(RecordCommand::Block(messages, log_ns)) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    }

    /// Starts a new bag with this description record, or finishes the current one (`None`);
    /// refused when the recorder is behind or gone.
    pub fn control(
        &self,
        start: Option<std::collections::BTreeMap<String, String>>,
    ) -> Result<(), String> {
        let cmd = match start {
            Some(d) => RecordCommand::Start(Box::new(d)),
            None => RecordCommand::Stop,
        };
        self.tx.try_send(cmd).map_err(|e| match e {
            TrySendError::Full(_) => format!(
                "the recorder is {RECORD_QUEUE_BLOCKS} blocks behind (a slow disk); try again"
            ),
            TrySendError::Disconnected(_) => "the recorder thread is gone".to_string(),
        })
    }

    #[cfg(test)]
    fn send(&self, cmd: RecordCommand) {
        self.tx.send(cmd).unwrap();
    }
}

/// A bag directory name for now, UTC: `gearbox_sim_YYYYmmdd_HHMMSS` (with a counter if taken).
pub fn bag_name(dir: &Path) -> PathBuf {
    let stem = chrono::Utc::now()
        .format("gearbox_sim_%Y%m%d_%H%M%S")
        .to_string();
    let mut path = dir.join(&stem);
    let mut n = 1;
    while path.exists() {
        path = dir.join(format!("{stem}_{n}"));
        n += 1;
    }
    path
}

impl Recorder {
    /// Starts the thread. `qos` is the QoS the topics were offered with.
    pub fn spawn(settings: NodeParams, qos: QosProfile) -> std::io::Result<Self> {
        let (tx, rx) = std::sync::mpsc::sync_channel(RECORD_QUEUE_BLOCKS);
        let state = Arc::new(Mutex::new(RecordState::default()));
        let st = state.clone();
        let handle = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || recorder_loop(rx, st, settings, qos))?;
        Ok(Self {
            tx: RecordSender {
                tx,
                dropped: Arc::new(AtomicU64::new(0)),
            },
            state,
            handle: Some(handle),
        })
    }

    /// A sender of commands (the publisher thread keeps one).
    pub fn sender(&self) -> RecordSender {
        self.tx.clone()
    }

    /// The state now.
    pub fn state(&self) -> RecordState {
        let mut s = self.state.lock().map(|s| s.clone()).unwrap_or_default();
        s.dropped_blocks = self.tx.dropped.load(Ordering::Relaxed);
        s
    }

    /// Finishes the current bag and ends the thread (waiting for what is queued); returns
    /// the final state.
    pub fn finish(mut self) -> RecordState {
        let _ = self.tx.tx.send(RecordCommand::Stop);
        let dropped = self.tx.dropped.load(Ordering::Relaxed);
        drop(self.tx);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        let mut s = self.state.lock().map(|s| s.clone()).unwrap_or_default();
        s.dropped_blocks = dropped;
        s
    }
}

fn recorder_loop(
    rx: Receiver<RecordCommand>,
    state: Arc<Mutex<RecordState>>,
    settings: NodeParams,
    qos: QosProfile,
) {
    let mut open: Option<TelemetryRecorder> = None;
    let set = |f: &dyn Fn(&mut RecordState)| {
        if let Ok(mut s) = state.lock() {
            f(&mut s);
        }
    };
    let finish = |open: &mut Option<TelemetryRecorder>| {
        if let Some(o) = open.take() {
            let dir = o.dir().to_path_buf();
            match o.finish() {
                Ok(_) => set(&|s| {
                    s.finished.push(dir.clone());
                    s.current = None;
                }),
                Err(e) => set(&|s| {
                    s.error = Some(format!("{}: {e}", dir.display()));
                    s.current = None;
                }),
            }
        }
    };
    for cmd in rx {
        match cmd {
            RecordCommand::Start(description) => {
                finish(&mut open);
                let dir = Path::new(&settings.record_dir);
                let path = bag_name(dir);
                let options = BagOptions {
                    compression: settings.record_compression,
                    max_file_size: settings.record_split_size,
                    max_file_duration_ns: settings.record_split_duration.map(|s| (s * 1e9) as u64),
                    ..BagOptions::default()
                };
                let made = std::fs::create_dir_all(dir)
                    .map_err(|e| {
                        format!("{}: cannot create the record directory: {e}", dir.display())
                    })
                    .and_then(|_| {
                        TelemetryRecorder::create(&path, options, "/", qos)
                            .and_then(|mut bag| bag.set_description(*description).map(|_| bag))
                            .map_err(|e| e.to_string())
                    });
                match made {
                    Ok(bag) => {
                        set(&|s| {
                            s.current = Some(path.clone());
                            s.messages = 0;
                            s.error = None;
                        });
                        open = Some(bag);
                    }
                    Err(e) => set(&|s| s.error = Some(e.clone())),
                }
            }
            RecordCommand::Stop => finish(&mut open),
            #[cfg(test)]
            RecordCommand::Hold(gate) => {
                let _ = gate.recv();
            }
            RecordCommand::Block(messages, log_ns) => {
                let Some(o) = open.as_mut() else { continue };
                let mut written = 0;
                let mut failure = None;
                for (topic, m) in &messages {
                    match o.write_message(topic, log_ns, m) {
                        Ok(()) => written += 1,
                        Err(e) => {
                            failure = Some(e.to_string());
                            break;
                        }
                    }
                }
                set(&|s| s.messages += written);
                if let Some(e) = failure {
                    // A full disk or a vanished directory: keep what was written readable,
                    // stop recording, tell diagnostics; the node goes on.
                    let dir = o.dir().display().to_string();
                    finish(&mut open);
                    set(&|s| {
                        s.error = Some(format!(
                            "{dir}: recording stopped: {e} (what was written is readable; `gearbox-sim bag repair {dir}` completes the bag)"
                        ))
                    });
                }
            }
        }
    }
    finish(&mut open);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Compression, ParamLayers};

    #[test]
    fn node_bags_carry_the_gearbox_description() {
        // A bag started by the node's recorder holds the description record it was given,
        // readable back by `gearbox_description` (what `analyze` uses).
        let mut layers = ParamLayers::defaults();
        layers.apply_override("pinion_teeth=30").unwrap();
        let params = layers.validate().unwrap();
        let dir = std::env::temp_dir().join(format!("gearbox-sim-recorder-{}", std::process::id()));
        let mut node = params.node.clone();
        node.record_dir = dir.display().to_string();
        node.record_compression = Compression::None;
        let rec = Recorder::spawn(node, QosProfile::reliable(10)).unwrap();
        let record = crate::description::record(&layers, &params);
        rec.sender().control(Some(record.clone())).unwrap();
        let state = rec.finish();
        let bag = state.finished.last().expect("a finished bag").clone();
        let back = crate::bag::gearbox_description(&bag).unwrap();
        assert_eq!(back.as_ref(), Some(&record));
        assert!(record[crate::description::KEY_DESCRIPTION].contains("pinion_teeth: 30\n"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A stalled disk (the recorder thread held): offers never block, at most
    /// RECORD_QUEUE_BLOCKS commands wait in memory, the rest of the blocks are counted as
    /// dropped; once the disk moves again the queued blocks are written and the bag is
    /// readable.
    #[test]
    fn a_stalled_recorder_drops_and_counts_blocks_instead_of_growing() {
        let params = ParamLayers::defaults().validate().unwrap();
        let dir =
            std::env::temp_dir().join(format!("gearbox-sim-recorder-stall-{}", std::process::id()));
        let mut node = params.node.clone();
        node.record_dir = dir.display().to_string();
        let rec = Recorder::spawn(node, QosProfile::reliable(10)).unwrap();
        let tx = rec.sender();
        let (gate, held) = std::sync::mpsc::channel();
        tx.send(RecordCommand::Hold(held));
        tx.control(Some(Default::default())).unwrap();
        let message = TelemetryMessage::State(Default::default());
        let offered = 1000;
        let queued = (0..offered)
            .filter(|i| tx.block(vec![("/state".into(), message.clone())], *i))
            .count() as u64;
        // The queue holds the Start and the blocks (and the Hold, if the thread has not taken
        // it yet).
        let cap = RECORD_QUEUE_BLOCKS as u64;
        assert!((cap - 2..=cap - 1).contains(&queued), "{queued} queued");
        assert_eq!(rec.state().dropped_blocks, offered - queued);
        // Start and stop are refused while the queue is full, not blocked on.
        assert!(tx.control(None).unwrap_err().contains("blocks behind"));
        drop((gate, tx));
        let state = rec.finish();
        assert_eq!(state.dropped_blocks, offered - queued);
        assert_eq!(state.error, None);
        assert_eq!(state.messages, queued);
        let bag = state.finished.last().expect("a finished bag");
        let read = crate::bag::BagReader::open(bag)
            .unwrap()
            .filter(|m| m.as_ref().is_ok_and(|m| m.topic.name == "/state"))
            .count() as u64;
        assert_eq!(read, queued);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
