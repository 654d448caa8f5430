//! The node's worker threads and what they exchange: the simulation thread (blocks ahead of
//! the wall clock), the publisher thread (each block at its deadline) and the mesh-table
//! builder (wear, load and fault changes; the end of life), with the counters they share.

use super::*;

/// Live changes the simulation thread may have waiting (a burst of parameter sets): beyond
/// it a set is refused ("try again"), never queued without bound.
pub(super) const COMMAND_QUEUE: usize = 64;
/// Notes of the simulation thread for the log that may wait for the main thread.
pub(super) const NOTE_QUEUE: usize = 64;
/// Published blocks waiting for the indicator thread; beyond it a block is left out of the
/// indicators (counted; the windows start afresh after the gap).
pub(super) const INDICATOR_QUEUE: usize = 64;

/// The simulation thread's channels; every one bounded.
pub(super) struct SimChannels {
    /// Live changes in ([`COMMAND_QUEUE`]).
    pub(super) commands: Receiver<LiveChange>,
    /// Computed blocks out ([`queue_blocks`](super::queue_blocks) of `lookahead_s`; the thread waits when it
    /// is full).
    pub(super) blocks: SyncSender<Block>,
    /// Requests to the builder (at most one in flight) and what it built.
    pub(super) build_tx: SyncSender<BuildRequest>,
    pub(super) built_rx: Receiver<Built>,
    /// Lines for the log (stderr and /rosout), written by the main thread: the real-time
    /// thread never writes to stderr itself. A log line is dropped and counted when the queue
    /// is full; an end-of-life change waits for room (retried each block, never lost).
    pub(super) notes: SyncSender<SimNote>,
}

/// What the simulation thread tells the main thread.
pub(super) enum SimNote {
    /// A line for the log.
    Log(String),
    /// The end of life reached ([`EndOfLifeReached::message`]) or ended (`None`: a new gear).
    EndOfLife(Option<String>),
}

/// Sends a note for the log without blocking; a full queue drops it (counted).
fn note(notes: &SyncSender<SimNote>, stats: &Stats, text: String) {
    if notes.try_send(SimNote::Log(text)).is_err() {
        stats.dropped_notes.fetch_add(1, Ordering::Relaxed);
    }
}

/// A request to the builder thread: the parameters as they are now.
pub(super) struct BuildRequest {
    pub(super) params: Params,
    /// Wear level N_s of the tables.
    pub(super) wear: f64,
    /// Whether new mesh tables are needed (wear, load or gear faults changed); otherwise only
    /// the fault state's ground truth is made.
    pub(super) tables: bool,
}

/// What the builder thread made of a [`BuildRequest`]: swapped in between two blocks.
pub(super) struct Built {
    pub(super) tables: Option<MeshTables>,
    pub(super) wear: f64,
    /// The faults of the request (the tables carry its gear side).
    pub(super) faults: FaultParams,
    /// Their ground truth ([`fault_state`]).
    pub(super) state: FaultState,
    /// Set when the request's wear level was beyond the pair's limit and `tables` are the
    /// tables at the limit.
    pub(super) end_of_life: Option<EndOfLifeReached>,
}

/// A gear worn to its limit (accelerated ageing): the builder's finding.
pub(super) struct EndOfLifeReached {
    /// The limit, N_s (the wear level of the tables built at it).
    pub(super) cycles: f64,
    /// Its ground-truth entry ([`worn_out_fault`]).
    pub(super) fault: Fault,
    /// "pinion worn to its limit at N_s = …" with the criterion.
    pub(super) message: String,
}

/// One computed block.
pub(super) struct Block {
    pub(super) index: u64,
    /// Simulated time at the block's end, s.
    pub(super) sim_end: f64,
    /// When the simulation thread finished computing it.
    pub(super) ready: Instant,
    pub(super) messages: Vec<TelemetryMessage>,
}

/// Counters shared by the threads (for /diagnostics).
pub(super) struct Stats {
    pub(super) blocks_published: AtomicU64,
    pub(super) deadline_misses: AtomicU64,
    /// Indicator messages published; blocks the indicator thread was too far behind to take;
    /// its computing time, ns.
    pub(super) indicators_published: AtomicU64,
    pub(super) indicator_dropped_blocks: AtomicU64,
    pub(super) indicator_busy_ns: AtomicU64,
    pub(super) dropped_blocks: AtomicU64,
    /// Simulated time published, ns.
    pub(super) sim_published_ns: AtomicU64,
    /// Wall time the simulation thread spent computing, ns.
    pub(super) compute_ns: AtomicU64,
    /// Simulated time computed, ns (the simulation's clock at the last block's end).
    pub(super) sim_computed_ns: AtomicU64,
    /// Simulated time computed by this run, ns (the blocks' durations summed: from 0 also
    /// when the run resumed a state).
    pub(super) sim_span_ns: AtomicU64,
    /// Mesh-table swaps done.
    pub(super) table_swaps: AtomicU64,
    /// Longest compute of one block, publish of one block, ns; least lead of a block's
    /// completion over its deadline, ns (i64::MAX until the first).
    pub(super) max_compute_ns: AtomicU64,
    pub(super) max_publish_ns: AtomicU64,
    pub(super) min_lead_ns: AtomicI64,
    /// Longest a block's sending started after its deadline, ns.
    pub(super) max_lateness_ns: AtomicU64,
    /// Publish lateness behind the deadline: counts per 0.1 ms bin, the last bin ≥ 100 ms
    /// ([`LATENESS_BINS`] + 1 bins; atomics, so the publisher takes no lock).
    pub(super) lateness: Box<[AtomicU64]>,
    /// Notes of the simulation thread dropped because the log queue was full.
    pub(super) dropped_notes: AtomicU64,
    /// Why the model stopped, set once by the simulation thread as it stops (no lock).
    pub(super) model_error: OnceLock<String>,
    /// Parameter-service requests that could not be decoded.
    pub(super) refused_requests: AtomicU64,
}

impl Stats {
    pub(super) fn new() -> Self {
        let zero = || AtomicU64::new(0);
        Self {
            blocks_published: zero(),
            deadline_misses: zero(),
            indicators_published: zero(),
            indicator_dropped_blocks: zero(),
            indicator_busy_ns: zero(),
            dropped_blocks: zero(),
            sim_published_ns: zero(),
            compute_ns: zero(),
            sim_computed_ns: zero(),
            sim_span_ns: zero(),
            table_swaps: zero(),
            max_compute_ns: zero(),
            max_publish_ns: zero(),
            min_lead_ns: AtomicI64::new(i64::MAX),
            max_lateness_ns: zero(),
            lateness: (0..=LATENESS_BINS).map(|_| zero()).collect(),
            dropped_notes: zero(),
            model_error: OnceLock::new(),
            refused_requests: zero(),
        }
    }

    /// Simulated seconds computed per second the simulation thread spent computing them (0
    /// before the first block): its headroom over real time on its core.
    pub(super) fn compute_realtime_factor(&self) -> f64 {
        let compute = self.compute_ns.load(Ordering::Relaxed);
        if compute == 0 {
            return 0.0;
        }
        self.sim_span_ns.load(Ordering::Relaxed) as f64 / compute as f64
    }

    /// The lateness histogram now.
    pub(super) fn lateness_counts(&self) -> Vec<u64> {
        self.lateness
            .iter()
            .map(|c| c.load(Ordering::Relaxed))
            .collect()
    }
}

/// The simulation thread: computes blocks ahead of the wall clock into the bounded queue.
#[allow(clippy::too_many_arguments)]
pub(super) fn sim_loop(
    mut tele: Telemetry,
    mut params: Params,
    channels: SimChannels,
    stop: Arc<AtomicBool>,
    stats: Arc<Stats>,
    duration: Option<f64>,
) {
    set_thread_nice(REALTIME_NICE);
    let SimChannels {
        commands,
        blocks,
        build_tx,
        built_rx,
        notes,
    } = channels;
    // The wear history accrued at the starting torque: a live load change does not re-wear
    // the teeth at the new torque (wear_load_torque_nm = 0 means "the starting torque" here).
    params
        .wear
        .load_torque
        .get_or_insert(params.operating.load_torque);
    let block_duration = tele.block_duration();
    let total = duration.map(|d| (d / block_duration).ceil().max(1.0) as u64);
    let mut ramp = params.node.speed_ramp;
    let mut wear_rate = params.node.wear_rate;
    let mut wear_target = params.operating.wear_cycles;
    let mut tables_wear = wear_target;
    let mut tables_torque = params.operating.load_torque;
    // The faults of the last request and those in effect (tables and bearings).
    let mut requested_faults = params.faults.clone();
    let mut effective_faults = params.faults.clone();
    let mut in_flight = false;
    // The wear level of the build in flight (of the last one sent).
    let mut requested_wear = tables_wear;
    // Unpaced (realtime_factor 0) there is no clock to keep: once the next build is due while
    // one is still in flight, the simulation waits for it, so the tables lag the wear at most
    // one step more and never fall behind without bound (a builder at nice 19 next to other
    // load got ~1 % of a core, and an unpaced ageing run went on for minutes past the wear limit
    // it never saw). Paced, the simulation never waits: the tables land when they are built.
    let unpaced = params.node.realtime_factor == 0.0;
    let mut wait_for_build = false;
    // The wear limit once reached (the wear level stays at or below it) and its ground truth.
    let mut worn: Option<(f64, Fault)> = None;
    // An end-of-life change the main thread has not taken yet (sent when the queue has room).
    let mut end_of_life_note: Option<Option<String>> = None;
    let mut last_block = false;
    let mut index = 0u64;
    let z1 = params.gear.z1 as f64;
    while !stop.load(Ordering::Relaxed) && total.is_none_or(|n| index < n) {
        while let Ok(cmd) = commands.try_recv() {
            let r = match cmd {
                LiveChange::Speed(w) => tele.simulation_mut().set_speed_target(w, ramp),
                LiveChange::SpeedRamp(r) => {
                    ramp = r;
                    let target = tele.simulation().pinion_speed_target();
                    tele.simulation_mut().set_speed_target(target, ramp)
                }
                LiveChange::LoadTorque(t) => {
                    params.operating.load_torque = t;
                    tele.simulation_mut().set_load_torque(t)
                }
                LiveChange::WearCycles(n) => {
                    wear_target = n;
                    Ok(())
                }
                LiveChange::WearRate(r) => {
                    wear_rate = r;
                    Ok(())
                }
                LiveChange::Sensor { name, config } => {
                    if let Err(e) = tele.retune_sensor(&name, config) {
                        note(&notes, &stats, e.to_string());
                    }
                    Ok(())
                }
                LiveChange::Faults(f) => {
                    params.faults = *f;
                    Ok(())
                }
                // Recording is the main thread's.
                LiveChange::Record(_) => Ok(()),
            };
            if let Err(e) = r {
                note(&notes, &stats, format!("command refused by the model: {e}"));
            }
        }
        // New mesh tables and faults, made off this thread, swap in between blocks; the
        // faults' ground truth goes out with the first block computed with them.
        while let Some(built) = if std::mem::take(&mut wait_for_build) {
            built_rx.recv().ok()
        } else {
            built_rx.try_recv().ok()
        } {
            if let Some(tables) = built.tables {
                tele.simulation_mut().set_tables(tables);
                tele.set_wear_cycles(built.wear);
                tables_wear = built.wear;
                stats.table_swaps.fetch_add(1, Ordering::Relaxed);
                // New tables below the limit (wear_cycles set back: a new gear) end the end
                // of life.
                if worn.as_ref().is_some_and(|(l, _)| built.wear < *l) {
                    worn = None;
                    end_of_life_note = Some(None);
                    let mut state = tele.faults().clone();
                    state.faults.retain(|f| f.kind != "worn_out");
                    tele.set_faults(state);
                }
            }
            if let Some(eol) = built.end_of_life {
                wear_target = eol.cycles;
                let mut state = tele.faults().clone();
                state.faults.push(eol.fault.clone());
                tele.set_faults(state);
                worn = Some((eol.cycles, eol.fault));
                end_of_life_note = Some(Some(eol.message));
                last_block = params.node.end_of_life == EndOfLife::Stop;
            }
            if built.faults != effective_faults {
                if built.faults.bearings != effective_faults.bearings
                    || built.faults.slip != effective_faults.slip
                {
                    let defects = place_bearing_defects(&built.faults, tele.simulation());
                    if let Err(e) = tele
                        .simulation_mut()
                        .set_bearing_defects(&defects, built.faults.slip)
                    {
                        note(
                            &notes,
                            &stats,
                            format!("bearing defects refused by the model: {e}"),
                        );
                    }
                }
                let mut state = built.state;
                state.faults.extend(worn.iter().map(|(_, f)| f.clone()));
                tele.set_faults(state);
                effective_faults = built.faults;
            }
            in_flight = false;
        }
        if let Some(m) = end_of_life_note.take() {
            if let Err(mpsc::TrySendError::Full(SimNote::EndOfLife(m))) =
                notes.try_send(SimNote::EndOfLife(m))
            {
                end_of_life_note = Some(m);
            }
        }
        // The ageing stops at the limit (and goes on from a new gear).
        if wear_rate > 0.0 && worn.is_none() {
            let mesh_cycles = z1 * tele.simulation().pinion_speed() / (2.0 * std::f64::consts::PI)
                * block_duration;
            wear_target += wear_rate * mesh_cycles;
        }
        if let Some((l, _)) = &worn {
            wear_target = wear_target.min(*l);
        }
        let wear_due = wear_build_due(wear_target, tables_wear, wear_rate);
        let torque_changed = params.operating.load_torque != tables_torque;
        let gear_changed = params.faults.gear != requested_faults.gear;
        let tables = wear_due || torque_changed || gear_changed;
        if !in_flight && (tables || params.faults != requested_faults) {
            let mut p = params.clone();
            p.operating.wear_cycles = wear_target;
            let request = BuildRequest {
                params: p,
                wear: wear_target,
                tables,
            };
            if build_tx.try_send(request).is_ok() {
                in_flight = true;
                requested_wear = wear_target;
                tables_torque = params.operating.load_torque;
                requested_faults = params.faults.clone();
            }
        }
        if unpaced && in_flight {
            wait_for_build = wear_build_due(wear_target, requested_wear, wear_rate)
                || params.operating.load_torque != tables_torque
                || params.faults != requested_faults;
        }
        let t0 = Instant::now();
        let mut messages = Vec::with_capacity(tele.sensor_names().count() + 3);
        if let Err(e) = tele.next_block(&mut messages) {
            let _ = stats.model_error.set(e.to_string());
            break;
        }
        let sim_end = tele.simulation().time();
        let compute = t0.elapsed().as_nanos() as u64;
        stats.compute_ns.fetch_add(compute, Ordering::Relaxed);
        stats.max_compute_ns.fetch_max(compute, Ordering::Relaxed);
        stats
            .sim_computed_ns
            .store((sim_end * 1e9) as u64, Ordering::Relaxed);
        stats
            .sim_span_ns
            .fetch_add((block_duration * 1e9).round() as u64, Ordering::Relaxed);
        if blocks
            .send(Block {
                index,
                sim_end,
                ready: Instant::now(),
                messages,
            })
            .is_err()
        {
            break;
        }
        index += 1;
        if last_block {
            break;
        }
    }
    // Stopping: the thread may wait now (the main thread reads the notes until it ends).
    if let Some(m) = end_of_life_note {
        let _ = notes.send(SimNote::EndOfLife(m));
    }
}

/// Whether tables at the wear level `target` are due over tables at `built` (cycles): a set
/// wear level is built exactly; accelerated ageing (`wear_rate` > 0) steps by 1 % (≥ 1e6
/// cycles).
fn wear_build_due(target: f64, built: f64, wear_rate: f64) -> bool {
    let gap = (target - built).abs();
    gap > 0.0 && (wear_rate == 0.0 || gap >= (0.01 * target).max(1e6))
}

/// The publisher thread: sends each block when its last sample is due.
#[allow(clippy::too_many_arguments)]
pub(super) fn publish_loop(
    pubs: Publishers,
    indicators: Option<SyncSender<Vec<TelemetryMessage>>>,
    blocks: Receiver<Block>,
    record: RecordSender,
    recording: Arc<AtomicBool>,
    view: Option<ViewSender>,
    stop: Arc<AtomicBool>,
    stats: Arc<Stats>,
    t0: Instant,
    origin_ns: u64,
    block_duration: f64,
    realtime_factor: f64,
) {
    set_thread_nice(REALTIME_NICE);
    loop {
        let block = match blocks.recv_timeout(Duration::from_millis(50)) {
            Ok(b) => b,
            Err(RecvTimeoutError::Timeout) => {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => break,
        };
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if realtime_factor > 0.0 {
            let due = t0
                + Duration::from_secs_f64(
                    (block.index + 1) as f64 * block_duration / realtime_factor,
                );
            // A miss is a block the simulation had not computed by its deadline (it fell
            // behind the wall clock); a publisher woken late or held up by a slow reliable
            // reader shows as publish lateness instead.
            let lead = if block.ready > due {
                -((block.ready - due).as_nanos() as i64)
            } else {
                (due - block.ready).as_nanos() as i64
            };
            stats.min_lead_ns.fetch_min(lead, Ordering::Relaxed);
            if lead < 0 {
                stats.deadline_misses.fetch_add(1, Ordering::Relaxed);
            }
            let now = Instant::now();
            if now < due {
                std::thread::sleep(due - now);
            }
            let late = Instant::now().saturating_duration_since(due);
            stats
                .max_lateness_ns
                .fetch_max(late.as_nanos() as u64, Ordering::Relaxed);
            stats.lateness[((late.as_secs_f64() / LATENESS_BIN_S) as usize).min(LATENESS_BINS)]
                .fetch_add(1, Ordering::Relaxed);
        }
        let sending = Instant::now();
        let mut failed = false;
        for m in &block.messages {
            let r = match m {
                TelemetryMessage::Acceleration(a) => pubs
                    .accel
                    .get(&a.sensor_id)
                    .map(|p| p.publish(a.clone()).is_ok()),
                TelemetryMessage::Tacho(t) => pubs
                    .tacho
                    .get(&t.shaft)
                    .map(|p| p.publish(t.clone()).is_ok()),
                TelemetryMessage::State(s) => Some(pubs.state.publish(s.clone()).is_ok()),
                TelemetryMessage::Faults(f) => Some(pubs.faults.publish(f.clone()).is_ok()),
                // The indicator thread publishes these; a block never carries them.
                TelemetryMessage::Indicators(_) => Some(true),
            };
            failed |= r != Some(true);
        }
        let clock = Clock {
            clock: Time::from_nanos(origin_ns + (block.sim_end * 1e9).round() as u64),
        };
        if let Some(c) = &pubs.clock {
            let _ = c.publish(clock.clone());
        }
        stats
            .max_publish_ns
            .fetch_max(sending.elapsed().as_nanos() as u64, Ordering::Relaxed);
        if failed {
            stats.dropped_blocks.fetch_add(1, Ordering::Relaxed);
        }
        stats.blocks_published.fetch_add(1, Ordering::Relaxed);
        if let Some(tx) = &indicators {
            let samples: Vec<TelemetryMessage> = block
                .messages
                .iter()
                .filter(|m| {
                    matches!(
                        m,
                        TelemetryMessage::Acceleration(_) | TelemetryMessage::Tacho(_)
                    )
                })
                .cloned()
                .collect();
            if tx.try_send(samples).is_err() {
                stats
                    .indicator_dropped_blocks
                    .fetch_add(1, Ordering::Relaxed);
            }
        }
        stats
            .sim_published_ns
            .store((block.sim_end * 1e9) as u64, Ordering::Relaxed);
        if let Some(v) = &view {
            let full = |m: &TelemetryMessage| {
                let rel = m.topic();
                pubs.names.get(&rel).cloned().unwrap_or(rel)
            };
            let mut batch: Vec<(String, ViewMessage)> = block
                .messages
                .iter()
                .map(|m| (full(m), ViewMessage::Telemetry(m.clone())))
                .collect();
            if pubs.clock.is_some() {
                batch.push(("/clock".into(), ViewMessage::Clock(clock)));
            }
            v.send(batch);
        }
        if recording.load(Ordering::Relaxed) {
            let log_ns = epoch_ns();
            let named = block
                .messages
                .into_iter()
                .map(|m| {
                    let topic = pubs
                        .names
                        .get(&m.topic())
                        .cloned()
                        .unwrap_or_else(|| m.topic());
                    (topic, m)
                })
                .collect();
            record.block(named, log_ns);
        }
    }
}

/// The indicator thread: the published samples in, `accel/<sensor>/indicators` out (and into
/// the recording), computed by [`LiveIndicators`] below the real-time threads' priority.
pub(super) fn indicator_loop(
    mut live: LiveIndicators,
    blocks: Receiver<Vec<TelemetryMessage>>,
    pubs: BTreeMap<String, (String, Publisher<VibrationIndicators>)>,
    record: RecordSender,
    recording: Arc<AtomicBool>,
    view: Option<ViewSender>,
    stats: Arc<Stats>,
) {
    set_thread_nice(INDICATOR_NICE);
    // Ends when the publisher thread drops its sender.
    for messages in blocks {
        let started = Instant::now();
        let out = live.push(&messages);
        let mut named = Vec::new();
        for m in out {
            if let Some((topic, p)) = pubs.get(&m.sensor_id) {
                if p.publish(m.clone()).is_ok() {
                    stats.indicators_published.fetch_add(1, Ordering::Relaxed);
                }
                named.push((topic.clone(), TelemetryMessage::Indicators(m)));
            }
        }
        stats
            .indicator_busy_ns
            .fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
        if let (Some(v), false) = (&view, named.is_empty()) {
            let batch = named
                .iter()
                .map(|(t, m)| (t.clone(), ViewMessage::Telemetry(m.clone())));
            v.send(batch.collect());
        }
        if !named.is_empty() && recording.load(Ordering::Relaxed) {
            record.block(named, epoch_ns());
        }
    }
}

/// The indicator thread's nice value: below the real-time threads, above the table builder.
pub(super) const INDICATOR_NICE: i32 = 10;

/// Sets this thread's nice value (Linux); raising priority (negative) needs CAP_SYS_NICE and is
/// skipped without it. Returns whether it was applied.
pub(super) fn set_thread_nice(nice: i32) -> bool {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority on this thread's own id; no memory is touched.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, nice) == 0
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = nice;
        false
    }
}

/// The nice value of the real-time threads (simulation, publisher) when the process may
/// raise it: they then keep their deadlines while other processes load the cores.
pub(super) const REALTIME_NICE: i32 = -10;

/// The mesh-table builder thread: parameters in; tables (when asked) and the faults' ground
/// truth out.
pub(super) fn build_loop(requests: Receiver<BuildRequest>, built: SyncSender<Built>) {
    // Lowest CPU priority: the tables are built in the simulation's spare time, never in its.
    set_thread_nice(19);
    // The pair's wear limit once a level was found worn out: accelerated ageing keeps asking
    // for more wear, and the gear pair and its wear load do not change while the node runs, so
    // levels beyond it are not rebuilt (the tables at the limit stay in use).
    let mut limit: Option<f64> = None;
    for r in requests {
        let mut end_of_life = None;
        let mut wear = r.wear;
        let tables = if !r.tables || limit.is_some_and(|l| r.wear > l) {
            None
        } else {
            match mesh_tables(&r.params, r.wear) {
                Ok(t) => Some(t),
                Err(e @ MeshTableError::WornOut { .. }) => match worn_out(&r.params, r.wear) {
                    Some((tables, eol)) => {
                        limit = Some(eol.cycles);
                        wear = eol.cycles;
                        end_of_life = Some(eol);
                        Some(tables)
                    }
                    None => {
                        limit = Some(r.wear);
                        eprintln!(
                            "gearbox_sim: ERROR: mesh tables at N_s = {:e} refused and no wear limit found below it (the last good tables stay in use): {e}",
                            r.wear
                        );
                        None
                    }
                },
                Err(e) => {
                    eprintln!(
                        "gearbox_sim: ERROR: mesh tables at N_s = {:e} refused (the last good tables stay in use): {e}",
                        r.wear
                    );
                    None
                }
            }
        };
        let state = fault_state(&r.params);
        let out = Built {
            tables,
            wear,
            faults: r.params.faults,
            state,
            end_of_life,
        };
        if built.send(out).is_err() {
            break;
        }
    }
}

/// The pair's wear limit below `beyond` (a level found worn out) and the tables at it: ~1 s
/// of bisection on the builder thread.
pub(super) fn worn_out(params: &Params, beyond: f64) -> Option<(MeshTables, EndOfLifeReached)> {
    let model = MeshModel::new(&params.mesh_params());
    let l = model.wear_limit().filter(|l| l.cycles < beyond)?;
    let tables = mesh_tables(params, l.cycles).ok()?;
    // The gear that wears out first, or the pair when a slice stiffness ends the life.
    let component = l.gear().map_or("mesh", GearSide::name);
    let fraction = params.wear.min_thickness_fraction;
    let message = format!(
        "{} worn to its limit at N_s = {:.4e} ({:.0} N·m wear load; a tooth is worn out at {:.0} % of its section: {})",
        match l.gear() {
            Some(side) => side.name(),
            None => "the gear pair",
        },
        l.cycles,
        l.wear_torque,
        fraction * 100.0,
        l.cause
    );
    Some((
        tables,
        EndOfLifeReached {
            cycles: l.cycles,
            fault: worn_out_fault(component, l.cycles, fraction),
            message,
        },
    ))
}
