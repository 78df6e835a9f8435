//! From a [`Config`] to a running daemon: the controller, the learned state, telemetry, the
//! robot link (serial, TCP, or the virtual robot on the simulator over a loopback) and the
//! loop. Used by `epuckd` itself and by `bench -- loop`.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use epuck_sim::{Sim, World};
use tokio::sync::mpsc;

use crate::config::Config;
use crate::frame::RobotModel;
use crate::link::{BoxStream, LinkConfig, Session, Transport};
use crate::proto::Protocol;
use crate::virtual_robot::{self, Options, VirtualRobot};

use super::engine::{self, Control, Daemon, DaemonError, LoopSettings, Report, RunStarts};
use super::io::LinkFault;
use super::io::Pilot;
use super::notify::Notifier;
use super::pilot::{AnyPilot, PilotError};
use super::session_io::SessionIo;
use super::signals;
use super::sim_arena::SimArena;
use super::state::{self, LearnedState, StateError};
use crate::config::daemon::{Endpoint, InvalidDaemonConfig, Pace};
use crate::observe::telemetry::{Rotation, Telemetry, last_run};
use crate::observe::{
    Heartbeat, ObserveError, ObserveOptions, Observer, SessionClock, SessionHeader,
    TELEMETRY_SCHEMA, digest, rfc3339,
};
use crate::record::Sinks;
use crate::runs::RunLimits;
use crate::virtual_robot::SharedBody;

/// A hook that wraps the virtual robot's end of each new loopback stream (tests: fault
/// injection, recording the bytes the robot receives).
pub type StreamWrap = Box<dyn FnMut(BoxStream) -> BoxStream + Send>;

/// What the caller provides besides the configuration.
pub struct LaunchOptions {
    /// systemd notifications.
    pub notifier: Notifier,
    /// Where run summaries and the total go.
    pub out: Box<dyn Write + Send>,
    /// Record per-cycle timing in the report (bench).
    pub record_timing: bool,
    /// Session knobs; the reconnect backoff is taken from `[daemon]`.
    pub link: LinkConfig,
    /// Sim only: wrap the robot's end of each loopback stream.
    pub sim_wrap: Option<StreamWrap>,
    /// When the runtime's timer driver started (see [`LoopSettings::wheel_origin`]).
    pub wheel_origin: Option<tokio::time::Instant>,
    /// Reopen the telemetry file on SIGHUP (the daemon; not in tests).
    pub reopen_on_sighup: bool,
}

impl Default for LaunchOptions {
    fn default() -> Self {
        LaunchOptions {
            notifier: Notifier::disabled(),
            out: Box::new(std::io::stdout()),
            record_timing: false,
            link: LinkConfig::default(),
            sim_wrap: None,
            wheel_origin: None,
            reopen_on_sighup: false,
        }
    }
}

impl std::fmt::Debug for LaunchOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LaunchOptions")
            .field("record_timing", &self.record_timing)
            .field("link", &self.link)
            .finish_non_exhaustive()
    }
}

/// Why the daemon could not start (or could not save its state at the end).
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A `[daemon]` value is unusable.
    #[error(transparent)]
    Config(#[from] InvalidDaemonConfig),
    /// The controller could not be built (bad seeds file, ...).
    #[error(transparent)]
    Pilot(#[from] PilotError),
    /// The state file could not be read or written.
    #[error(transparent)]
    State(#[from] StateError),
    /// The state file does not fit the controller.
    #[error("{path}: {message}")]
    Resume {
        /// The state file.
        path: PathBuf,
        /// What does not fit.
        message: String,
    },
    /// The telemetry file could not be opened.
    #[error("telemetry {path}: {source}")]
    Telemetry {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The simulator world could not be loaded.
    #[error("world {name}: {message}")]
    World {
        /// `--world` as given.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// The link could not be set up (a permanent problem: a missing or non-tty device, an
    /// unresolvable host, the sim loopback failing).
    #[error("link: {0}")]
    Link(String),
    /// A file the daemon must write later (state, telemetry) is not writable now.
    #[error("{path}: not writable: {source}")]
    NotWritable {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The recording or the live view could not start.
    #[error(transparent)]
    Observe(#[from] ObserveError),
    /// The ROS 2 node could not start, or was asked for and is not built in.
    #[error("{0}")]
    Ros2(String),
    /// The loop ended with an error.
    #[error(transparent)]
    Daemon(#[from] DaemonError),
}

impl LaunchError {
    /// The process exit status (README "Exit status"): 2 when the link gave up after its
    /// retry budget, 1 for everything else (configuration, files, wrong robot).
    pub fn exit_code(&self) -> u8 {
        match self {
            LaunchError::Daemon(e) => e.exit_code(),
            _ => 1,
        }
    }
}

/// How the daemon ended.
#[derive(Debug)]
pub struct Finished {
    /// The runs and totals; `None` when shut down before the robot was reached.
    pub report: Option<Report>,
    /// The controller at the end (tests look at its network).
    pub pilot: AnyPilot,
}

/// The loop settings for a `[daemon]` section at `pace`.
pub fn loop_settings(
    config: &Config,
    pace: Pace,
    record_timing: bool,
    wheel_origin: Option<tokio::time::Instant>,
) -> LoopSettings {
    let d = &config.daemon;
    let speed = match pace {
        Pace::Speed(x) => x,
        Pace::Fast => 1.0,
    };
    LoopSettings {
        // (Exact at real time: 192 ms must stay a multiple of the wheel's 64 ms.)
        tick: if speed == 1.0 {
            d.period()
        } else {
            d.period().div_f64(speed)
        },
        missed_tick: d.missed_tick,
        limits: RunLimits {
            max_time: Duration::from_secs_f64(d.max_run_time_s),
            max_collisions: d.max_collisions,
            collision_threshold: config.perception.collision_threshold,
            rho: d.rho,
        },
        runs: d.runs,
        backoff_min: Duration::from_millis(d.reconnect_backoff_min_ms),
        backoff_max: Duration::from_millis(d.reconnect_backoff_max_ms),
        reconnect_attempts: d.reconnect_attempts,
        system: d.system,
        state_path: d.state.clone(),
        record_timing,
        wheel_origin,
        wake_lead: match pace {
            Pace::Speed(_) if d.precise_wake => Some(super::engine::WAKE_LEAD),
            _ => None,
        },
    }
}

/// What the checked `[daemon]` section says about where the robot is and how fast to run.
struct Target {
    endpoint: Endpoint,
    model: RobotModel,
    pace: Pace,
    /// Simulated-time factor (1 at real time and under `--fast`, whose clock is paused).
    speed: f64,
}

/// Build everything from `config` (its `[daemon]` section already layered with the command
/// line) and run until the runs are done or `control` says stop. This is the composition
/// root: every part of the daemon (controller, learned state, link, sinks, loop) is made
/// here, once, from the configuration.
///
/// Every input is checked before the robot is touched. `--fast` needs the caller's runtime
/// to run on tokio's paused clock.
pub async fn run(
    config: &Config,
    control: &mut mpsc::UnboundedReceiver<Control>,
    opts: LaunchOptions,
) -> Result<Finished, LaunchError> {
    let d = &config.daemon;
    let target = check_inputs(config, &opts.link).await?;
    let (pilot, resumed) = build_pilot(config)?;
    let dds = check_ros2(config)?;
    let runs_completed = resumed.as_ref().map_or(0, |s| s.runs_completed);
    let telemetry = open_telemetry(config, opts.reopen_on_sighup)?;
    // Run numbers continue across restarts: after the state file's, and after the last run
    // in the telemetry file (even without a state file).
    let first_run = runs_completed.max(d.telemetry.as_deref().and_then(last_run).unwrap_or(0)) + 1;
    let settings = loop_settings(config, target.pace, opts.record_timing, opts.wheel_origin);
    let link = link_config(config, &opts.link);
    let notifier = opts.notifier;
    // Ready once the input is known good: waiting for a robot that is switched off is part
    // of the service's normal life (the watchdog is petted meanwhile).
    notifier.ready(&format!("connecting to {}", target.endpoint));
    let robot = connect_robot(
        config,
        &target,
        &link,
        &settings,
        control,
        &notifier,
        opts.sim_wrap,
        first_run,
    )
    .await?;
    let Some((io, starts)) = robot else {
        return Ok(Finished {
            report: None,
            pilot,
        });
    };
    log_start(config, &target, &io);
    let header = session_header(
        config,
        &target.endpoint,
        target.model,
        io.session().and_then(|s| s.firmware()).map(str::to_owned),
        first_run,
    );
    let parts = SinkParts {
        target: &target,
        header: &header,
        link: &link,
        pilot: &pilot,
        dds,
    };
    let (sinks, clock) = build_sinks(config, parts, telemetry).await?;
    let mut daemon =
        Daemon::new(settings, pilot, io, starts, sinks, notifier, opts.out).with_clock(clock);
    if let Some(st) = resumed {
        let path = d.state.clone().unwrap_or_default();
        let done = st.runs_completed;
        daemon.resume(st).map_err(|message| LaunchError::Resume {
            path: path.clone(),
            message,
        })?;
        tracing::info!("resuming from {}: {done} runs done", path.display());
    }
    if first_run > runs_completed + 1 {
        tracing::info!("run numbers continue from the telemetry file: run {first_run} is next");
    }
    daemon.set_next_run(first_run);
    let report = daemon.run(control).await?;
    Ok(Finished {
        report: Some(report),
        pilot: daemon.into_pilot(),
    })
}

/// Check the `[daemon]` section and the endpoint before anything is built: permanent
/// problems (a bad value, a state file that cannot be written, a missing device, an
/// unresolvable host) are reported now, not retried (exit status 1).
async fn check_inputs(config: &Config, link: &LinkConfig) -> Result<Target, LaunchError> {
    let d = &config.daemon;
    d.validate()?;
    let endpoint = d.endpoint()?;
    let model = d.robot_model(&endpoint);
    let pace = d.pace()?;
    let speed = match pace {
        Pace::Speed(x) => x,
        Pace::Fast => 1.0,
    };
    if let Some(p) = &d.state {
        crate::atomic::check_writable(p).map_err(|source| LaunchError::NotWritable {
            path: p.clone(),
            source,
        })?;
    }
    match &endpoint {
        Endpoint::Serial(path) => {
            crate::link::serial::check_device(path).map_err(LaunchError::Link)?;
        }
        Endpoint::Tcp(addr) => {
            resolve(addr, Duration::from_millis(link.connect_timeout_ms)).await?
        }
        Endpoint::Sim => {}
    }
    Ok(Target {
        endpoint,
        model,
        pace,
        speed,
    })
}

/// `addr` resolves to at least one address within `t`.
async fn resolve(addr: &str, t: Duration) -> Result<(), LaunchError> {
    match tokio::time::timeout(t, tokio::net::lookup_host(addr)).await {
        Ok(Ok(mut a)) => match a.next() {
            Some(_) => Ok(()),
            None => Err(LaunchError::Link(format!("{addr}: no address"))),
        },
        Ok(Err(e)) => Err(LaunchError::Link(format!("{addr}: cannot resolve: {e}"))),
        Err(_) => Err(LaunchError::Link(format!(
            "{addr}: cannot resolve within {t:?}"
        ))),
    }
}

/// The controller and the learned state it continues from, checked against each other
/// before the robot is touched.
fn build_pilot(config: &Config) -> Result<(AnyPilot, Option<LearnedState>), LaunchError> {
    let d = &config.daemon;
    let pilot = AnyPilot::build(config, d.system, &d.seeds, d.seed)?;
    let resumed = match &d.state {
        Some(p) => state::load(p, d.system)?,
        None => None,
    };
    if let (Some(st), Some(path)) = (&resumed, &d.state) {
        let mut probe = pilot.clone();
        probe
            .restore(st.controller.clone())
            .map_err(|message| LaunchError::Resume {
                path: path.clone(),
                message,
            })?;
    }
    Ok((pilot, resumed))
}

/// What the ROS 2 node needs from the environment, read before the robot is touched.
#[cfg(feature = "ros2")]
type DdsSettings = crate::observe::ros2::DdsEnv;
/// Without the `ros2` feature there is nothing to read.
#[cfg(not(feature = "ros2"))]
#[derive(Debug, Clone, Default)]
struct DdsSettings;

/// `--system teleop` needs the node; `--ros2` needs the feature; the DDS environment
/// (`ROS_DOMAIN_ID`, localhost-only) must be valid. Checked before the robot is touched.
fn check_ros2(config: &Config) -> Result<DdsSettings, LaunchError> {
    if config.daemon.system == crate::config::daemon::SystemKind::Teleop && !config.ros2.enabled {
        return Err(LaunchError::Ros2(
            "--system teleop drives the robot from ROS 2 cmd_vel: it needs --ros2".to_owned(),
        ));
    }
    #[cfg(not(feature = "ros2"))]
    if config.ros2.enabled {
        return Err(LaunchError::Ros2(
            "ros2: this epuckd was built without the ros2 feature (cargo build --release \
             --features ros2)"
                .to_owned(),
        ));
    }
    #[cfg(feature = "ros2")]
    if config.ros2.enabled {
        return crate::observe::ros2::DdsEnv::from_env()
            .map_err(|e| LaunchError::Ros2(e.to_string()));
    }
    Ok(Default::default())
}

/// The telemetry file (rotating), reopened on SIGHUP when asked; `None` without
/// `--telemetry`.
fn open_telemetry(config: &Config, sighup: bool) -> Result<Option<Telemetry>, LaunchError> {
    let d = &config.daemon;
    let Some(p) = &d.telemetry else {
        return Ok(None);
    };
    let fail = |source| LaunchError::Telemetry {
        path: p.clone(),
        source,
    };
    let telemetry =
        Telemetry::open_rotating(p, Rotation::from_mb(d.telemetry_max_mb, d.telemetry_keep))
            .map_err(fail)?;
    if sighup {
        signals::reopen_on_sighup(telemetry.reopen_flag()).map_err(fail)?;
    }
    Ok(Some(telemetry))
}

/// The session's link knobs: the caller's, with the reconnect backoff of `[daemon]`.
fn link_config(config: &Config, base: &LinkConfig) -> LinkConfig {
    let d = &config.daemon;
    let mut link = base.clone();
    link.reconnect_initial_ms = d.reconnect_backoff_min_ms;
    link.reconnect_max_ms = d.reconnect_backoff_max_ms;
    // A few attempts inside the session; the loop's own backoff (which also honours
    // SIGTERM and pets the watchdog) takes over after that.
    link.reconnect_attempts = 3;
    link
}

/// Open the robot link: the virtual robot on the simulator over an in-process loopback, or
/// a serial / TCP session (retried with backoff until the robot answers or `control` says
/// stop: `None`).
#[allow(clippy::too_many_arguments)]
async fn connect_robot(
    config: &Config,
    target: &Target,
    link: &LinkConfig,
    settings: &LoopSettings,
    control: &mut mpsc::UnboundedReceiver<Control>,
    notifier: &Notifier,
    sim_wrap: Option<StreamWrap>,
    first_run: u32,
) -> Result<Option<(SessionIo, RunStarts)>, LaunchError> {
    let d = &config.daemon;
    let model = target.model;
    let io = match &target.endpoint {
        Endpoint::Sim => {
            return sim_robot(config, target, link, sim_wrap, first_run)
                .await
                .map(Some);
        }
        Endpoint::Serial(path) => {
            let open = || {
                open_session(
                    Transport::serial(path.clone()),
                    model,
                    Protocol::Sercom,
                    link,
                )
            };
            engine::connect(open, settings, control, notifier).await?
        }
        Endpoint::Tcp(addr) => {
            let open = || open_session(Transport::tcp(addr.clone()), model, Protocol::Wifi, link);
            engine::connect(open, settings, control, notifier).await?
        }
    };
    Ok(io.map(|io| (io, manual(d.out_of_view_next_run_s))))
}

/// The simulator: the world, the virtual robot on it (clamping its wheels at the model's
/// firmware limit, as `virtual-robot` and `check` do) and a session over a loopback.
async fn sim_robot(
    config: &Config,
    target: &Target,
    link: &LinkConfig,
    sim_wrap: Option<StreamWrap>,
    first_run: u32,
) -> Result<(SessionIo, RunStarts), LaunchError> {
    let d = &config.daemon;
    let world = World::load(&d.world).map_err(|e| LaunchError::World {
        name: d.world.clone(),
        message: e.to_string(),
    })?;
    let sim_cfg = epuck_sim::SimConfig {
        speed_limit: target.model.speed_limit(),
        ..config.sim
    };
    let body = SharedBody::with_speed(Sim::with_config(&world, d.seed, sim_cfg), target.speed);
    let arena = SimArena::new(body.clone(), first_run - 1);
    let robot = virtual_robot::shared(VirtualRobot::new(
        body,
        target.model,
        Protocol::Sercom,
        Options::default(),
    ));
    let connector = match sim_wrap {
        Some(wrap) => virtual_robot::loopback(robot, wrap),
        None => virtual_robot::loopback(robot, |s| s),
    };
    let session = Session::open(connector, target.model, Protocol::Sercom, link)
        .await
        .map_err(|e| LaunchError::Link(e.to_string()))?;
    Ok((
        SessionIo::new(session),
        RunStarts::Automatic(Box::new(arena)),
    ))
}

/// The start-up log: who answered, and the constants that deviate from the paper.
fn log_start(config: &Config, target: &Target, io: &SessionIo) {
    if let Some(s) = io.session() {
        let model = match s.model() {
            RobotModel::Epuck1 => "e-puck1",
            RobotModel::Epuck2 => "e-puck2",
        };
        tracing::info!(
            "robot answered on {} ({model}, {}): {}",
            target.endpoint,
            s.protocol(),
            s.firmware().unwrap_or("no firmware string")
        );
    }
    if let Some(line) = crate::paper::log_line(&crate::paper::deviations(config)) {
        tracing::info!("{line}");
    }
}

/// What the sinks are built from, besides the configuration.
struct SinkParts<'a> {
    target: &'a Target,
    header: &'a SessionHeader,
    #[cfg_attr(not(feature = "ros2"), allow(dead_code))]
    link: &'a LinkConfig,
    pilot: &'a AnyPilot,
    // The ROS 2 node's settings: only read with the `ros2` feature.
    #[cfg_attr(not(feature = "ros2"), allow(dead_code))]
    dds: DdsSettings,
}

/// Every sink of the session, in the order they receive a record: the telemetry file (its
/// session header written now), the MCAP recording / Foxglove live view, the ROS 2 node, the
/// heartbeat. The clock that stamps the records is the recording's when there is one.
async fn build_sinks(
    config: &Config,
    parts: SinkParts<'_>,
    telemetry: Option<Telemetry>,
) -> Result<(Sinks, SessionClock), LaunchError> {
    let d = &config.daemon;
    let mut sinks = Sinks::new();
    if let Some(mut t) = telemetry {
        t.session(parts.header)
            .map_err(|source| LaunchError::Telemetry {
                path: t.path().to_owned(),
                source,
            })?;
        sinks.push(Box::new(t));
    }
    let observe = ObserveOptions {
        record: d.record.clone(),
        foxglove: d.foxglove_addr()?,
        session: serde_json::to_value(parts.header).unwrap_or_default(),
        matrices: parts.pilot.matrices().is_some(),
        sim_world: (parts.target.endpoint == Endpoint::Sim).then(|| d.world.clone()),
    };
    let mut clock = SessionClock::start();
    if let Some(o) = Observer::start(observe).await? {
        clock = *o.clock();
        sinks.push(Box::new(o));
    }
    #[cfg(feature = "ros2")]
    if let Some(node) = start_ros2(config, &parts).await? {
        sinks.push(Box::new(node));
    }
    // The heartbeat is for a person watching a live robot: under --fast (virtual time, runs of
    // thousands of seconds in a blink) it would only flood the log.
    if !matches!(parts.target.pace, Pace::Fast) && d.heartbeat_s > 0.0 {
        sinks.push(Box::new(Heartbeat::new(Some(Duration::from_secs_f64(
            d.heartbeat_s,
        )))));
    }
    Ok((sinks, clock))
}

/// The ROS 2 node (`--ros2`), `None` when not asked for.
#[cfg(feature = "ros2")]
async fn start_ros2(
    config: &Config,
    parts: &SinkParts<'_>,
) -> Result<Option<crate::observe::ros2::Ros2Node>, LaunchError> {
    crate::observe::ros2::Ros2Node::start(crate::observe::ros2::Ros2Options {
        enabled: config.ros2.enabled,
        namespace: config.ros2.namespace.clone(),
        env: parts.dds.clone(),
        model: parts.target.model,
        hardware_id: parts.header.link.clone(),
        sim: parts.target.endpoint == Endpoint::Sim,
        ir_table: config.sim.ir_table,
        ir_fov_rad: config.sim.ir_aperture_rad as f32,
        camera_fov_rad: f64::from(parts.link.camera_fov_rad),
        camera_xz: [config.sim.camera_x, config.sim.camera_height],
        cmd_vel: parts.pilot.cmd_vel_slot(),
        matrices: parts.pilot.matrices().is_some(),
    })
    .await
    .map_err(|e| LaunchError::Ros2(e.to_string()))
}

/// The session header: robot, link, firmware banner, controller, digests of the seeds file
/// and of the effective configuration, start time.
fn session_header(
    config: &Config,
    endpoint: &Endpoint,
    model: RobotModel,
    firmware: Option<String>,
    first_run: u32,
) -> SessionHeader {
    let d = &config.daemon;
    let clock = SessionClock::start();
    let seeded = d.system.is_seeded();
    let seeds_digest = seeded
        .then(|| std::fs::read(&d.seeds).ok().map(|b| digest(&b)))
        .flatten();
    SessionHeader {
        schema: TELEMETRY_SCHEMA,
        epuckd: env!("CARGO_PKG_VERSION"),
        start: rfc3339(clock.start_ns()),
        start_ns: clock.start_ns(),
        robot: match model {
            RobotModel::Epuck1 => "epuck1",
            RobotModel::Epuck2 => "epuck2",
        }
        .to_owned(),
        link: match endpoint {
            Endpoint::Serial(p) => format!("serial:{}", p.display()),
            Endpoint::Tcp(a) => format!("tcp:{a}"),
            Endpoint::Sim => format!("sim:{}", d.world),
        },
        firmware,
        system: d.system.name().to_owned(),
        seeds: seeded.then(|| d.seeds.display().to_string()),
        seeds_digest,
        config_digest: digest(&serde_json::to_vec(config).unwrap_or_default()),
        seed: d.seed,
        first_run,
    }
}

fn manual(out_of_view_s: Option<f64>) -> RunStarts {
    RunStarts::Manual {
        out_of_view: out_of_view_s.map(Duration::from_secs_f64),
    }
}

async fn open_session(
    transport: Transport,
    model: RobotModel,
    protocol: Protocol,
    link: &LinkConfig,
) -> Result<SessionIo, LinkFault> {
    Session::open(transport, model, protocol, link)
        .await
        .map(SessionIo::new)
        .map_err(|e| {
            if e.is_permanent() {
                LinkFault::permanent(e.to_string())
            } else {
                LinkFault::new(e.to_string())
            }
        })
}

/// [`run`] as a task of the current runtime.
///
/// Prefer this to awaiting [`run`] inside `Runtime::block_on`: the future given to
/// `block_on` is polled outside the scheduler, so every wake-up of the loop by the
/// in-process virtual robot would go through the I/O driver (an eventfd write and an extra
/// `epoll_wait`); as a task, such wake-ups stay in the scheduler's run queue.
pub fn spawn(
    config: Config,
    mut control: mpsc::UnboundedReceiver<Control>,
    opts: LaunchOptions,
) -> tokio::task::JoinHandle<Result<Finished, LaunchError>> {
    tokio::spawn(async move { run(&config, &mut control, opts).await })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spin-to-the-grid lead is used on a running clock only: a paused (`--fast`) clock
    /// does not move while the loop spins.
    #[test]
    fn the_wake_lead_is_for_real_time_only() {
        let mut config = Config::default();
        assert!(config.daemon.precise_wake);
        let lead = |c: &Config, pace| loop_settings(c, pace, false, None).wake_lead;
        assert_eq!(
            lead(&config, Pace::Speed(1.0)),
            Some(super::super::engine::WAKE_LEAD)
        );
        assert_eq!(
            lead(&config, Pace::Speed(10.0)),
            Some(super::super::engine::WAKE_LEAD)
        );
        assert_eq!(lead(&config, Pace::Fast), None);
        config.daemon.precise_wake = false;
        assert_eq!(lead(&config, Pace::Speed(1.0)), None);
    }
}
