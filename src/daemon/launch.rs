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

use super::config::{Endpoint, InvalidDaemonConfig, Pace};
use super::engine::{self, Control, Daemon, DaemonError, LoopSettings, Report, RunStarts};
use super::io::LinkFault;
use super::io::Pilot;
use super::notify::Notifier;
use super::pilot::{AnyPilot, PilotError};
use super::runs::RunLimits;
use super::session_io::SessionIo;
use super::shared_body::SharedBody;
use super::signals;
use super::sim_arena::SimArena;
use super::state::{self, StateError};
use super::telemetry::{Rotation, Telemetry, last_run};
use crate::observe::{
    Heartbeat, ObserveError, ObserveOptions, Observer, SessionClock, SessionHeader,
    TELEMETRY_SCHEMA, digest, rfc3339,
};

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
    }
}

/// Build everything from `config` (its `[daemon]` section already layered with the command
/// line) and run until the runs are done or `control` says stop.
///
/// Every input is checked before the robot is touched. `--fast` needs the caller's runtime
/// to run on tokio's paused clock.
pub async fn run(
    config: &Config,
    control: &mut mpsc::UnboundedReceiver<Control>,
    opts: LaunchOptions,
) -> Result<Finished, LaunchError> {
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
    // Permanent endpoint problems are reported now, not retried (exit status 1).
    match &endpoint {
        Endpoint::Serial(path) => {
            crate::link::serial::check_device(path).map_err(LaunchError::Link)?;
        }
        Endpoint::Tcp(addr) => {
            let t = Duration::from_millis(opts.link.connect_timeout_ms);
            match tokio::time::timeout(t, tokio::net::lookup_host(addr.as_str())).await {
                Ok(Ok(mut a)) => {
                    if a.next().is_none() {
                        return Err(LaunchError::Link(format!("{addr}: no address")));
                    }
                }
                Ok(Err(e)) => {
                    return Err(LaunchError::Link(format!("{addr}: cannot resolve: {e}")));
                }
                Err(_) => {
                    return Err(LaunchError::Link(format!(
                        "{addr}: cannot resolve within {t:?}"
                    )));
                }
            }
        }
        Endpoint::Sim => {}
    }
    let pilot = AnyPilot::build(config, d.system, &d.seeds, d.seed)?;
    if d.system == super::config::SystemKind::Teleop && !config.ros2.enabled {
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
    let dds_env = if config.ros2.enabled {
        crate::observe::ros2::DdsEnv::from_env().map_err(|e| LaunchError::Ros2(e.to_string()))?
    } else {
        crate::observe::ros2::DdsEnv::default()
    };
    let resumed = match &d.state {
        Some(p) => state::load(p, d.system)?,
        None => None,
    };
    let runs_completed = resumed.as_ref().map_or(0, |s| s.runs_completed);
    // Check that the state fits the controller before the robot is touched.
    if let (Some(st), Some(path)) = (&resumed, &d.state) {
        let mut probe = pilot.clone();
        probe
            .restore(st.controller.clone())
            .map_err(|message| LaunchError::Resume {
                path: path.clone(),
                message,
            })?;
    }
    let mut telemetry = match &d.telemetry {
        Some(p) => {
            Telemetry::open_rotating(p, Rotation::from_mb(d.telemetry_max_mb, d.telemetry_keep))
                .map_err(|source| LaunchError::Telemetry {
                    path: p.clone(),
                    source,
                })?
        }
        None => Telemetry::off(),
    };
    if opts.reopen_on_sighup && telemetry.is_on() {
        signals::reopen_on_sighup(telemetry.reopen_flag()).map_err(|source| {
            LaunchError::Telemetry {
                path: telemetry.path().to_owned(),
                source,
            }
        })?;
    }
    // Run numbers continue across restarts: after the state file's, and after the last run
    // in the telemetry file (even without a state file).
    let first_run = runs_completed.max(d.telemetry.as_deref().and_then(last_run).unwrap_or(0)) + 1;
    let settings = loop_settings(config, pace, opts.record_timing, opts.wheel_origin);
    let mut link = opts.link.clone();
    link.reconnect_initial_ms = d.reconnect_backoff_min_ms;
    link.reconnect_max_ms = d.reconnect_backoff_max_ms;
    // A few attempts inside the session; the loop's own backoff (which also honours
    // SIGTERM and pets the watchdog) takes over after that.
    link.reconnect_attempts = 3;
    let notifier = opts.notifier;
    // Ready once the input is known good: waiting for a robot that is switched off is part
    // of the service's normal life (the watchdog is petted meanwhile).
    notifier.ready(&format!("connecting to {endpoint}"));

    let (io, starts) = match &endpoint {
        Endpoint::Sim => {
            let world = World::load(&d.world).map_err(|e| LaunchError::World {
                name: d.world.clone(),
                message: e.to_string(),
            })?;
            // The simulated robot clamps its wheels at the model's firmware limit, as
            // `virtual-robot` and `check` do.
            let sim_cfg = epuck_sim::SimConfig {
                speed_limit: model.speed_limit(),
                ..config.sim
            };
            let body = SharedBody::new(Sim::with_config(&world, d.seed, sim_cfg), speed);
            let arena = SimArena::new(body.clone(), first_run - 1);
            let robot = virtual_robot::shared(VirtualRobot::new(
                body,
                model,
                Protocol::Sercom,
                Options::default(),
            ));
            let connector = match opts.sim_wrap {
                Some(wrap) => virtual_robot::loopback(robot, wrap),
                None => virtual_robot::loopback(robot, |s| s),
            };
            let session = Session::open(connector, model, Protocol::Sercom, &link)
                .await
                .map_err(|e| LaunchError::Link(e.to_string()))?;
            (
                SessionIo::new(session),
                RunStarts::Automatic(Box::new(arena)),
            )
        }
        Endpoint::Serial(path) => {
            let open = || {
                open_session(
                    Transport::serial(path.clone()),
                    model,
                    Protocol::Sercom,
                    &link,
                )
            };
            let Some(io) = engine::connect(open, &settings, control, &notifier).await? else {
                return Ok(Finished {
                    report: None,
                    pilot,
                });
            };
            (io, manual(d.out_of_view_next_run_s))
        }
        Endpoint::Tcp(addr) => {
            let open = || open_session(Transport::tcp(addr.clone()), model, Protocol::Wifi, &link);
            let Some(io) = engine::connect(open, &settings, control, &notifier).await? else {
                return Ok(Finished {
                    report: None,
                    pilot,
                });
            };
            (io, manual(d.out_of_view_next_run_s))
        }
    };
    if let Some(s) = io.session() {
        let model = match s.model() {
            RobotModel::Epuck1 => "e-puck1",
            RobotModel::Epuck2 => "e-puck2",
        };
        tracing::info!(
            "robot answered on {endpoint} ({model}, {}): {}",
            s.protocol(),
            s.firmware().unwrap_or("no firmware string")
        );
    }
    let deviations = crate::paper::deviations(config);
    if !deviations.is_empty() {
        let list: Vec<String> = deviations.iter().map(ToString::to_string).collect();
        tracing::info!(
            "constants that deviate from the paper's text: {}",
            list.join("; ")
        );
    }

    let header = session_header(
        config,
        &endpoint,
        model,
        io.session().and_then(|s| s.firmware()).map(str::to_owned),
        first_run,
    );
    if let Err(source) = telemetry.session(&header) {
        return Err(LaunchError::Telemetry {
            path: telemetry.path().to_owned(),
            source,
        });
    }
    let observe = ObserveOptions {
        record: d.record.clone(),
        foxglove: d.foxglove_addr()?,
        session: serde_json::to_value(&header).unwrap_or_default(),
        matrices: pilot.matrices().is_some(),
        sim_world: (endpoint == Endpoint::Sim).then(|| d.world.clone()),
    };
    let observer = Observer::start(observe).await?;
    #[cfg(feature = "ros2")]
    let ros2 = crate::observe::ros2::Ros2Node::start(crate::observe::ros2::Ros2Options {
        enabled: config.ros2.enabled,
        namespace: config.ros2.namespace.clone(),
        env: dds_env,
        model,
        hardware_id: header.link.clone(),
        sim: endpoint == Endpoint::Sim,
        ir_table: config.sim.ir_table,
        ir_fov_rad: config.sim.ir_aperture_rad as f32,
        camera_fov_rad: f64::from(link.camera_fov_rad),
        camera_xz: [config.sim.camera_x, config.sim.camera_height],
        cmd_vel: pilot.cmd_vel_slot(),
        matrices: pilot.matrices().is_some(),
    })
    .await
    .map_err(|e| LaunchError::Ros2(e.to_string()))?;
    // The heartbeat is for a person watching a live robot: under --fast (virtual time, runs of
    // thousands of seconds in a blink) it would only flood the log.
    let heartbeat = Heartbeat::new(
        (!matches!(pace, Pace::Fast)).then(|| Duration::from_secs_f64(d.heartbeat_s)),
    );
    let daemon = Daemon::new(settings, pilot, io, starts, telemetry, notifier, opts.out)
        .with_observers(observer, heartbeat);
    #[cfg(feature = "ros2")]
    let daemon = daemon.with_ros2(ros2);
    let mut daemon = daemon;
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
