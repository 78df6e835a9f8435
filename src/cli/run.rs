//! The default command: the daemon.
//!
//! `epuckd [--config FILE] [--robot epuck1|epuck2] [--port PATH | --host HOST[:PORT] |
//! --transport sim] [--seeds FILE] [--system sie|srl|uie|url|hdc|teleop] [--world NAME|FILE]
//! [--seed N] [--telemetry FILE|-] [--state FILE] [--runs N] [--fast | --speed X]
//! [--ros2 [--ros-namespace NS]]`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use std::io::Write;

use anyhow::{Context, anyhow};
use clap::ValueEnum;
use tokio::sync::mpsc;

use epuckd::config::Config;
use epuckd::config::daemon::{self as dconf, Pace, SystemKind, TransportKind};
use epuckd::daemon::launch::{self, LaunchOptions};
use epuckd::daemon::notify::Notifier;
use epuckd::daemon::signals;
use epuckd::frame::RobotModel;

/// Robot generation on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RobotArg {
    /// e-puck1 (advanced sercom over Bluetooth / serial).
    Epuck1,
    /// e-puck2 (asercom2 over Bluetooth / USB, or WiFi with --host).
    Epuck2,
}

/// Transport on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TransportArg {
    /// A serial device (needs --port).
    Serial,
    /// e-puck2 WiFi (needs --host).
    Tcp,
    /// The virtual robot in the built-in simulator, over an in-memory loopback.
    Sim,
}

/// System on the command line (paper §6.4).
/// The config file and the robot to talk to: the flags the daemon and `epuckd check` share
/// (resolved the same way by [`resolve`]).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TargetArgs {
    /// Config file (default: /etc/epuckd/epuckd.toml if it exists, else the built-in copy of
    /// the shipped config/epuckd.toml). The command line overrides it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Robot generation (default: epuck1 on serial and sim, epuck2 on --host).
    #[arg(long, value_enum)]
    pub robot: Option<RobotArg>,
    /// Serial device of the robot, e.g. /dev/rfcomm0.
    #[arg(long, value_name = "PATH", conflicts_with_all = ["host", "transport"])]
    pub port: Option<PathBuf>,
    /// e-puck2 WiFi address (port 1000 by default).
    #[arg(long, value_name = "HOST[:PORT]", conflicts_with = "transport")]
    pub host: Option<String>,
    /// `sim`: the virtual robot on the built-in simulator.
    #[arg(long, value_enum)]
    pub transport: Option<TransportArg>,
}

/// Run the 192 ms idiotypic AIS loop on a robot or on the built-in simulator.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct Args {
    /// The config file and the robot: shared with `epuckd check`.
    #[command(flatten)]
    pub target: TargetArgs,
    /// LTL antibody database (default `builtin`: the shipped config/seeds.json, built in).
    #[arg(long, value_name = "FILE")]
    pub seeds: Option<PathBuf>,
    /// Controller: seeded/unseeded × idiotypic/RL-only, or the hand-designed one.
    #[arg(long, value_enum)]
    pub system: Option<SystemKind>,
    /// Simulator world: a built-in name (pen, world3, ...) or a world TOML file.
    #[arg(long, value_name = "NAME|FILE")]
    pub world: Option<String>,
    /// Seed of every random choice.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// One JSON line per control cycle to FILE (appended), or `-` for stdout.
    #[arg(long, value_name = "FILE|-")]
    pub telemetry: Option<PathBuf>,
    /// Learned-state file: loaded at start, saved after each run and on exit.
    #[arg(long, value_name = "FILE")]
    pub state: Option<PathBuf>,
    /// Stop after N runs (default: until stopped).
    #[arg(long, value_name = "N")]
    pub runs: Option<u32>,
    /// Sim only: virtual time, as fast as possible.
    #[arg(long, conflicts_with = "speed")]
    pub fast: bool,
    /// Sim only: X simulated seconds per real second.
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Sim only: the physics backend (overrides `[sim] physics`; docs/physics.md).
    #[arg(long, value_name = "kinematic|rapier")]
    pub physics: Option<epuck_sim::Physics>,
    /// Record every control cycle to FILE.mcap (open it in Foxglove; docs/live-view.md).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Serve the Foxglove live view (WebSocket) on IP:PORT, e.g. 127.0.0.1:8765, or on
    /// 127.0.0.1 for a bare PORT (0: any free port, logged). Subscribe only; keep it on
    /// loopback (no authentication).
    #[arg(long, value_name = "[IP:]PORT")]
    pub foxglove: Option<String>,
    /// Start the ROS 2 node (topics ps0..7, image_raw, odom, tf, ais/*, ...; docs/ros2.md).
    /// The DDS domain is ROS_DOMAIN_ID; ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keeps it on
    /// this machine.
    #[arg(long)]
    pub ros2: bool,
    /// The ROS 2 node's namespace, e.g. /epuck1 (default /).
    #[arg(long, value_name = "NS")]
    pub ros_namespace: Option<String>,
}

/// A fully resolved daemon configuration and where it came from.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// The config file read, if any.
    pub file: Option<PathBuf>,
    /// Every knob; `config.daemon` has the command line applied.
    pub config: Config,
}

/// Read, parse and validate the config file; relative `[daemon]` paths are made relative
/// to the file's directory.
fn read_config_file(path: &Path) -> anyhow::Result<Config> {
    let mut cfg = Config::load(path)?;
    let base = match path.parent() {
        Some(b) if !b.as_os_str().is_empty() => b,
        _ => Path::new("."),
    };
    cfg.daemon.resolve_paths(base);
    Ok(cfg)
}

/// The command-line flag that sets a `[daemon]` field, when it was given.
fn cli_flag(args: &Args, field: &str) -> Option<&'static str> {
    let given = match field {
        "robot" => args.target.robot.is_some(),
        "port" => args.target.port.is_some(),
        "host" => args.target.host.is_some(),
        "transport" => args.target.transport.is_some(),
        "seeds" => args.seeds.is_some(),
        "system" => args.system.is_some(),
        "world" => args.world.is_some(),
        "seed" => args.seed.is_some(),
        "telemetry" => args.telemetry.is_some(),
        "state" => args.state.is_some(),
        "runs" => args.runs.is_some(),
        "fast" => args.fast,
        "speed" => args.speed.is_some(),
        "record" => args.record.is_some(),
        "foxglove" => args.foxglove.is_some(),
        _ => false,
    };
    let flag = match field {
        "robot" => "--robot",
        "port" => "--port",
        "host" => "--host",
        "transport" => "--transport",
        "seeds" => "--seeds",
        "system" => "--system",
        "world" => "--world",
        "seed" => "--seed",
        "telemetry" => "--telemetry",
        "state" => "--state",
        "runs" => "--runs",
        "fast" => "--fast",
        "speed" => "--speed",
        "record" => "--record",
        "foxglove" => "--foxglove",
        _ => return None,
    };
    given.then_some(flag)
}

/// Layer: defaults → config file → command line; then validate.
pub fn resolve(args: &Args) -> anyhow::Result<Resolved> {
    let file = match &args.target.config {
        Some(p) => Some(p.clone()),
        None => dconf::default_config_path(),
    };
    let mut cfg = match &file {
        Some(p) => read_config_file(p)?,
        None => Config::builtin()?,
    };
    if let Some(p) = args.physics {
        cfg.sim.physics = p;
    }
    let d = &mut cfg.daemon;
    if let Some(r) = args.target.robot {
        d.robot = Some(match r {
            RobotArg::Epuck1 => RobotModel::Epuck1,
            RobotArg::Epuck2 => RobotModel::Epuck2,
        });
    }
    // The command line's endpoint replaces the file's.
    if args.target.port.is_some() || args.target.host.is_some() || args.target.transport.is_some() {
        d.port = args.target.port.clone();
        d.host = args.target.host.clone();
        d.transport = args.target.transport.map(|t| match t {
            TransportArg::Serial => TransportKind::Serial,
            TransportArg::Tcp => TransportKind::Tcp,
            TransportArg::Sim => TransportKind::Sim,
        });
    }
    if let Some(s) = &args.seeds {
        d.seeds = s.clone();
    }
    if let Some(s) = args.system {
        d.system = s;
    }
    if let Some(w) = &args.world {
        d.world = w.clone();
    }
    if let Some(s) = args.seed {
        d.seed = s;
    }
    if let Some(t) = &args.telemetry {
        d.telemetry = Some(t.clone());
    }
    if let Some(s) = &args.state {
        d.state = Some(s.clone());
    }
    if let Some(n) = args.runs {
        d.runs = Some(n);
    }
    if let Some(r) = &args.record {
        d.record = Some(r.clone());
    }
    if let Some(f) = &args.foxglove {
        d.foxglove = Some(f.clone());
    }
    if args.fast {
        d.fast = true;
        d.speed = None;
    }
    if let Some(x) = args.speed {
        d.speed = Some(x);
        d.fast = false;
    }
    if args.ros2 {
        cfg.ros2.enabled = true;
    }
    if let Some(ns) = &args.ros_namespace {
        cfg.ros2.namespace = ns.clone();
        dconf::check_namespace(ns).map_err(|m| anyhow!("--ros-namespace: {m}"))?;
    }
    let d = &mut cfg.daemon;
    if let Err(e) = d.validate() {
        let origin = match (cli_flag(args, e.field), &file) {
            (Some(flag), _) => format!("{flag}: {}", e.message),
            (None, Some(f)) => format!("{}: {e}", f.display()),
            (None, None) => e.to_string(),
        };
        return Err(anyhow!(origin));
    }
    Ok(Resolved { file, config: cfg })
}

/// Entry point of the default command.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let resolved = resolve(&args)?;
    super::logging::init();
    let pace = resolved.config.daemon.pace().map_err(|e| anyhow!(e))?;
    let mut rt = tokio::runtime::Builder::new_current_thread();
    rt.enable_all();
    if pace == Pace::Fast {
        rt.start_paused(true);
    }
    let rt = rt.build().context("starting the tokio runtime")?;
    // The timer driver started just now: the loop puts its ticks on the driver's 64 ms
    // wheel boundaries from here (one wake-up per cycle instead of two).
    let origin = (pace != Pace::Fast).then(tokio::time::Instant::now);
    rt.block_on(epuckd_run(resolved, origin))
}

async fn epuckd_run(
    resolved: Resolved,
    wheel_origin: Option<tokio::time::Instant>,
) -> anyhow::Result<ExitCode> {
    let Resolved { file, config } = resolved;
    if let Some(f) = &file {
        tracing::debug!("config {}", f.display());
    }
    let (tx, rx) = mpsc::unbounded_channel();
    signals::forward_signals(tx).context("installing signal handlers")?;
    // Summaries go to stdout, unless the telemetry does.
    let out: Box<dyn Write + Send> = if config.daemon.telemetry.as_deref() == Some(Path::new("-")) {
        Box::new(std::io::stderr())
    } else {
        Box::new(std::io::stdout())
    };
    let opts = LaunchOptions {
        notifier: Notifier::from_env(),
        out,
        wheel_origin,
        reopen_on_sighup: true,
        ..LaunchOptions::default()
    };
    // Library errors carry their cause in one line already: print them as they are, and
    // exit with the status that says what kind of failure it was (docs/safety.md).
    match launch::spawn(config, rx, opts)
        .await
        .context("the daemon task")?
    {
        Ok(_) => Ok(ExitCode::SUCCESS),
        Err(e) => {
            eprintln!("epuckd: error: {e}");
            Ok(ExitCode::from(e.exit_code()))
        }
    }
}
