//! `epuckd virtual-robot`: a simulated e-puck that any software can talk to, over a
//! pseudo-terminal (advanced sercom / asercom2) or TCP (e-puck2 WiFi).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use epuck_sim::{Body, Sim, SimConfig, World};

use epuckd::frame::RobotModel;
use epuckd::link::Impairment;
use epuckd::proto::Protocol;
use epuckd::virtual_robot::{Options, PlainBody, VirtualRobot, listen};

/// Arguments of `epuckd virtual-robot`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Robot generation: epuck1 (advanced sercom) or epuck2 (asercom2 on a pty, WiFi on TCP).
    #[arg(long, value_parser = parse_model, default_value = "epuck1")]
    pub robot: RobotModel,
    /// Where to listen: `pty:PATH` (a pseudo-terminal linked at PATH) or `tcp:ADDR`
    /// (e.g. tcp:127.0.0.1:10000; ports below 1024 need root).
    #[arg(long)]
    pub listen: String,
    /// Protocol override: sercom or wifi (default: sercom on a pty, wifi on TCP).
    #[arg(long, value_parser = parse_protocol)]
    pub protocol: Option<Protocol>,
    /// Link model: `bt` throttles to 11,520 B/s with Bluetooth-like latency (15 ± 10 ms).
    #[arg(long)]
    pub link: Option<String>,
    /// Extra one-way latency per chunk, milliseconds.
    #[arg(long, default_value_t = 0)]
    pub delay_ms: u64,
    /// Probability that a byte is dropped (each direction).
    #[arg(long, default_value_t = 0.0)]
    pub drop_rate: f64,
    /// Probability that a byte is corrupted (each direction).
    #[arg(long, default_value_t = 0.0)]
    pub corrupt_rate: f64,
    /// Disconnect every this many seconds (pty: the pty is replaced; TCP: the socket closed).
    #[arg(long)]
    pub disconnect_every: Option<f64>,
    /// Simulated world: a built-in name (world1..world4, pen), a .toml path, or `plain`
    /// (a simple empty arena with a red post, no simulator).
    #[arg(long, default_value = "pen")]
    pub world: String,
    /// Seed of the world (placement, wanderers, IR noise) and of the fault injection.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fault: a camera that only gives greyscale, whatever the PC asks for (serial only).
    #[arg(long)]
    pub grey_camera: bool,
    /// The simulator's physics backend (docs/physics.md).
    #[arg(long, default_value = "kinematic", value_name = "kinematic|rapier")]
    pub physics: epuck_sim::Physics,
    /// TCP: drop a client that sends nothing for this many seconds (0 = never), so that a
    /// vanished client does not hold the robot forever.
    #[arg(long, value_name = "SECONDS", default_value_t = 300.0)]
    pub idle_timeout_s: f64,
}

fn parse_model(s: &str) -> Result<RobotModel, String> {
    match s {
        "epuck1" => Ok(RobotModel::Epuck1),
        "epuck2" => Ok(RobotModel::Epuck2),
        other => Err(format!(
            "unknown robot {other:?}: expected epuck1 or epuck2"
        )),
    }
}

fn parse_protocol(s: &str) -> Result<Protocol, String> {
    match s {
        "sercom" => Ok(Protocol::Sercom),
        "wifi" => Ok(Protocol::Wifi),
        other => Err(format!(
            "unknown protocol {other:?}: expected sercom or wifi"
        )),
    }
}

enum Listen {
    Pty(PathBuf),
    Tcp(String),
}

fn impairment(a: &Args) -> anyhow::Result<Impairment> {
    let mut imp = match a.link.as_deref() {
        None => Impairment::default(),
        Some("bt") => Impairment::bluetooth(),
        Some(other) => bail!("--link {other:?}: expected bt"),
    };
    for (name, p) in [
        ("--drop-rate", a.drop_rate),
        ("--corrupt-rate", a.corrupt_rate),
    ] {
        if !(0.0..=1.0).contains(&p) {
            bail!("{name} {p}: must be a probability in 0..=1");
        }
    }
    imp.latency += Duration::from_millis(a.delay_ms);
    imp.drop_rate = a.drop_rate;
    imp.corrupt_rate = a.corrupt_rate;
    if let Some(s) = a.disconnect_every {
        if !(s.is_finite() && s > 0.0) {
            bail!("--disconnect-every {s}: must be a positive number of seconds");
        }
        imp.disconnect_every = Some(Duration::from_secs_f64(s));
    }
    imp.seed = a.seed;
    Ok(imp)
}

/// Entry point.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let listen = if let Some(p) = args.listen.strip_prefix("pty:") {
        Listen::Pty(PathBuf::from(p))
    } else if let Some(a) = args.listen.strip_prefix("tcp:") {
        Listen::Tcp(a.to_string())
    } else {
        bail!("--listen {:?}: expected pty:PATH or tcp:ADDR", args.listen);
    };
    let protocol = args.protocol.unwrap_or(match listen {
        Listen::Pty(_) => Protocol::Sercom,
        Listen::Tcp(_) => Protocol::Wifi,
    });
    if protocol == Protocol::Wifi && args.robot != RobotModel::Epuck2 {
        bail!("--robot epuck1 does not speak the WiFi protocol: use --robot epuck2");
    }
    let imp = impairment(&args)?;
    if !(args.idle_timeout_s.is_finite() && args.idle_timeout_s >= 0.0) {
        bail!(
            "--idle-timeout-s {}: must be a number of seconds >= 0",
            args.idle_timeout_s
        );
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the tokio runtime")?;
    if args.world == "plain" {
        rt.block_on(run(PlainBody::new(), &args, protocol, listen, imp))
    } else {
        let world = World::load(&args.world).with_context(|| format!("--world {}", args.world))?;
        let cfg = SimConfig {
            speed_limit: args.robot.speed_limit(),
            record_trajectory: false,
            physics: args.physics,
            ..SimConfig::default()
        };
        let sim = Sim::with_config(&world, args.seed, cfg);
        rt.block_on(run(sim, &args, protocol, listen, imp))
    }
}

/// One status line on stdout; a closed stdout (e.g. `| head -1`) is not an error.
fn say(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}").and_then(|()| out.flush());
}

async fn run<B: Body + Send>(
    body: B,
    args: &Args,
    protocol: Protocol,
    listen: Listen,
    imp: Impairment,
) -> anyhow::Result<ExitCode> {
    let options = Options {
        grey_camera_only: args.grey_camera,
        idle_timeout: match listen {
            Listen::Tcp(_) if args.idle_timeout_s > 0.0 => {
                Some(Duration::from_secs_f64(args.idle_timeout_s))
            }
            _ => None,
        },
        ..Options::default()
    };
    let mut robot = VirtualRobot::new(body, args.robot, protocol, options);
    let name = format!("{:?} ({protocol}, world {})", args.robot, args.world).to_lowercase();
    let served = async {
        match &listen {
            Listen::Pty(path) => listen::serve_pty(&mut robot, path, &imp, |pty| {
                say(&format!(
                    "virtual {name} on pty:{} -> {}",
                    pty.path.display(),
                    pty.device
                ));
            })
            .await
            .with_context(|| format!("pty {}", path.display())),
            Listen::Tcp(addr) => {
                let l = tokio::net::TcpListener::bind(addr.as_str())
                    .await
                    .with_context(|| format!("cannot listen on tcp:{addr}"))?;
                say(&format!("virtual {name} on tcp:{}", l.local_addr()?));
                listen::serve_tcp(&mut robot, l, &imp, |peer| say(&format!("client {peer}")))
                    .await
                    .with_context(|| format!("tcp:{addr}"))
            }
        }
    };
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .context("cannot watch SIGTERM")?;
    let r = tokio::select! {
        r = served => r,
        _ = tokio::signal::ctrl_c() => Ok(()),
        _ = term.recv() => Ok(()),
    };
    // The pty guard (dropped with `served`) removed its link, and only if it was still ours.
    r.map(|()| ExitCode::SUCCESS)
}
