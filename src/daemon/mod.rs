//! The daemon: the 192 ms AIS loop on a real robot or the simulator (paper §5, §6.4).
//!
//! * [`config`] — the `[daemon]` section and the layering of the command line over the file;
//! * [`engine`] — the loop itself, generic over the robot link ([`io::RobotIo`]) and the
//!   controller ([`io::Pilot`]); runs, reconnection, shutdown;
//! * [`state`] — the learned-state file (atomic save, load at start);
//! * [`signals`] — SIGTERM/SIGINT/SIGUSR1;
//! * [`notify`] — systemd READY/WATCHDOG/STATUS.

pub mod config;
pub mod engine;
pub mod io;
pub mod launch;
pub mod notify;
pub mod pilot;
pub mod session_io;
pub mod shared_body;
pub mod signals;
pub mod sim_arena;
pub mod state;
pub mod teleop;

pub use crate::runs::{Outcome, RunLimits, RunSummary, Totals};
pub use config::{DaemonConfig, Endpoint, Pace, SystemKind, TransportKind};
pub use engine::{
    Arena, Control, CycleTiming, Daemon, DaemonError, LoopSettings, Report, RunStarts,
};
pub use io::{LinkFault, Pilot, PilotStep, RobotIo};
