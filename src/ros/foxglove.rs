//! The live Foxglove view: a WebSocket server speaking the Foxglove WebSocket protocol (the
//! Foxglove SDK's server; subprotocol `foxglove.sdk.v1`, the messages of
//! `foxglove.websocket.v1` under their current name, as foxglove_bridge 3.x) that advertises every topic the node publishes with its `ros2msg` schema and
//! CDR message encoding, as foxglove_bridge does, so Foxglove decodes the node's messages
//! unchanged.
//!
//! The node's threads hand the view the messages they publish through a bounded queue
//! ([`VIEW_QUEUE_BATCHES`]); a full queue drops the batch and counts it, so the view never
//! holds up publishing. The view's own thread encodes a message only when a client subscribes
//! to its topic, and the server keeps a bounded backlog per client (the oldest messages go
//! first for a slow client; a client that stops reading or disconnects costs the node nothing).

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use serde::Serialize;

use crate::bag::{cdr, schema};
use crate::msgs::{Clock, DiagnosticArray, RosMessage, StringMsg};
use crate::telemetry::TelemetryMessage;

/// Batches of messages that may wait for the view's thread (≈ 0.64 s of blocks at defaults).
pub const VIEW_QUEUE_BATCHES: usize = 64;

/// Messages a client may have waiting on the server before the oldest are dropped (≈ 1 s of
/// every topic at defaults).
pub const CLIENT_BACKLOG: usize = 2048;

/// One message for the view.
// The telemetry variant is as large as TelemetryMessage itself, which moves unboxed too.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum ViewMessage {
    Telemetry(TelemetryMessage),
    Text(StringMsg),
    Diagnostics(DiagnosticArray),
    Clock(Clock),
    /// Already CDR-encoded (with its encapsulation header): ros2-client's own messages
    /// (`/rosout`, `/parameter_events`), see [`cdr_of`].
    Cdr(Vec<u8>),
}

/// CDR (little-endian, with its encapsulation header) of a message that serialises in its
/// IDL's field order, as ros2-client's `Log` and `ParameterEvent` do.
pub fn cdr_of<T: Serialize>(msg: &T) -> Option<ViewMessage> {
    let mut out = cdr::CDR_LE_HEADER.to_vec();
    cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut out, msg).ok()?;
    Some(ViewMessage::Cdr(out))
}

/// A `/rosout` record for the view (the node's logger name, `level` as rcl_interfaces/Log's).
pub fn log_message(logger: &str, level: u8, text: &str) -> Option<ViewMessage> {
    cdr_of(&ros2_client::Log {
        stamp: ros2_client::builtin_interfaces::Time::now(),
        level,
        name: logger.to_string(),
        msg: text.to_string(),
        file: String::new(),
        function: String::new(),
        line: 0,
    })
}

impl ViewMessage {
    fn encode(&self, out: &mut Vec<u8>) -> Result<(), crate::bag::BagError> {
        fn enc<T: RosMessage + Serialize>(
            m: &T,
            out: &mut Vec<u8>,
        ) -> Result<(), crate::bag::BagError> {
            cdr::encode_into(m, out)
        }
        match self {
            ViewMessage::Telemetry(TelemetryMessage::Acceleration(m)) => enc(m, out),
            ViewMessage::Telemetry(TelemetryMessage::Tacho(m)) => enc(m, out),
            ViewMessage::Telemetry(TelemetryMessage::State(m)) => enc(m, out),
            ViewMessage::Telemetry(TelemetryMessage::Faults(m)) => enc(m, out),
            ViewMessage::Telemetry(TelemetryMessage::Indicators(m)) => enc(m, out),
            ViewMessage::Text(m) => enc(m, out),
            ViewMessage::Diagnostics(m) => enc(m, out),
            ViewMessage::Clock(m) => enc(m, out),
            ViewMessage::Cdr(bytes) => {
                out.clear();
                out.extend_from_slice(bytes);
                Ok(())
            }
        }
    }
}

/// What the view did, for the run's report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ViewReport {
    /// Where it listened.
    pub address: Option<SocketAddr>,
    /// Messages sent to subscribed clients (each counted once, whatever the number of clients).
    pub messages_logged: u64,
    /// Batches left out because the view's thread was [`VIEW_QUEUE_BATCHES`] behind.
    pub dropped_batches: u64,
    /// The view thread's time encoding and handing messages to the server, s.
    pub busy_s: f64,
}

/// Hands the view what a thread publishes; cheap to clone.
#[derive(Clone)]
pub struct ViewSender {
    tx: SyncSender<Vec<(String, ViewMessage)>>,
    dropped: Arc<AtomicU64>,
}

impl ViewSender {
    /// Offers one batch (full topic name, message) without waiting: a full queue drops it
    /// (counted). Returns whether it was queued.
    pub fn send(&self, batch: Vec<(String, ViewMessage)>) -> bool {
        match self.tx.try_send(batch) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    }
}

/// The running view: its server, its runtime and its thread.
pub struct FoxgloveView {
    /// The SDK's context of the channels: the server holds it weakly, so it lives here.
    _context: Arc<Context>,
    runtime: Option<tokio::runtime::Runtime>,
    server: Option<foxglove::WebSocketServerHandle>,
    sender: Option<ViewSender>,
    thread: Option<JoinHandle<()>>,
    logged: Arc<AtomicU64>,
    busy_ns: Arc<AtomicU64>,
    address: SocketAddr,
}

impl FoxgloveView {
    /// Listens on `address` and advertises `topics` (full name, `pkg/msg/Type`). Fails, naming
    /// the address, when the port is taken or cannot be bound, and for a type without a
    /// schema — before anything is published.
    pub fn start(address: SocketAddr, topics: &[(String, &'static str)]) -> Result<Self, String> {
        let context = Context::new();
        let mut channels = BTreeMap::new();
        for (topic, type_name) in topics {
            let text = schema::ros2msg(type_name)
                .ok_or_else(|| format!("foxglove view: no schema for {type_name} ({topic})"))?;
            let channel = ChannelBuilder::new(topic.clone())
                .context(&context)
                .message_encoding("cdr")
                .schema(Schema::new(*type_name, "ros2msg", text.into_bytes()))
                .build_raw()
                .map_err(|e| format!("foxglove view: channel {topic}: {e}"))?;
            channels.insert(topic.clone(), channel);
        }
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("foxglove")
            .enable_all()
            .build()
            .map_err(|e| format!("foxglove view: async runtime: {e}"))?;
        let server = runtime
            .block_on(
                WebSocketServer::new()
                    .name("gearbox_sim")
                    .context(&context)
                    .bind(address.ip().to_string(), address.port())
                    .message_backlog_size(CLIENT_BACKLOG)
                    .start(),
            )
            .map_err(|e| {
                let why = match e {
                    foxglove::FoxgloveError::Bind(io) => io.to_string(),
                    e => e.to_string(),
                };
                format!("foxglove view: cannot listen on {address} (foxglove_address, foxglove_port): {why}")
            })?;
        let address = SocketAddr::new(address.ip(), server.port());
        let (tx, rx) = mpsc::sync_channel(VIEW_QUEUE_BATCHES);
        let logged = Arc::new(AtomicU64::new(0));
        let busy_ns = Arc::new(AtomicU64::new(0));
        let thread = {
            let (logged, busy_ns) = (logged.clone(), busy_ns.clone());
            std::thread::Builder::new()
                .name("foxglove-view".into())
                .spawn(move || view_loop(rx, channels, &logged, &busy_ns))
                .map_err(|e| format!("foxglove view thread: {e}"))?
        };
        Ok(Self {
            _context: context,
            runtime: Some(runtime),
            server: Some(server),
            sender: Some(ViewSender {
                tx,
                dropped: Arc::new(AtomicU64::new(0)),
            }),
            thread: Some(thread),
            logged,
            busy_ns,
            address,
        })
    }

    /// Where the server listens (the port the system gave for port 0 is not used: 0 is off).
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// A sender for a thread that publishes.
    pub fn sender(&self) -> ViewSender {
        self.sender.clone().expect("the view is running")
    }

    /// Stops the server once every sender is gone, and reports.
    pub fn finish(mut self) -> ViewReport {
        let dropped = self
            .sender
            .take()
            .map_or(0, |s| s.dropped.load(Ordering::Relaxed));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let (Some(server), Some(runtime)) = (self.server.take(), self.runtime.take()) {
            let shutdown = server.stop();
            runtime.block_on(async {
                let _ =
                    tokio::time::timeout(std::time::Duration::from_secs(1), shutdown.wait()).await;
            });
            runtime.shutdown_timeout(std::time::Duration::from_millis(500));
        }
        ViewReport {
            address: Some(self.address),
            messages_logged: self.logged.load(Ordering::Relaxed),
            dropped_batches: dropped,
            busy_s: self.busy_ns.load(Ordering::Relaxed) as f64 * 1e-9,
        }
    }
}

/// The view's thread: encodes what a client subscribed to and logs it (ends when every sender
/// is gone).
fn view_loop(
    rx: Receiver<Vec<(String, ViewMessage)>>,
    channels: BTreeMap<String, Arc<RawChannel>>,
    logged: &AtomicU64,
    busy_ns: &AtomicU64,
) {
    let mut buf = Vec::with_capacity(4096);
    for batch in rx {
        let started = std::time::Instant::now();
        let log_time = crate::ros::node::epoch_ns();
        for (topic, m) in &batch {
            let Some(channel) = channels.get(topic) else {
                continue;
            };
            if !channel.has_sinks() {
                continue;
            }
            buf.clear();
            if m.encode(&mut buf).is_ok() {
                channel.log_with_meta(
                    &buf,
                    PartialMetadata {
                        log_time: Some(log_time),
                    },
                );
                logged.fetch_add(1, Ordering::Relaxed);
            }
        }
        busy_ns.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }
}

/// Parses `--foxglove [ADDR:]PORT` into the parameter overrides `foxglove_address` and
/// `foxglove_port` (validated with the parameters).
pub fn foxglove_overrides(arg: &str) -> Result<Vec<String>, String> {
    let bad = || {
        format!(
            "--foxglove {arg}: must be PORT or ADDR:PORT (e.g. 8765, 127.0.0.1:8765, [::1]:8765)"
        )
    };
    let (addr, port) = match arg.rsplit_once(':') {
        Some((a, p)) => (Some(a.trim_start_matches('[').trim_end_matches(']')), p),
        None => (None, arg),
    };
    let port: u16 = port.parse().map_err(|_| bad())?;
    if port == 0 {
        return Err(format!("--foxglove {arg}: the port must be 1–65535"));
    }
    let mut sets = vec![format!("foxglove_port={port}")];
    if let Some(a) = addr {
        a.parse::<std::net::IpAddr>().map_err(|_| bad())?;
        sets.push(format!("foxglove_address={a}"));
    }
    Ok(sets)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foxglove_argument_forms() {
        assert_eq!(foxglove_overrides("8765").unwrap(), ["foxglove_port=8765"]);
        assert_eq!(
            foxglove_overrides("0.0.0.0:9000").unwrap(),
            ["foxglove_port=9000", "foxglove_address=0.0.0.0"]
        );
        assert_eq!(
            foxglove_overrides("[::1]:8765").unwrap(),
            ["foxglove_port=8765", "foxglove_address=::1"]
        );
        for bad in [
            "",
            "x",
            "localhost:8765",
            "1.2.3.4:",
            "70000",
            "0",
            "1.2.3:80",
        ] {
            let e = foxglove_overrides(bad).unwrap_err();
            assert!(e.starts_with(&format!("--foxglove {bad}:")), "{bad}: {e}");
        }
    }

    #[test]
    fn a_port_in_use_is_refused_with_its_address() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = taken.local_addr().unwrap();
        let e = FoxgloveView::start(addr, &[("/state".into(), "gearbox_msgs/msg/GearboxState")])
            .err()
            .expect("a taken port is refused");
        assert!(
            e.contains(&addr.to_string()) && e.contains("foxglove_port"),
            "{e}"
        );
    }
}
