//! Watching a run: what one control cycle looked like, fed from one place in the loop to the
//! telemetry file, the MCAP recording, the Foxglove live view and the heartbeat log line.
//!
//! * [`CycleRecord`] — everything the loop knows about one cycle (sensors, the AIS's choice,
//!   the matrices, the wheel command, the exchange timings, the simulator's ground truth);
//! * [`foxglove`] — [`Observer`]: MCAP recording (`--record FILE.mcap`) and the Foxglove
//!   WebSocket live view (`--foxglove ADDR`), the same channels on both;
//! * [`scene`] — the simulator's world, robot and wanderers as Foxglove scene entities;
//! * [`heartbeat`] — one INFO line every N seconds, for `journalctl -f`;
//! * `ros2` (feature `ros2`) — `Ros2Node`: the ROS 2 node (`--ros2`, docs/ros2.md).
//!
//! Nothing here feeds back into the controller: observers only read.

pub mod foxglove;
pub mod heartbeat;
#[cfg(feature = "ros2")]
pub mod ros2;
pub mod scene;
pub mod session;
pub mod telemetry;

pub use crate::record::{ArenaPose, CycleRecord, ExchangeTimings, Matrices, Planar};

pub use self::foxglove::{ObserveError, ObserveOptions, Observer};
pub use heartbeat::Heartbeat;
pub use session::{SessionClock, SessionHeader, TELEMETRY_SCHEMA, digest, rfc3339};
