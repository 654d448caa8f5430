//! The real-time node `gearbox_sim`: the simulation on its own thread, a publisher thread that
//! sends each block when its last sample is due on the wall clock (absolute deadlines, so no
//! drift over hours), a mesh-table builder thread for wear and load changes, a recorder thread,
//! and the ROS side (spinner, parameter services, /diagnostics, signals) on the main thread.
//! Bounded channels of typed commands run between them (DESIGN.md, rule 14).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures::StreamExt;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    parameters::raw, rcl_interfaces, Context, MessageTypeName, Name, Node, NodeName, NodeOptions,
    ParameterValue, Publisher, ServiceMapping, ServiceTypeName,
};

use crate::bag::writer::QosProfile as BagQos;
use crate::config::{EndOfLife, FaultParams, ParamLayers, Params};
use crate::diagnosis::LiveIndicators;
use crate::gear::life::MeshTableError;
use crate::gear::mesh::{MeshModel, MeshTables};
use crate::gear::teeth::GearSide;
use crate::msgs::{
    AccelerationBlock, Clock, DiagnosticArray, DiagnosticStatus, Fault, FaultState, GearboxState,
    Header, KeyValue, RosMessage, StringMsg, TachoPulses, Time, VibrationIndicators,
};
use crate::ros::args::{DiscoveryRange, RosEnv, ServiceFlavour};
use crate::ros::foxglove::{
    cdr_of, log_message, FoxgloveView, ViewMessage, ViewReport, ViewSender,
};
use crate::ros::params::{raw_descriptor, LiveChange, NodeParameters};
use crate::ros::recorder::{RecordSender, RecordState, Recorder};
use crate::telemetry::{
    fault_state, mesh_tables, place_bearing_defects, worn_out_fault, Telemetry, TelemetryMessage,
};

/// The default node name.
pub const NODE_NAME: &str = crate::config::NODE_NAME;

/// Blocks the simulation may run ahead of the wall clock (the publish queue): `lookahead_s`
/// (simulated s; 0.32 at defaults) of blocks of `block_duration` s, rounded up, at least one.
/// It absorbs the moments the simulation thread gets less than the real-time share of a core
/// (another process, a host that runs the virtual CPU slow for a while; its compute factor is
/// 1.3–3.6 at defaults, depending on the machine). A live parameter change takes effect in the
/// stream this much simulated time later (once the queue is full).
pub fn queue_blocks(lookahead_s: f64, block_duration: f64) -> usize {
    // The 1e-9 keeps 0.32 s of 0.01 s blocks at 32, not 33 from the rounding of the quotient.
    ((lookahead_s / block_duration - 1e-9).ceil() as usize).max(1)
}

/// Time from start to the first block's deadline, s: room for the first blocks to be computed.
const START_LEAD_S: f64 = 0.1;

/// The fewest RK4 steps per mesh period a live speed may leave (accuracy of k_m(t)).
pub const MIN_STEPS_PER_MESH_PERIOD: f64 = 16.0;

/// How the node is set up.
pub struct NodeSettings {
    pub layers: ParamLayers,
    pub params: Params,
    /// Namespace, `/` or `/a/b`.
    pub namespace: String,
    pub node_name: String,
    pub env: RosEnv,
    /// Stop after this much simulated time, s (None: until SIGINT/SIGTERM).
    pub duration: Option<f64>,
    /// Topic remaps (from, to), from `-r`.
    pub remaps: Vec<(String, String)>,
    /// Publish `/clock` when the pace is not real time (in a fleet only the first instance
    /// does: the instances share one pace).
    pub clock: bool,
}

/// Why the node stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    Duration,
    Signal(&'static str),
    /// The model failed (non-finite state, …): nothing after it was published.
    ModelError(String),
    /// A gear reached its wear limit with `end_of_life: stop` (the message names it): the
    /// block at the limit was the last published.
    EndOfLife(String),
    /// The process was stopped (SIGSTOP, a debugger, a system suspend) and continued
    /// (SIGCONT). rustdds 0.15's event-loop threads end on the EINTR that a stop makes their
    /// poll return (Linux returns it from epoll_wait after a stop even without a handler), so
    /// the node could no longer publish, discover or answer: it stops, recordings finalised,
    /// rather than run on silent.
    Resumed,
}

/// What `StopReason::Resumed` tells the user.
pub fn resumed_message() -> String {
    crate::ros::dds::stopped_and_continued(
        "the node could no longer publish or answer; it stopped with its recordings finalised",
    )
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub stop: StopReason,
    pub blocks_published: u64,
    pub deadline_misses: u64,
    pub dropped_blocks: u64,
    pub simulated_s: f64,
    pub wall_s: f64,
    /// How late the sending of a block started after its deadline (the publisher thread woken
    /// late, or held up sending the block before by a slow reliable reader): p99 and maximum
    /// over the run, s.
    pub publish_lateness_p99_s: f64,
    pub publish_lateness_max_s: f64,
    /// Where the time of a miss went (0 when the pace is off): the longest one block took to
    /// compute on the simulation thread, the longest the publisher took to send one block's
    /// messages, and the least time a block was computed before its deadline (negative: after
    /// it, a miss), s.
    pub max_block_compute_s: f64,
    pub max_block_publish_s: f64,
    pub min_block_lead_s: f64,
    /// The simulation thread's time computing blocks (wall-clock time inside the telemetry's
    /// block, summed), s; the simulated time computed per second of it is the compute
    /// real-time factor (`/diagnostics`' `compute_realtime_factor`).
    pub compute_s: f64,
    pub compute_realtime_factor: f64,
    /// Parameter-service requests that could not be decoded (malformed, truncated, the wrong
    /// type), dropped unanswered.
    pub refused_requests: u64,
    /// `accel/<sensor>/indicators` messages published; published blocks the indicator thread
    /// was too far behind to take (64 waiting); the thread's computing time, s.
    pub indicators_published: u64,
    pub indicator_dropped_blocks: u64,
    pub indicator_busy_s: f64,
    pub recording: RecordState,
    /// The live Foxglove view's figures (`None` when it was off).
    pub foxglove: Option<ViewReport>,
}

/// A failure to start.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("ROS 2: {0}")]
    Ros(String),
    #[error("{0}")]
    Setup(String),
}

fn ros_err(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Ros(format!("{e:?}"))
}

mod diagnostics;
mod services;
mod topics;
mod workers;

use diagnostics::*;
use services::*;
pub(crate) use topics::epoch_ns;
use topics::*;
use workers::*;

/// Runs the node until the duration, a signal or a model error; the bag is finalised.
pub fn run(settings: NodeSettings, mut log: impl FnMut(&str)) -> Result<RunReport, NodeError> {
    // The live Foxglove view first: a port in use stops the start before anything exists.
    let view = start_view(&settings, &mut log)?;
    let context = new_context(&settings.env)?;
    run_in(&context, settings, view, log)
}

/// Runs a fleet of nodes on one DDS participant (`gearbox-sim run --fleet`), each on its own
/// threads, until each has stopped; `log` gets each instance's namespace and line. Every live
/// view is started before anything else, so a port in use stops the whole start. Each entry of
/// the result is that instance's report, or why it could not start.
pub fn run_fleet(
    fleet: Vec<NodeSettings>,
    log: impl Fn(&str, &str) + Sync,
) -> Result<Vec<Result<RunReport, NodeError>>, NodeError> {
    let Some(first) = fleet.first() else {
        return Ok(Vec::new());
    };
    let env = first.env.clone();
    let mut views = Vec::with_capacity(fleet.len());
    for s in &fleet {
        views.push(start_view(s, |m: &str| log(&s.namespace, m))?);
    }
    let context = new_context(&env)?;
    let log = &log;
    let context = &context;
    Ok(std::thread::scope(|scope| {
        let handles: Vec<_> = fleet
            .into_iter()
            .zip(views)
            .map(|(s, view)| {
                let ns = s.namespace.clone();
                std::thread::Builder::new()
                    .name(format!("node {ns}"))
                    .spawn_scoped(scope, move || {
                        run_in(context, s, view, |m: &str| log(&ns, m))
                    })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| match h {
                Ok(h) => h
                    .join()
                    .unwrap_or_else(|_| Err(NodeError::Setup("the node's thread panicked".into()))),
                Err(e) => Err(NodeError::Setup(format!("node thread: {e}"))),
            })
            .collect()
    }))
}

/// The live Foxglove view of `settings`, when it asks for one.
fn start_view(
    settings: &NodeSettings,
    mut log: impl FnMut(&str),
) -> Result<Option<FoxgloveView>, NodeError> {
    let Some(address) = settings.params.node.foxglove else {
        return Ok(None);
    };
    let topics = published_topics(settings, settings.params.node.realtime_factor);
    let v = FoxgloveView::start(address, &topics).map_err(NodeError::Setup)?;
    log(&format!(
        "foxglove view on ws://{} ({} topics; layout foxglove/gearbox-sim.json)",
        v.address(),
        topics.len()
    ));
    Ok(Some(v))
}

/// The DDS participant and its ROS 2 context: loopback only when the environment says so.
fn new_context(env: &RosEnv) -> Result<Context, NodeError> {
    let participant = crate::ros::dds::participant(env).map_err(NodeError::Setup)?;
    Context::from_domain_participant(participant).map_err(ros_err)
}

/// Runs one node in `context` (with its live view, if any) until the duration, a signal or a
/// model error; the bag is finalised.
fn run_in(
    context: &Context,
    settings: NodeSettings,
    view: Option<FoxgloveView>,
    mut log: impl FnMut(&str),
) -> Result<RunReport, NodeError> {
    let realtime_factor = settings.params.node.realtime_factor;
    let view_sender = || view.as_ref().map(FoxgloveView::sender);
    let options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(false);
    let node_name = NodeName::new(&settings.namespace, &settings.node_name)
        .map_err(|e| NodeError::Setup(format!("node name: {e:?}")))?;
    let mut node = context.new_node(node_name, options).map_err(ros_err)?;
    let fqn = node.fully_qualified_name();

    // Parameters and their services, in the request mapping of the ROS 2 middleware in use.
    let mut parameters = NodeParameters::new(settings.layers.clone(), settings.params.clone());
    let mapping = match settings.env.flavour {
        ServiceFlavour::FastDds => ServiceMapping::Enhanced,
        ServiceFlavour::Cyclone => ServiceMapping::Cyclone,
    };
    let servers = ParameterServers::create(&mut node, &fqn, mapping)?;
    let main_pubs = MainPublishers::create(&mut node, context, &settings)?;
    let pubs = make_publishers(&mut node, &settings, realtime_factor)?;
    let indicators = if settings.params.node.indicator_rate_hz > 0.0 {
        let live = LiveIndicators::new(
            &settings.params,
            settings.params.node.indicator_rate_hz,
            settings.params.node.indicator_window_samples,
        )
        .map_err(|e| NodeError::Setup(e.to_string()))?;
        Some((
            live,
            make_indicator_publishers(&mut node, &settings, realtime_factor)?,
        ))
    } else {
        None
    };
    let logger = node.logging_handle();

    // The simulation, with stamps in ROS (wall-clock) time from the first block's start.
    let params = settings.params.clone();
    let tables = mesh_tables(&params, params.operating.wear_cycles)
        .map_err(|e| NodeError::Setup(e.to_string()))?;
    let mut tele = Telemetry::new(&params, tables).map_err(|e| NodeError::Setup(e.to_string()))?;
    let block_duration = tele.block_duration();
    let step = tele.simulation().step_size();
    let max_speed =
        2.0 * std::f64::consts::PI / (params.gear.z1 as f64 * MIN_STEPS_PER_MESH_PERIOD * step);
    parameters.set_speed_limit(
        max_speed,
        format!(
            "above {:.0} r/min the fixed RK4 step ({:.2} us) leaves fewer than {MIN_STEPS_PER_MESH_PERIOD} steps per mesh period; raise sample_rate_hz or restart with a finer step",
            max_speed * 60.0 / (2.0 * std::f64::consts::PI),
            step * 1e6
        ),
    );
    let lead = Duration::from_secs_f64(START_LEAD_S);
    let t0 = Instant::now() + lead;
    let origin_ns = epoch_ns() + lead.as_nanos() as u64;
    tele.set_time_origin(origin_ns);

    let stop = Arc::new(AtomicBool::new(false));
    let stats = Arc::new(Stats::new());
    let (cmd_tx, cmd_rx) = mpsc::sync_channel::<LiveChange>(COMMAND_QUEUE);
    let (notes_tx, notes_rx) = mpsc::sync_channel::<SimNote>(NOTE_QUEUE);
    let lookahead_blocks = queue_blocks(params.node.lookahead_s, block_duration);
    let (block_tx, block_rx) = mpsc::sync_channel::<Block>(lookahead_blocks);
    // At most one build in flight, one answer each.
    let (build_tx, build_rx) = mpsc::sync_channel::<BuildRequest>(1);
    let (built_tx, built_rx) = mpsc::sync_channel::<Built>(1);
    let bag_qos = if params.node.sensor_reliable {
        BagQos::reliable(10)
    } else {
        BagQos::sensor_data()
    };
    let recorder = Recorder::spawn(params.node.clone(), bag_qos)
        .map_err(|e| NodeError::Setup(format!("recorder thread: {e}")))?;
    let recording = Arc::new(AtomicBool::new(false));
    if params.node.record {
        recorder
            .sender()
            .control(Some(parameters.description_record()))
            .map_err(NodeError::Setup)?;
        recording.store(true, Ordering::Relaxed);
    }

    let spawn = |name: &str| std::thread::Builder::new().name(name.to_string());
    let builder_thread = spawn("tables")
        .spawn(move || build_loop(build_rx, built_tx))
        .map_err(|e| NodeError::Setup(e.to_string()))?;
    let sim_thread = {
        let (stop, stats, p) = (stop.clone(), stats.clone(), params.clone());
        let duration = settings.duration;
        spawn("simulation")
            .spawn(move || {
                let channels = SimChannels {
                    commands: cmd_rx,
                    blocks: block_tx,
                    build_tx,
                    built_rx,
                    notes: notes_tx,
                };
                sim_loop(tele, p, channels, stop, stats, duration)
            })
            .map_err(|e| NodeError::Setup(e.to_string()))?
    };
    let (indicator_tx, indicator_thread) = match indicators {
        Some((live, ipubs)) => {
            let (tx, rx) = mpsc::sync_channel::<Vec<TelemetryMessage>>(INDICATOR_QUEUE);
            let (stats, rec, recording) = (stats.clone(), recorder.sender(), recording.clone());
            let view = view_sender();
            let thread = spawn("indicators")
                .spawn(move || indicator_loop(live, rx, ipubs, rec, recording, view, stats))
                .map_err(|e| NodeError::Setup(e.to_string()))?;
            (Some(tx), Some(thread))
        }
        None => (None, None),
    };
    let pub_thread = {
        let (stop, stats, rec, recording) = (
            stop.clone(),
            stats.clone(),
            recorder.sender(),
            recording.clone(),
        );
        let view = view_sender();
        spawn("publisher")
            .spawn(move || {
                publish_loop(
                    pubs,
                    indicator_tx,
                    block_rx,
                    rec,
                    recording,
                    view,
                    stop,
                    stats,
                    t0,
                    origin_ns,
                    block_duration,
                    realtime_factor,
                )
            })
            .map_err(|e| NodeError::Setup(e.to_string()))?
    };
    let started = Instant::now();
    log(&format!(
        "node {fqn} on ROS domain {} ({}), parameter services for {}; {} sensors at {} Hz, blocks of {} samples; realtime_factor {}, lookahead {} blocks",
        settings.env.domain_id,
        match settings.env.range {
            DiscoveryRange::Localhost => "localhost only",
            DiscoveryRange::Subnet => "subnet",
        },
        match settings.env.flavour {
            ServiceFlavour::FastDds => "rmw_fastrtps_cpp (Enhanced mapping)",
            ServiceFlavour::Cyclone => "rmw_cyclonedds_cpp (Cyclone mapping)",
        },
        params.telemetry.sensors.len(),
        params.telemetry.sample_rate,
        params.telemetry.block_samples,
        realtime_factor,
        lookahead_blocks,
    ));
    ros2_client::rosout!(
        logger,
        ros2_client::ros2::LogLevel::Info,
        "gearbox_sim started: {} sensors at {} Hz",
        params.telemetry.sensors.len(),
        params.telemetry.sample_rate
    );

    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| NodeError::Setup(format!("async runtime: {e}")))?;
    let spinner = node.spinner().map_err(ros_err)?;
    let stop_reason = runtime.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let main_loop = MainLoop {
            servers: &servers,
            desk: ParameterDesk {
                parameters,
                commands: cmd_tx,
                record: recorder.sender(),
                recording: &recording,
                events: &main_pubs.events,
                logger: &logger,
                fqn: &fqn,
                view: view_sender(),
            },
            description: main_pubs.description,
            node: &mut node,
            diagnostics: &main_pubs.diagnostics,
            stats: &stats,
            recorder: &recorder,
            notes: notes_rx,
            logger: &logger,
            realtime_factor,
            end_of_life: params.node.end_of_life,
            view: view_sender(),
            description_topic: full_topic(
                &settings.namespace,
                "gearbox_description",
                &settings.remaps,
            ),
        };
        let reason = main_loop
            .run(|| sim_thread.is_finished(), || pub_thread.is_finished())
            .await;
        node.stop_spinner();
        let _ = tokio::time::timeout(Duration::from_millis(500), spin).await;
        reason
    });
    stop.store(true, Ordering::Relaxed);
    let _ = sim_thread.join();
    let _ = pub_thread.join();
    // It ends once the publisher is gone; its last indicators reach the recording first.
    if let Some(t) = indicator_thread {
        let _ = t.join();
    }
    let _ = builder_thread.join();
    let recording = recorder.finish();
    if let StopReason::ModelError(e) = &stop_reason {
        ros2_client::rosout!(
            logger,
            ros2_client::ros2::LogLevel::Error,
            "model stopped: {}",
            e
        );
    }
    let view = view.map(FoxgloveView::finish);
    Ok(RunReport::from_stats(
        stop_reason,
        &stats,
        started.elapsed().as_secs_f64(),
        recording,
        view,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topics_resolve_in_the_namespace_with_remaps() {
        assert_eq!(full_topic("/", "accel/a", &[]), "/accel/a");
        assert_eq!(full_topic("/plant/gb", "state", &[]), "/plant/gb/state");
        assert_eq!(full_topic("/plant", "/diagnostics", &[]), "/diagnostics");
        let remaps = vec![("state".to_string(), "truth".to_string())];
        assert_eq!(full_topic("/gb", "state", &remaps), "/gb/truth");
    }

    /// The publish queue of `lookahead_s`: whole blocks, rounded up, at least one; the defaults'
    /// 0.32 s of 10 ms blocks is 32 (not 33 from the quotient's rounding).
    #[test]
    fn lookahead_is_whole_blocks() {
        let params = params_with(&[]);
        let d = Telemetry::new(&params, mesh_tables(&params, 0.0).unwrap())
            .unwrap()
            .block_duration();
        assert!((d - 0.01).abs() < 1e-15, "{d}");
        assert_eq!(queue_blocks(params.node.lookahead_s, d), 32);
        assert_eq!(queue_blocks(0.16, d), 16);
        assert_eq!(queue_blocks(0.0101, d), 2);
        assert_eq!(queue_blocks(0.001, d), 1);
        assert_eq!(queue_blocks(10.0, d), 1000);
        // 1 s of 4096-sample blocks at 48 kHz (85.3 ms each): 12 blocks.
        assert_eq!(queue_blocks(1.0, 4096.0 / 48_000.0), 12);
    }

    /// One second of blocks: 100 at the defaults (512 samples at 51.2 kHz, 10 ms a block),
    /// scaled by a faster pace, real time for "as fast as possible" (0), never below 10.
    #[test]
    fn the_sensor_history_holds_one_second_of_blocks() {
        let block = 512.0 / 51_200.0;
        assert_eq!(topics::sensor_history_depth(block, 1.0), 100);
        assert_eq!(topics::sensor_history_depth(block, 2.0), 200);
        assert_eq!(topics::sensor_history_depth(block, 0.0), 100);
        assert_eq!(topics::sensor_history_depth(block, 0.25), 100);
        assert_eq!(topics::sensor_history_depth(0.5, 1.0), 10);
    }

    /// The defaults with `sets` applied (key, JSON value), validated.
    fn params_with(sets: &[(&str, serde_json::Value)]) -> Params {
        let mut layers = ParamLayers::defaults();
        for (k, v) in sets {
            layers.set_value("test", k, v.clone()).unwrap();
        }
        layers.validate().unwrap()
    }

    /// Runs the node's simulation and builder threads on the defaults, sends `faults` as a live
    /// change before the first block and returns (f, d, n): the index of the first block that
    /// carries a FaultState listing a fault, of the first block whose samples or state differ
    /// from a healthy run, and the number of blocks compared. The consumer is paced at one block
    /// per 10 ms until the new FaultState appears (as the publisher is), then takes 20 more.
    fn fault_takes_effect(faults: FaultParams) -> (usize, usize, usize) {
        let params = params_with(&[]);
        let tele = Telemetry::new(&params, mesh_tables(&params, 0.0).unwrap()).unwrap();
        let block_duration = tele.block_duration();
        let (cmd_tx, cmd_rx) = mpsc::sync_channel(COMMAND_QUEUE);
        let (block_tx, block_rx) =
            mpsc::sync_channel::<Block>(queue_blocks(params.node.lookahead_s, block_duration));
        let (build_tx, build_rx) = mpsc::sync_channel(1);
        let (built_tx, built_rx) = mpsc::sync_channel(1);
        let (notes_tx, _notes_rx) = mpsc::sync_channel(NOTE_QUEUE);
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(Stats::new());
        cmd_tx.send(LiveChange::Faults(Box::new(faults))).unwrap();
        let builder = std::thread::spawn(move || build_loop(build_rx, built_tx));
        let sim = {
            let (stop, stats, p) = (stop.clone(), stats.clone(), params.clone());
            std::thread::spawn(move || {
                let channels = SimChannels {
                    commands: cmd_rx,
                    blocks: block_tx,
                    build_tx,
                    built_rx,
                    notes: notes_tx,
                };
                sim_loop(tele, p, channels, stop, stats, None)
            })
        };
        let mut blocks = Vec::new();
        let mut first_fault = None;
        while first_fault.is_none_or(|f| blocks.len() < f + 20) {
            let b = block_rx.recv_timeout(Duration::from_secs(30)).unwrap();
            let listed = b
                .messages
                .iter()
                .any(|m| matches!(m, TelemetryMessage::Faults(s) if !s.faults.is_empty()));
            if listed && first_fault.is_none() {
                first_fault = Some(blocks.len());
            }
            assert!(blocks.len() < 3000, "no FaultState with the faults in 30 s");
            blocks.push(b.messages);
            if first_fault.is_none() {
                std::thread::sleep(Duration::from_secs_f64(block_duration));
            }
        }
        stop.store(true, Ordering::Relaxed);
        drop(block_rx);
        sim.join().unwrap();
        builder.join().unwrap();
        // The healthy run, block by block: accel samples and the state at each block's end.
        let mut healthy = Telemetry::new(&params, mesh_tables(&params, 0.0).unwrap()).unwrap();
        let key = |ms: &[TelemetryMessage]| -> Vec<u64> {
            let mut v = Vec::new();
            for m in ms {
                match m {
                    TelemetryMessage::Acceleration(a) => {
                        v.extend(a.samples.iter().map(|x| x.to_bits() as u64))
                    }
                    TelemetryMessage::State(s) => {
                        v.push(s.dynamic_transmission_error_m.to_bits());
                        v.push(s.mesh_force_n.to_bits());
                    }
                    _ => {}
                }
            }
            v
        };
        let mut first_difference = blocks.len();
        for (i, b) in blocks.iter().enumerate() {
            let mut out = Vec::new();
            healthy.next_block(&mut out).unwrap();
            if key(b) != key(&out) {
                first_difference = i;
                break;
            }
        }
        (first_fault.unwrap(), first_difference, blocks.len())
    }

    /// A live fault change takes effect between two blocks and `faults` lists it with the first
    /// block computed with it: every block before that one is bit for bit the healthy run's,
    /// and the signal differs from that block or the next (a crack on one of 24 pinion teeth
    /// meets the wheel once per pinion revolution, 10.3 ms at 5818 r/min, about one block).
    #[test]
    fn a_live_fault_is_listed_with_the_first_block_it_changes() {
        use serde_json::json;
        let crack = params_with(&[
            ("pinion_crack_tooth", json!(7)),
            ("pinion_crack_depth_mm", json!(1.0)),
        ]);
        let bearing = params_with(&[("bearing1_outer_race_defect_mm", json!(1.0))]);
        for (what, p) in [("crack (new tables)", crack), ("bearing spall", bearing)] {
            let (f, d, n) = fault_takes_effect(p.faults);
            eprintln!("{what}: `faults` lists it at block {f}, the signal changes at block {d}");
            assert!(f >= 1, "{what}: the faults listed in the first block");
            assert!(
                d >= f,
                "{what}: the signal changed at block {d}, before `faults` at {f}"
            );
            assert!(
                d <= f + 1,
                "{what}: `faults` at block {f}, the signal changed at {d} of {n}"
            );
        }
    }

    /// Unpaced, the simulation does not run away from its tables: with a builder that takes
    /// 0.4 s of wall clock per request (as one at nice 19 starved by other load), accelerated
    /// ageing over 1.5 simulated s keeps the wear the state reports (the level of the tables in
    /// use) within two ageing steps (1 % of the level, ≥ 1e6 cycles, each) and three blocks'
    /// wear of the wear accrued. Without the wait the model ran on at its own speed and the
    /// tables fell one 0.4 s of blocks further behind with every build.
    #[test]
    fn unpaced_ageing_waits_for_a_slow_builder() {
        use serde_json::json;
        let start = 1e8;
        let rate = 2e3;
        let params = params_with(&[
            ("realtime_factor", json!(0.0)),
            ("wear_cycles", json!(start)),
            ("wear_rate", json!(rate)),
        ]);
        let z1 = params.gear.z1 as f64;
        let tele = Telemetry::new(&params, mesh_tables(&params, start).unwrap()).unwrap();
        let block_duration = tele.block_duration();
        let (_cmd_tx, cmd_rx) = mpsc::sync_channel(COMMAND_QUEUE);
        let (block_tx, block_rx) =
            mpsc::sync_channel::<Block>(queue_blocks(params.node.lookahead_s, block_duration));
        let (build_tx, slow_rx) = mpsc::sync_channel::<BuildRequest>(1);
        let (slow_tx, build_rx) = mpsc::sync_channel(1);
        let (built_tx, built_rx) = mpsc::sync_channel(1);
        let (notes_tx, _notes_rx) = mpsc::sync_channel(NOTE_QUEUE);
        let delay = std::thread::spawn(move || {
            for r in slow_rx {
                std::thread::sleep(Duration::from_millis(400));
                if slow_tx.send(r).is_err() {
                    break;
                }
            }
        });
        let builder = std::thread::spawn(move || build_loop(build_rx, built_tx));
        let sim = std::thread::spawn(move || {
            let channels = SimChannels {
                commands: cmd_rx,
                blocks: block_tx,
                build_tx,
                built_rx,
                notes: notes_tx,
            };
            let stop = Arc::new(AtomicBool::new(false));
            sim_loop(
                tele,
                params,
                channels,
                stop,
                Arc::new(Stats::new()),
                Some(1.5),
            )
        });
        // The wear accrued as the simulation accrues it: each block at the pinion speed it
        // starts with (the previous block's end).
        let mut accrued = start;
        let mut speed_rpm = 5818.0;
        let mut worst: f64 = 0.0;
        let mut n = 0;
        for b in block_rx {
            accrued += rate * z1 * speed_rpm / 60.0 * block_duration;
            let state = b
                .messages
                .iter()
                .find_map(|m| match m {
                    TelemetryMessage::State(s) => Some(s.clone()),
                    _ => None,
                })
                .expect("a state per block");
            // Two steps, and three blocks' wear: each step is seen at the end of a block, the
            // block computed while the wait is flagged still has the older tables.
            let bound = 2.0 * (0.01 * accrued).max(1e6)
                + 3.0 * rate * z1 * speed_rpm / 60.0 * block_duration;
            let lag = accrued - state.wear_cycles;
            worst = worst.max(lag);
            assert!(
                lag <= bound,
                "block {n}: the tables at N_s = {:e}, the wear accrued {accrued:e}: {lag:e} behind (at most {bound:e})",
                state.wear_cycles
            );
            speed_rpm = state.pinion_speed_rpm;
            n += 1;
        }
        sim.join().unwrap();
        delay.join().unwrap();
        builder.join().unwrap();
        assert_eq!(n, 150);
        eprintln!(
            "unpaced ageing, a 0.4 s builder: the tables at most {worst:e} cycles behind the wear"
        );
    }

    #[test]
    fn p99_is_the_99th_percentile() {
        // 99 samples in bin 2 (0.2–0.3 ms), one in bin 50: p99 is bin 2's upper edge.
        let mut h = vec![0u64; LATENESS_BINS + 1];
        h[2] = 99;
        h[50] = 1;
        assert!((p99(&h) - 3e-4).abs() < 1e-12);
        h[50] = 2;
        assert!((p99(&h) - 5.1e-3).abs() < 1e-12);
        assert_eq!(p99(&[]), 0.0);
    }
}
