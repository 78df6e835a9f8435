//! The `[daemon]` section of `epuckd.toml` and the layering of the command line over it.
//!
//! Precedence, lowest first: built-in defaults → the config file (`--config FILE`, else
//! `/etc/epuckd/epuckd.toml`, else none: the built-in copy of `config/epuckd.toml`) → the
//! command line. Nothing is looked up in the working directory, so the binary behaves the
//! same wherever it is started. Relative paths inside a config file resolve against that file's directory
//! (so `seeds = "seeds.json"` next to the file finds it); relative paths on the command line
//! resolve against the working directory.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::frame::RobotModel;

/// Which controller drives the robot (paper §6.4: the five systems compared). Also the
/// `--system` value (`clap::ValueEnum`: the same lowercase names as in the file).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum SystemKind {
    /// Seeded, idiotypic effects (the paper's main system).
    #[default]
    Sie,
    /// Seeded, reinforcement learning only.
    Srl,
    /// Unseeded (random antibody sets), idiotypic effects.
    Uie,
    /// Unseeded, reinforcement learning only.
    Url,
    /// The hand-designed controller (§3, §6.5).
    Hdc,
    /// No controller: the robot follows the ROS 2 `cmd_vel` topic (needs `--ros2`;
    /// docs/ros2.md).
    Teleop,
}

impl SystemKind {
    /// True for the systems seeded from the LTL antibody database (need a seeds file).
    pub const fn is_seeded(self) -> bool {
        matches!(self, SystemKind::Sie | SystemKind::Srl)
    }

    /// Lower-case name as on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            SystemKind::Sie => "sie",
            SystemKind::Srl => "srl",
            SystemKind::Uie => "uie",
            SystemKind::Url => "url",
            SystemKind::Hdc => "hdc",
            SystemKind::Teleop => "teleop",
        }
    }
}

/// How the daemon reaches its robot.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TransportKind {
    /// A serial device: `/dev/rfcomm0` (Bluetooth) or a USB tty, 115200 8N1.
    Serial,
    /// e-puck2 WiFi over TCP (port 1000 by default).
    Tcp,
    /// The virtual robot on the built-in simulator over an in-memory loopback.
    Sim,
}

/// What the loop does when a 192 ms deadline is missed (tokio `MissedTickBehavior`):
/// never `Burst` — catch-up ticks would bunch commands together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MissedTick {
    /// Skip the missed ticks and stay on the original 192 ms grid.
    #[default]
    Skip,
    /// Restart the grid from the late tick.
    Delay,
}

fn yes() -> bool {
    true
}

fn default_seeds() -> PathBuf {
    PathBuf::from(crate::seeds::BUILTIN)
}
fn default_world() -> String {
    "pen".to_owned()
}
const fn default_seed() -> u64 {
    1
}
const fn default_period_ms() -> u64 {
    192
}
const fn default_max_run_time_s() -> f64 {
    4000.0
}
const fn default_max_collisions() -> u32 {
    100
}
const fn default_rho() -> f64 {
    8.0
}
const fn default_backoff_min_ms() -> u64 {
    250
}
const fn default_backoff_max_ms() -> u64 {
    8000
}
const fn default_tcp_port() -> u16 {
    1000
}
const fn default_heartbeat_s() -> f64 {
    30.0
}
const fn default_telemetry_max_mb() -> f64 {
    100.0
}
const fn default_telemetry_keep() -> u32 {
    5
}

/// The `[daemon]` section: everything the command line can set, plus the loop's knobs.
///
/// Every field has a default; unknown keys are rejected by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    /// Robot generation (`epuck1` | `epuck2`). Default: e-puck1 on serial and sim, e-puck2 on
    /// TCP.
    #[serde(default)]
    pub robot: Option<RobotModel>,
    /// Serial device path (implies `transport = "serial"`).
    #[serde(default)]
    pub port: Option<PathBuf>,
    /// e-puck2 WiFi address `HOST[:PORT]` (implies `transport = "tcp"`).
    #[serde(default)]
    pub host: Option<String>,
    /// Explicit transport; inferred from `port` / `host` when absent.
    #[serde(default)]
    pub transport: Option<TransportKind>,
    /// The LTL antibody database (§5.1) used by the seeded systems.
    #[serde(default = "default_seeds")]
    pub seeds: PathBuf,
    /// Which controller runs.
    #[serde(default)]
    pub system: SystemKind,
    /// Simulator world: a built-in name (`pen`, `world3`, ...) or a TOML file (sim only).
    #[serde(default = "default_world")]
    pub world: String,
    /// Seed of every random choice (controller, simulator placements).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// One JSON line per cycle to this file, or `-` for stdout. Off when absent.
    #[serde(default)]
    pub telemetry: Option<PathBuf>,
    /// Learned-state file: loaded at start when present, saved after each run and on exit.
    #[serde(default)]
    pub state: Option<PathBuf>,
    /// Stop after this many runs (absent: until stopped).
    #[serde(default)]
    pub runs: Option<u32>,
    /// Sim only: simulated seconds per real second (absent: 1, real time).
    #[serde(default)]
    pub speed: Option<f64>,
    /// Sim only: virtual time, as fast as possible.
    #[serde(default)]
    pub fast: bool,
    /// Control period in ms (paper: 192).
    #[serde(default = "default_period_ms")]
    pub period_ms: u64,
    /// Missed-deadline policy of the loop timer.
    #[serde(default)]
    pub missed_tick: MissedTick,
    /// Start each cycle on the 192 ms grid to within microseconds (real time only): the
    /// timer wakes up to 1 ms early, as tokio's millisecond timer allows, and the loop spins
    /// the rest (on average about 0.6 ms per cycle, 0.3 % of a core). `false`: start when
    /// the timer fires, up to 1 ms late.
    #[serde(default = "yes")]
    pub precise_wake: bool,
    /// A run fails when it lasts longer than this (§6.4: 4000 s).
    #[serde(default = "default_max_run_time_s")]
    pub max_run_time_s: f64,
    /// A run fails when it reaches this many collisions (§6.4: 100).
    #[serde(default = "default_max_collisions")]
    pub max_collisions: u32,
    /// Weight of collisions in the solution quality q = (T + ρC)/2 (eq 14: ρ = 8).
    #[serde(default = "default_rho")]
    pub rho: f64,
    /// Hardware: also start the next run once the target has been out of view this long
    /// after a success (the experimenter moved the robot). Absent: SIGUSR1 only.
    #[serde(default)]
    pub out_of_view_next_run_s: Option<f64>,
    /// First reconnect delay after a link fault, doubled per failure.
    #[serde(default = "default_backoff_min_ms")]
    pub reconnect_backoff_min_ms: u64,
    /// Longest reconnect delay.
    #[serde(default = "default_backoff_max_ms")]
    pub reconnect_backoff_max_ms: u64,
    /// TCP port when `host` has none (e-puck2 WiFi: 1000).
    #[serde(default = "default_tcp_port")]
    pub tcp_port: u16,
    /// Failed reconnect attempts (each after its backoff) before the daemon gives up with
    /// exit status 2; 0 = never give up (a robot that is switched off is waited for).
    #[serde(default)]
    pub reconnect_attempts: u32,
    /// Record every cycle to this MCAP file (Foxglove schemas; `docs/live-view.md`).
    #[serde(default)]
    pub record: Option<PathBuf>,
    /// Serve the Foxglove WebSocket live view on `IP:PORT`, or on 127.0.0.1 for a bare
    /// `PORT` (port 0: any free port, logged). Use a loopback address: the protocol has no
    /// authentication.
    #[serde(default)]
    pub foxglove: Option<String>,
    /// One INFO heartbeat line every this many seconds (0: none).
    #[serde(default = "default_heartbeat_s")]
    pub heartbeat_s: f64,
    /// Rotate the telemetry file when it exceeds this many MB (0: never).
    #[serde(default = "default_telemetry_max_mb")]
    pub telemetry_max_mb: f64,
    /// Rotated telemetry files kept (`FILE.1` newest … `FILE.N`).
    #[serde(default = "default_telemetry_keep")]
    pub telemetry_keep: u32,
}

impl Default for DaemonConfig {
    fn default() -> Self {
        DaemonConfig {
            robot: None,
            port: None,
            host: None,
            transport: None,
            seeds: default_seeds(),
            system: SystemKind::default(),
            world: default_world(),
            seed: default_seed(),
            telemetry: None,
            state: None,
            runs: None,
            speed: None,
            fast: false,
            period_ms: default_period_ms(),
            missed_tick: MissedTick::default(),
            precise_wake: true,
            max_run_time_s: default_max_run_time_s(),
            max_collisions: default_max_collisions(),
            rho: default_rho(),
            out_of_view_next_run_s: None,
            reconnect_backoff_min_ms: default_backoff_min_ms(),
            reconnect_backoff_max_ms: default_backoff_max_ms(),
            tcp_port: default_tcp_port(),
            reconnect_attempts: 0,
            record: None,
            foxglove: None,
            heartbeat_s: default_heartbeat_s(),
            telemetry_max_mb: default_telemetry_max_mb(),
            telemetry_keep: default_telemetry_keep(),
        }
    }
}

/// A `[daemon]` value that is well-formed TOML but unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("daemon.{field}: {message}")]
pub struct InvalidDaemonConfig {
    /// The offending key.
    pub field: &'static str,
    /// What is wrong with its value.
    pub message: String,
}

fn invalid(field: &'static str, message: impl Into<String>) -> InvalidDaemonConfig {
    InvalidDaemonConfig {
        field,
        message: message.into(),
    }
}

/// Where the daemon's robot is, resolved from `transport` / `port` / `host`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    /// A serial device.
    Serial(PathBuf),
    /// A TCP address `host:port`.
    Tcp(String),
    /// The built-in simulator.
    Sim,
}

/// `/dev/rfcomm0`, `tcp:192.168.1.42:1000`, `the simulator`.
impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::Serial(p) => write!(f, "{}", p.display()),
            Endpoint::Tcp(a) => write!(f, "tcp:{a}"),
            Endpoint::Sim => f.write_str("the simulator"),
        }
    }
}

/// How simulated time relates to real time (sim only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// Real time scaled by this factor (1.0 = real time).
    Speed(f64),
    /// Virtual time, as fast as possible (tokio paused clock).
    Fast,
}

impl DaemonConfig {
    /// Resolve relative paths against `base` (the config file's directory).
    pub fn resolve_paths(&mut self, base: &Path) {
        let fix = |p: &mut PathBuf| {
            if p.is_relative() && p.as_os_str() != "-" {
                *p = base.join(&*p);
            }
        };
        if self.seeds != Path::new(crate::seeds::BUILTIN) {
            fix(&mut self.seeds);
        }
        if let Some(p) = self.port.as_mut() {
            fix(p);
        }
        if let Some(p) = self.telemetry.as_mut() {
            fix(p);
        }
        if let Some(p) = self.state.as_mut() {
            fix(p);
        }
        if let Some(p) = self.record.as_mut() {
            fix(p);
        }
        if self.world.ends_with(".toml") {
            let mut w = PathBuf::from(&self.world);
            fix(&mut w);
            self.world = w.to_string_lossy().into_owned();
        }
    }

    /// The robot endpoint; exactly one of `port`, `host`, `transport = "sim"` must be given.
    pub fn endpoint(&self) -> Result<Endpoint, InvalidDaemonConfig> {
        match (&self.transport, &self.port, &self.host) {
            (Some(TransportKind::Sim), None, None) => Ok(Endpoint::Sim),
            (Some(TransportKind::Serial) | None, Some(p), None) => Ok(Endpoint::Serial(p.clone())),
            (Some(TransportKind::Tcp) | None, None, Some(h)) => {
                if h.is_empty() {
                    return Err(invalid("host", "empty host"));
                }
                let has_port = h
                    .rsplit_once(':')
                    .is_some_and(|(_, p)| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
                if has_port {
                    let (name, port) = h.rsplit_once(':').unwrap_or_default();
                    if name.is_empty() {
                        return Err(invalid(
                            "host",
                            format!("{h:?}: no host name before the port"),
                        ));
                    }
                    if !port.parse::<u16>().is_ok_and(|p| p > 0) {
                        return Err(invalid(
                            "host",
                            format!("{h:?}: port {port} is outside 1..=65535"),
                        ));
                    }
                }
                Ok(Endpoint::Tcp(if has_port {
                    h.clone()
                } else {
                    format!("{h}:{}", self.tcp_port)
                }))
            }
            (None, None, None) => Err(invalid(
                "transport",
                "no robot given: use --port PATH, --host HOST[:PORT] or --transport sim",
            )),
            (Some(TransportKind::Serial), None, _) => {
                Err(invalid("port", "transport \"serial\" needs a port"))
            }
            (Some(TransportKind::Tcp), _, None) => {
                Err(invalid("host", "transport \"tcp\" needs a host"))
            }
            _ => Err(invalid(
                "transport",
                "give only one of port, host and transport = \"sim\"",
            )),
        }
    }

    /// The robot model, defaulted per endpoint (serial and sim: e-puck1; TCP: e-puck2).
    pub fn robot_model(&self, endpoint: &Endpoint) -> RobotModel {
        self.robot.unwrap_or(match endpoint {
            Endpoint::Tcp(_) => RobotModel::Epuck2,
            _ => RobotModel::Epuck1,
        })
    }

    /// The sim pace from `speed` / `fast`.
    pub fn pace(&self) -> Result<Pace, InvalidDaemonConfig> {
        match (self.fast, self.speed) {
            (true, Some(_)) => Err(invalid("speed", "give either speed or fast, not both")),
            (true, None) => Ok(Pace::Fast),
            (false, None) => Ok(Pace::Speed(1.0)),
            (false, Some(x)) if x.is_finite() && x > 0.0 && x <= 1000.0 => Ok(Pace::Speed(x)),
            (false, Some(x)) => Err(invalid(
                "speed",
                format!("{x} is not a speed factor in (0, 1000]"),
            )),
        }
    }

    /// The live-view address: `IP:PORT`, `localhost:PORT` or a bare `PORT` (loopback).
    pub fn foxglove_addr(&self) -> Result<Option<std::net::SocketAddr>, InvalidDaemonConfig> {
        let Some(a) = &self.foxglove else {
            return Ok(None);
        };
        let a = a.trim();
        if let Ok(addr) = a.parse() {
            return Ok(Some(addr));
        }
        // A bare port binds the loopback address.
        if let Ok(port) = a.trim_start_matches(':').parse::<u16>() {
            return Ok(Some(std::net::SocketAddr::from(([127, 0, 0, 1], port))));
        }
        match a.rsplit_once(':') {
            Some(("localhost", port)) => port
                .parse::<u16>()
                .map(|p| Some(std::net::SocketAddr::from(([127, 0, 0, 1], p))))
                .map_err(|_| invalid("foxglove", format!("{a:?}: bad port"))),
            _ => Err(invalid(
                "foxglove",
                format!("{a:?} is not IP:PORT (e.g. 127.0.0.1:8765)"),
            )),
        }
    }

    /// The control period.
    pub fn period(&self) -> Duration {
        Duration::from_millis(self.period_ms)
    }

    /// Check every value; the first problem names its field.
    pub fn validate(&self) -> Result<(), InvalidDaemonConfig> {
        let endpoint = self.endpoint()?;
        if endpoint != Endpoint::Sim && (self.fast || self.speed.is_some()) {
            return Err(invalid(
                if self.fast { "fast" } else { "speed" },
                "only the sim transport can change the pace of time",
            ));
        }
        self.pace()?;
        if let (Endpoint::Tcp(_), Some(RobotModel::Epuck1)) = (&endpoint, self.robot) {
            return Err(invalid(
                "robot",
                "the e-puck1 has no WiFi: --host needs --robot epuck2 (an e-puck1 is reached \
                 over Bluetooth with --port /dev/rfcommN)",
            ));
        }
        if self.tcp_port == 0 {
            return Err(invalid("tcp_port", "0 is outside 1..=65535"));
        }
        self.validate_values()
    }

    /// The numeric knobs: the loop period, the run caps, ρ, the heartbeat, the telemetry
    /// size, the reconnect backoff, and the live view's address.
    fn validate_values(&self) -> Result<(), InvalidDaemonConfig> {
        if !(10..=10_000).contains(&self.period_ms) {
            return Err(invalid(
                "period_ms",
                format!("{} is outside 10..=10000", self.period_ms),
            ));
        }
        if !(self.max_run_time_s.is_finite() && self.max_run_time_s > 0.0) {
            return Err(invalid(
                "max_run_time_s",
                format!(
                    "{} is outside its allowed interval (0, ∞) s",
                    self.max_run_time_s
                ),
            ));
        }
        if self.max_collisions == 0 {
            return Err(invalid(
                "max_collisions",
                "0 is outside its allowed interval 1..=4294967295",
            ));
        }
        if !(self.rho.is_finite() && self.rho >= 0.0) {
            return Err(invalid(
                "rho",
                format!("{} is outside its allowed interval [0, ∞)", self.rho),
            ));
        }
        if self.runs == Some(0) {
            return Err(invalid(
                "runs",
                "0 is outside its allowed interval 1..=4294967295",
            ));
        }
        if let Some(s) = self.out_of_view_next_run_s
            && !(s.is_finite() && s > 0.0)
        {
            return Err(invalid(
                "out_of_view_next_run_s",
                format!("{s} is outside its allowed interval (0, ∞) s"),
            ));
        }
        self.foxglove_addr()?;
        if !(self.heartbeat_s.is_finite() && self.heartbeat_s >= 0.0) {
            return Err(invalid(
                "heartbeat_s",
                format!("{} is not a time ≥ 0", self.heartbeat_s),
            ));
        }
        if !(self.telemetry_max_mb.is_finite() && self.telemetry_max_mb >= 0.0) {
            return Err(invalid(
                "telemetry_max_mb",
                format!("{} is not a size ≥ 0", self.telemetry_max_mb),
            ));
        }
        if self.reconnect_backoff_min_ms == 0
            || self.reconnect_backoff_max_ms < self.reconnect_backoff_min_ms
        {
            return Err(invalid(
                "reconnect_backoff_max_ms",
                format!(
                    "need 0 < reconnect_backoff_min_ms ({}) <= reconnect_backoff_max_ms ({})",
                    self.reconnect_backoff_min_ms, self.reconnect_backoff_max_ms
                ),
            ));
        }
        Ok(())
    }
}

/// The system-wide config file, read when `--config` is not given.
pub const SYSTEM_CONFIG: &str = "/etc/epuckd/epuckd.toml";

/// Where to look for the config file when `--config` is not given: [`SYSTEM_CONFIG`].
/// `None`: the built-in configuration (the shipped `config/epuckd.toml`, embedded).
pub fn default_config_path() -> Option<PathBuf> {
    Some(PathBuf::from(SYSTEM_CONFIG)).filter(|p| p.is_file())
}

const fn default_cmd_vel_timeout_s() -> f64 {
    0.5
}
fn default_namespace() -> String {
    "/".to_owned()
}

/// The `[ros2]` section: the ROS 2 node (`--ros2`, docs/ros2.md). Off unless asked: no DDS
/// traffic at all then. The DDS domain comes from `ROS_DOMAIN_ID`, localhost-only from
/// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (or the older `ROS_LOCALHOST_ONLY=1`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Config {
    /// Start the node (`--ros2`). Needs a binary built with the `ros2` feature.
    pub enabled: bool,
    /// The node's namespace (`--ros-namespace`), absolute: `/` or `/robot1`.
    pub namespace: String,
    /// `--system teleop`: stop the robot when no `cmd_vel` arrived for this long (s).
    pub cmd_vel_timeout_s: f64,
}

impl Default for Ros2Config {
    fn default() -> Self {
        Ros2Config {
            enabled: false,
            namespace: default_namespace(),
            cmd_vel_timeout_s: default_cmd_vel_timeout_s(),
        }
    }
}

impl Ros2Config {
    /// One line naming the key when a value is unusable.
    pub fn validate(&self) -> Result<(), String> {
        check_namespace(&self.namespace).map_err(|m| format!("ros2.namespace: {m}"))?;
        if !(self.cmd_vel_timeout_s.is_finite()
            && self.cmd_vel_timeout_s > 0.0
            && self.cmd_vel_timeout_s <= 60.0)
        {
            return Err(format!(
                "ros2.cmd_vel_timeout_s = {} is outside its allowed interval (0, 60] s",
                self.cmd_vel_timeout_s
            ));
        }
        Ok(())
    }
}

/// A ROS 2 namespace: `/`, or `/` followed by `/`-separated tokens of ASCII letters, digits
/// and `_`, each not starting with a digit, no `__`, no empty token, no trailing `/`.
pub fn check_namespace(ns: &str) -> Result<(), String> {
    let Some(rest) = ns.strip_prefix('/') else {
        return Err(format!("{ns:?} must start with '/'"));
    };
    if rest.is_empty() {
        return Ok(());
    }
    for tok in rest.split('/') {
        let ok = tok
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && tok.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !tok.contains("__");
        if !ok {
            return Err(format!(
                "{ns:?}: each part must be letters, digits and '_' (not \"__\"), not start \
                 with a digit, and not be empty"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<DaemonConfig, toml::de::Error> {
        toml::from_str(s)
    }

    #[test]
    fn defaults_are_the_paper_values() {
        let c = parse("").unwrap();
        assert_eq!(c, DaemonConfig::default());
        assert_eq!(c.period(), Duration::from_millis(192));
        assert_eq!(c.max_run_time_s, 4000.0);
        assert_eq!(c.max_collisions, 100);
        assert_eq!(c.rho, 8.0);
    }

    #[test]
    fn unknown_key_and_wrong_type_are_named_with_file_line_and_key() {
        let e = crate::config::Config::from_toml_str(
            "[daemon]\nperiod_ms = 192\nperiodms = 5\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("config x.toml:3:1: daemon.periodms: "), "{e}");
        assert!(e.contains("unknown field") && !e.contains('\n'), "{e}");
        let e = crate::config::Config::from_toml_str("[daemon]\nperiod_ms = \"fast\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("config x.toml:2:13: daemon.period_ms: "),
            "{e}"
        );
    }

    #[test]
    fn ros2_section_checks_namespace_and_timeout() {
        assert!(Ros2Config::default().validate().is_ok());
        for ok in ["/", "/epuck1", "/lab_2/robot_a"] {
            assert!(check_namespace(ok).is_ok(), "{ok}");
        }
        for bad in ["", "epuck1", "/a//b", "/a/", "/1a", "/a-b", "/a__b"] {
            assert!(check_namespace(bad).is_err(), "{bad}");
        }
        let c = Ros2Config {
            cmd_vel_timeout_s: f64::NAN,
            ..Ros2Config::default()
        };
        assert!(c.validate().unwrap_err().contains("ros2.cmd_vel_timeout_s"));
    }

    #[test]
    fn endpoint_resolution() {
        let mut c = DaemonConfig::default();
        assert_eq!(c.endpoint().unwrap_err().field, "transport");
        c.transport = Some(TransportKind::Sim);
        assert_eq!(c.endpoint().unwrap(), Endpoint::Sim);
        assert_eq!(c.robot_model(&Endpoint::Sim), RobotModel::Epuck1);
        c.transport = None;
        c.host = Some("10.0.0.2".into());
        let e = c.endpoint().unwrap();
        assert_eq!(e, Endpoint::Tcp("10.0.0.2:1000".into()));
        assert_eq!(c.robot_model(&e), RobotModel::Epuck2);
        c.host = Some("10.0.0.2:2000".into());
        assert_eq!(c.endpoint().unwrap(), Endpoint::Tcp("10.0.0.2:2000".into()));
        c.port = Some("/dev/rfcomm0".into());
        assert_eq!(c.endpoint().unwrap_err().field, "transport");
        c.host = None;
        assert_eq!(
            c.endpoint().unwrap(),
            Endpoint::Serial("/dev/rfcomm0".into())
        );
    }

    #[test]
    fn validation_names_the_field() {
        let mut c = DaemonConfig {
            transport: Some(TransportKind::Sim),
            ..DaemonConfig::default()
        };
        c.validate().unwrap();
        c.speed = Some(0.0);
        assert_eq!(c.validate().unwrap_err().field, "speed");
        c.speed = Some(10.0);
        c.validate().unwrap();
        assert_eq!(c.pace().unwrap(), Pace::Speed(10.0));
        c.fast = true;
        assert_eq!(c.validate().unwrap_err().field, "speed");
        c.speed = None;
        assert_eq!(c.pace().unwrap(), Pace::Fast);
        c.period_ms = 1;
        assert_eq!(c.validate().unwrap_err().field, "period_ms");
        let c = DaemonConfig {
            port: Some("/dev/ttyUSB0".into()),
            fast: true,
            ..DaemonConfig::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "fast");
    }

    #[test]
    fn foxglove_address_forms() {
        let with = |a: &str| DaemonConfig {
            foxglove: Some(a.to_owned()),
            ..DaemonConfig::default()
        };
        assert_eq!(
            with("127.0.0.1:0").foxglove_addr().unwrap(),
            Some("127.0.0.1:0".parse().unwrap())
        );
        assert_eq!(
            with("localhost:8765").foxglove_addr().unwrap(),
            Some("127.0.0.1:8765".parse().unwrap())
        );
        assert_eq!(
            with("[::1]:8765").foxglove_addr().unwrap(),
            Some("[::1]:8765".parse().unwrap())
        );
        assert_eq!(
            with("8765").foxglove_addr().unwrap(),
            Some("127.0.0.1:8765".parse().unwrap()),
            "a bare port binds loopback"
        );
        for bad in ["localhost", "host:1", "127.0.0.1:99999", "99999"] {
            let e = with(bad).foxglove_addr().unwrap_err();
            assert_eq!(e.field, "foxglove", "{bad}");
        }
        assert_eq!(DaemonConfig::default().foxglove_addr().unwrap(), None);
        let hb = DaemonConfig {
            heartbeat_s: -1.0,
            transport: Some(TransportKind::Sim),
            ..DaemonConfig::default()
        };
        assert_eq!(hb.validate().unwrap_err().field, "heartbeat_s");
    }

    #[test]
    fn paths_resolve_against_the_config_dir() {
        let mut c = DaemonConfig::default();
        c.resolve_paths(Path::new("/etc/epuckd"));
        assert_eq!(c.seeds, PathBuf::from(crate::seeds::BUILTIN));
        let mut c = DaemonConfig {
            seeds: "seeds.json".into(),
            telemetry: Some("-".into()),
            state: Some("/var/lib/epuckd/state.json".into()),
            ..DaemonConfig::default()
        };
        c.resolve_paths(Path::new("/etc/epuckd"));
        assert_eq!(c.seeds, PathBuf::from("/etc/epuckd/seeds.json"));
        assert_eq!(c.telemetry, Some(PathBuf::from("-")));
        assert_eq!(c.state, Some(PathBuf::from("/var/lib/epuckd/state.json")));
        assert_eq!(c.world, "pen");
    }
}
