//! The main thread's side of the node: the six `rcl_interfaces` parameter services, the
//! parameter events, the gearbox description, /diagnostics once a second, the simulation
//! thread's notes for the log, and SIGINT/SIGTERM. Everything here runs inside the node's
//! async runtime and publishes with `async_publish`, so a slow reliable reader delays this
//! loop's next message, never the spinner or another thread.

use ros2_client::{Message, NodeLoggingHandle, RmwRequestId, Server};

use super::*;

/// The node's parameter services, in the request mapping of the ROS 2 middleware in use.
pub(super) struct ParameterServers {
    get: Server<rcl_interfaces::GetParametersRequest, rcl_interfaces::GetParametersResponse>,
    types:
        Server<rcl_interfaces::GetParameterTypesRequest, rcl_interfaces::GetParameterTypesResponse>,
    set: Server<rcl_interfaces::SetParametersRequest, rcl_interfaces::SetParametersResponse>,
    atomic: Server<
        rcl_interfaces::SetParametersRequest,
        rcl_interfaces::SetParametersAtomicallyResponse,
    >,
    list: Server<rcl_interfaces::ListParametersRequest, rcl_interfaces::ListParametersResponse>,
    describe: Server<
        rcl_interfaces::DescribeParametersRequest,
        rcl_interfaces::DescribeParametersResponse,
    >,
}

impl ParameterServers {
    /// `<fqn>/get_parameters` … `<fqn>/describe_parameters`, reliable, keep last 1000.
    pub(super) fn create(
        node: &mut Node,
        fqn: &str,
        mapping: ServiceMapping,
    ) -> Result<Self, NodeError> {
        let qos = ros2_client::QosProfile::publisher_default()
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 1000 });
        let named = |name: &str, ty: &str| -> Result<_, NodeError> {
            Ok((
                Name::parse(&format!("{fqn}/{name}"))
                    .map_err(|e| NodeError::Setup(format!("service name: {e:?}")))?,
                ServiceTypeName::new("rcl_interfaces", ty),
            ))
        };
        fn one<Req: Message + Clone + 'static, Resp: Message + 'static>(
            node: &mut Node,
            mapping: ServiceMapping,
            qos: &ros2_client::QosProfile,
            (name, ty): (Name, ServiceTypeName),
        ) -> Result<Server<Req, Resp>, NodeError> {
            node.create_server(mapping, &name, &ty, qos.clone(), qos.clone())
                .map_err(ros_err)
        }
        Ok(Self {
            get: one(
                node,
                mapping,
                &qos,
                named("get_parameters", "GetParameters")?,
            )?,
            types: one(
                node,
                mapping,
                &qos,
                named("get_parameter_types", "GetParameterTypes")?,
            )?,
            set: one(
                node,
                mapping,
                &qos,
                named("set_parameters", "SetParameters")?,
            )?,
            atomic: one(
                node,
                mapping,
                &qos,
                named("set_parameters_atomically", "SetParametersAtomically")?,
            )?,
            list: one(
                node,
                mapping,
                &qos,
                named("list_parameters", "ListParameters")?,
            )?,
            describe: one(
                node,
                mapping,
                &qos,
                named("describe_parameters", "DescribeParameters")?,
            )?,
        })
    }
}

/// The parameters and where a set goes: the simulation's command queue, the recorder, the
/// parameter events and the log.
pub(super) struct ParameterDesk<'a> {
    pub(super) parameters: NodeParameters,
    pub(super) commands: SyncSender<LiveChange>,
    pub(super) record: RecordSender,
    pub(super) recording: &'a AtomicBool,
    pub(super) events: &'a Publisher<raw::ParameterEvent>,
    pub(super) logger: &'a NodeLoggingHandle,
    pub(super) fqn: &'a str,
    /// The live Foxglove view: the parameter events and log lines go to it too.
    pub(super) view: Option<ViewSender>,
}

/// rcl_interfaces/msg/Log's levels.
const LOG_INFO: u8 = 20;
const LOG_WARN: u8 = 30;
const LOG_ERROR: u8 = 40;

/// The view's copy of a `/rosout` line (ros2-client's logger publishes the DDS one).
fn view_log(view: &Option<ViewSender>, fqn: &str, level: u8, text: &str) {
    if let Some(v) = view {
        let logger = fqn.trim_start_matches('/').replace('/', ".");
        if let Some(m) = log_message(&logger, level, text) {
            v.send(vec![("/rosout".into(), m)]);
        }
    }
}

fn refused(reason: String) -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: false,
        reason,
    }
}

fn accepted() -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: true,
        reason: String::new(),
    }
}

impl ParameterDesk<'_> {
    /// One set: validated on a copy, handed to its thread (bounded: a full queue refuses the
    /// set, "try again"), and only then kept, logged and announced on /parameter_events.
    async fn apply(&mut self, name: &str, value: ParameterValue) -> raw::SetParametersResult {
        let mut trial = self.parameters.clone();
        let change = match trial.set(name, value) {
            Ok(c) => c,
            Err(reason) => return refused(reason),
        };
        let handed = match change {
            Some(LiveChange::Record(on)) => self
                .record
                .control(on.then(|| trial.description_record()))
                .map(|()| self.recording.store(on, Ordering::Relaxed)),
            Some(c) => self.commands.try_send(c).map_err(|e| match e {
                mpsc::TrySendError::Full(_) => {
                    format!("the simulation has {COMMAND_QUEUE} changes waiting; try again")
                }
                mpsc::TrySendError::Disconnected(_) => "the simulation has stopped".to_string(),
            }),
            None => Ok(()),
        };
        if let Err(reason) = handed {
            return refused(reason);
        }
        self.parameters = trial;
        let value = self.parameters.get(name);
        let line = format!("parameter {name} set to {value:?}");
        ros2_client::rosout!(
            *self.logger,
            ros2_client::ros2::LogLevel::Info,
            "parameter {} set to {:?}",
            name,
            value
        );
        let event = raw::ParameterEvent {
            stamp: ros2_client::builtin_interfaces::Time::now(),
            node: self.fqn.to_string(),
            new_parameters: vec![],
            changed_parameters: vec![raw::Parameter {
                name: name.to_string(),
                value: value.into(),
            }],
            deleted_parameters: vec![],
        };
        if let Some(v) = &self.view {
            view_log(&self.view, self.fqn, LOG_INFO, &line);
            if let Some(m) = cdr_of(&event) {
                v.send(vec![("/parameter_events".into(), m)]);
            }
        }
        let _ = self.events.async_publish(event).await;
        accepted()
    }

    /// `set_parameters`: each on its own, in order.
    async fn set(&mut self, request: &[raw::Parameter]) -> Vec<raw::SetParametersResult> {
        let mut results = Vec::with_capacity(request.len());
        for p in request {
            let p = ros2_client::Parameter::from(p.clone());
            results.push(self.apply(&p.name, p.value).await);
        }
        results
    }

    /// `set_parameters_atomically`: all or nothing, every one validated on a copy first.
    async fn set_atomically(&mut self, request: &[raw::Parameter]) -> raw::SetParametersResult {
        let mut trial = self.parameters.clone();
        for p in request {
            let p = ros2_client::Parameter::from(p.clone());
            if let Err(reason) = trial.set(&p.name, p.value) {
                return refused(reason);
            }
        }
        for p in request {
            let p = ros2_client::Parameter::from(p.clone());
            let r = self.apply(&p.name, p.value).await;
            if !r.successful {
                return r;
            }
        }
        accepted()
    }
}

/// A request the middleware could decode, or `None` for an undecodable one (malformed,
/// truncated, the wrong type): counted, never answered.
fn decoded<T, E>(request: Result<T, E>, stats: &Stats) -> Option<T> {
    let r = request.ok();
    if r.is_none() {
        stats.refused_requests.fetch_add(1, Ordering::Relaxed);
    }
    r
}

/// The main thread's loop and what it works with.
pub(super) struct MainLoop<'a> {
    pub(super) servers: &'a ParameterServers,
    pub(super) desk: ParameterDesk<'a>,
    pub(super) description: super::topics::DescriptionWriter,
    /// The node, for the description's new writers.
    pub(super) node: &'a mut Node,
    pub(super) diagnostics: &'a Publisher<DiagnosticArray>,
    pub(super) stats: &'a Stats,
    pub(super) recorder: &'a Recorder,
    pub(super) notes: Receiver<SimNote>,
    pub(super) logger: &'a NodeLoggingHandle,
    pub(super) realtime_factor: f64,
    pub(super) end_of_life: EndOfLife,
    /// The live Foxglove view, and the full name of the description topic it shows.
    pub(super) view: Option<ViewSender>,
    pub(super) description_topic: String,
}

impl MainLoop<'_> {
    async fn publish_diagnostics(&self, end_of_life: Option<&str>, measured: f64) {
        let array = diagnostic_array(
            self.desk.fqn,
            self.stats,
            &self.recorder.state(),
            self.realtime_factor,
            measured,
            end_of_life,
        );
        if let Some(v) = &self.view {
            let m = ViewMessage::Diagnostics(array.clone());
            v.send(vec![("/diagnostics".into(), m)]);
        }
        let _ = self.diagnostics.async_publish(array).await;
    }

    /// Serves the parameters and publishes /diagnostics until the simulation has ended and
    /// the publisher drained its queue (`sim_done`, `publisher_done`), or a signal.
    pub(super) async fn run(
        mut self,
        sim_done: impl Fn() -> bool,
        publisher_done: impl Fn() -> bool,
    ) -> StopReason {
        use tokio::signal::unix::{signal, SignalKind};
        let servers = self.servers;
        let stats = self.stats;
        let mut get_s = servers.get.receive_request_stream();
        let mut types_s = servers.types.receive_request_stream();
        let mut set_s = servers.set.receive_request_stream();
        let mut atomic_s = servers.atomic.receive_request_stream();
        let mut list_s = servers.list.receive_request_stream();
        let mut describe_s = servers.describe.receive_request_stream();
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        let mut poll = tokio::time::interval(Duration::from_millis(20));
        // SIGTSTP (Ctrl-Z) is caught and refused, and a SIGCONT (the process was stopped, by
        // SIGSTOP, a debugger or a suspend, and has run again) stops the node: see
        // StopReason::Resumed.
        let (mut sigint, mut sigterm, mut sigtstp, mut sigcont) = match (
            signal(SignalKind::interrupt()),
            signal(SignalKind::terminate()),
            signal(SignalKind::from_raw(libc::SIGTSTP)),
            signal(SignalKind::from_raw(libc::SIGCONT)),
        ) {
            (Ok(a), Ok(b), Ok(c), Ok(d)) => (a, b, c, d),
            _ => {
                return StopReason::ModelError(
                    "cannot install the SIGINT/SIGTERM/SIGTSTP/SIGCONT handlers".into(),
                )
            }
        };
        let mut last = (Instant::now(), 0u64);
        // The end of life as the simulation thread last reported it.
        let mut end_of_life: Option<String> = None;
        // The description's text, rebuilt after every set (`stale`), published when it changed.
        let (mut described, mut stale) = (String::new(), true);
        loop {
            if std::mem::take(&mut stale) {
                let text = self.desk.parameters.description_text();
                if text != described {
                    if let Some(v) = &self.view {
                        let m = ViewMessage::Text(StringMsg { data: text.clone() });
                        v.send(vec![(self.description_topic.clone(), m)]);
                    }
                    if let Err(e) = self.description.publish(self.node, text.clone()).await {
                        eprintln!("gearbox_sim: {e}");
                        let level = ros2_client::ros2::LogLevel::Warn;
                        ros2_client::rosout!(*self.logger, level, "{}", e);
                    }
                    described = text;
                }
            }
            let params = &self.desk.parameters;
            tokio::select! {
                Some(r) = get_s.next() => if let Some((id, req)) = decoded(r, stats) {
                    let values = req.names.iter().map(|n| params.get(n).into()).collect();
                    let response = rcl_interfaces::GetParametersResponse { values };
                    respond(&servers.get, id, response).await;
                },
                Some(r) = types_s.next() => if let Some((id, req)) = decoded(r, stats) {
                    let values = req.names.iter().map(|n| params.describe(n).ptype).collect();
                    let response = rcl_interfaces::GetParameterTypesResponse { values };
                    respond(&servers.types, id, response).await;
                },
                Some(r) = set_s.next() => if let Some((id, req)) = decoded(r, stats) {
                    let results = self.desk.set(&req.parameter).await;
                    let response = rcl_interfaces::SetParametersResponse { results };
                    respond(&servers.set, id, response).await;
                    stale = true;
                },
                Some(r) = atomic_s.next() => if let Some((id, req)) = decoded(r, stats) {
                    let result = self.desk.set_atomically(&req.parameter).await;
                    let response = rcl_interfaces::SetParametersAtomicallyResponse { result };
                    respond(&servers.atomic, id, response).await;
                    stale = true;
                },
                Some(r) = list_s.next() => if let Some((id, req)) = decoded(r, stats) {
                    let (names, prefixes) = params.list(&req.prefixes, req.depth);
                    let result = rcl_interfaces::ListParametersResult { names, prefixes };
                    let response = rcl_interfaces::ListParametersResponse { result };
                    respond(&servers.list, id, response).await;
                },
                Some(r) = describe_s.next() => if let Some((id, req)) = decoded(r, stats) {
                    let values = req.names.iter().map(|n| raw_descriptor(&params.describe(n)));
                    let response =
                        rcl_interfaces::DescribeParametersResponse { values: values.collect() };
                    respond(&servers.describe, id, response).await;
                },
                _ = tick.tick() => {
                    let now = Instant::now();
                    let published = stats.sim_published_ns.load(Ordering::Relaxed);
                    let wall = now.duration_since(last.0).as_secs_f64();
                    let simulated = published.saturating_sub(last.1) as f64 * 1e-9;
                    let measured = if wall > 0.0 { simulated / wall } else { 0.0 };
                    last = (now, published);
                    self.publish_diagnostics(end_of_life.as_deref(), measured).await;
                    // The view has no late-joiner replay of a latched topic: the description
                    // goes to it again once a second (DDS readers get it transient local).
                    if let Some(v) = &self.view {
                        let m = ViewMessage::Text(StringMsg { data: described.clone() });
                        v.send(vec![(self.description_topic.clone(), m)]);
                    }
                },
                _ = poll.tick() => {
                    // Whether the simulation had ended before its notes are read: then every
                    // note it sent is read below.
                    let ended = sim_done();
                    while let Ok(note) = self.notes.try_recv() {
                        match note {
                            SimNote::Log(n) => {
                                eprintln!("gearbox_sim: {n}");
                                let level = ros2_client::ros2::LogLevel::Warn;
                                ros2_client::rosout!(*self.logger, level, "{}", n);
                                view_log(&self.view, self.desk.fqn, LOG_WARN, &n);
                            }
                            // The end of life: ERROR on /rosout and at once on /diagnostics.
                            SimNote::EndOfLife(m) => {
                                if let Some(m) = &m {
                                    eprintln!("gearbox_sim: ERROR: {m}");
                                    let level = ros2_client::ros2::LogLevel::Error;
                                    ros2_client::rosout!(*self.logger, level, "{}", m);
                                    view_log(&self.view, self.desk.fqn, LOG_ERROR, m);
                                }
                                self.publish_diagnostics(m.as_deref(), 0.0).await;
                                end_of_life = m;
                            }
                        }
                    }
                    if ended {
                        // Let the publisher drain the queue first.
                        while !publisher_done() {
                            tokio::time::sleep(Duration::from_millis(5)).await;
                        }
                        return match (stats.model_error.get(), end_of_life) {
                            (Some(e), _) => StopReason::ModelError(e.clone()),
                            (None, Some(m)) if self.end_of_life == EndOfLife::Stop => {
                                StopReason::EndOfLife(m)
                            }
                            _ => StopReason::Duration,
                        };
                    }
                },
                _ = sigint.recv() => return StopReason::Signal("SIGINT"),
                _ = sigterm.recv() => return StopReason::Signal("SIGTERM"),
                _ = sigtstp.recv() => {
                    let m = "SIGTSTP (Ctrl-Z) refused: a stopped node loses its DDS event loop \
                             (rustdds 0.15 ends it on the interrupted poll a stop causes); stop \
                             it with Ctrl-C";
                    eprintln!("gearbox_sim: {m}");
                    ros2_client::rosout!(*self.logger, ros2_client::ros2::LogLevel::Warn, "{}", m);
                },
                _ = sigcont.recv() => {
                    // `timeout` (and some supervisors) send SIGCONT right after the SIGINT or
                    // SIGTERM, in case the process was stopped: the signal that asked for the
                    // stop is the reason, whichever of the two this select took first. Their
                    // handlers may run on two threads at once, so the other one is waited for
                    // a moment.
                    let asked = tokio::time::timeout(Duration::from_millis(50), async {
                        tokio::select! {
                            _ = sigint.recv() => StopReason::Signal("SIGINT"),
                            _ = sigterm.recv() => StopReason::Signal("SIGTERM"),
                        }
                    });
                    return asked.await.unwrap_or(StopReason::Resumed);
                },
            }
        }
    }
}

/// Answers one request (a requester gone meanwhile is not an error of the node).
async fn respond<Req: Message + 'static, Resp: Message + 'static>(
    server: &Server<Req, Resp>,
    id: RmwRequestId,
    response: Resp,
) {
    let _ = server.async_send_response(id, response).await;
}
