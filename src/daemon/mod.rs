//! The daemon: the 192 ms AIS loop on a real robot or the simulator (paper §5, §6.4).
//!
//! * its section of the configuration, `[daemon]` and the layering of the command line over the
//!   file, is [`crate::config::daemon`] (below the daemon, beside the other sections);
//! * [`engine`] — the loop itself, generic over the robot link ([`io::RobotIo`]) and the
//!   controller ([`io::Pilot`]); runs, reconnection, shutdown;
//! * [`state`] — the learned-state file (atomic save, load at start);
//! * [`signals`] — SIGTERM/SIGINT/SIGUSR1;
//! * [`notify`] — systemd READY/WATCHDOG/STATUS.

pub mod engine;
pub mod io;
pub mod launch;
pub mod notify;
pub mod pilot;
pub mod session_io;
pub mod signals;
pub mod sim_arena;
pub mod state;
pub mod teleop;

pub use crate::config::daemon::{DaemonConfig, Endpoint, Pace, SystemKind, TransportKind};
pub use crate::runs::{Outcome, RunLimits, RunSummary, Totals};
pub use engine::{
    Arena, Control, CycleTiming, Daemon, DaemonError, LoopSettings, Report, RunStarts,
};
pub use io::{LinkFault, Pilot, PilotStep, RobotIo};
