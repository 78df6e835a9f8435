//! The two seams of the loop: the robot link ([`RobotIo`]) and the controller ([`Pilot`]).
//! The loop is generic over both, so tests drive it with scripted fakes and the daemon with
//! the link `Session` and the learning core's controllers.

use crate::frame::{SensorFrame, SensorRequest, WheelCommand};
pub use crate::record::PilotStep;

/// A link fault, as the loop sees it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct LinkFault {
    /// What happened (one line).
    pub message: String,
    /// The link has already recovered by itself (resync or reconnect, stop sent first):
    /// the loop only counts the fault and carries on.
    pub recovered: bool,
    /// No retry can cure it (wrong robot for the protocol, bad configuration): the daemon
    /// stops the robot if it can and exits with status 1.
    pub permanent: bool,
}

impl LinkFault {
    /// A fault the loop must recover from (reconnect).
    pub fn new(message: impl Into<String>) -> Self {
        LinkFault {
            message: message.into(),
            recovered: false,
            permanent: false,
        }
    }

    /// A fault no retry can cure.
    pub fn permanent(message: impl Into<String>) -> Self {
        LinkFault {
            message: message.into(),
            recovered: false,
            permanent: true,
        }
    }

    /// A fault the link has already recovered from.
    pub fn recovered(message: impl Into<String>) -> Self {
        LinkFault {
            message: message.into(),
            recovered: true,
            permanent: false,
        }
    }
}

/// The robot end of the loop: one exchange per request, reconnect after a fault.
///
/// A fault is transient unless [`LinkFault::permanent`] says otherwise: the loop reconnects
/// with backoff and carries on.
#[allow(async_fn_in_trait)]
pub trait RobotIo {
    /// One round trip: read what `req` asks for.
    async fn sense(&mut self, req: SensorRequest) -> Result<SensorFrame, LinkFault>;
    /// Send the wheel command; the robot applies it at once (the control cycle of [`crate::controller`]).
    async fn actuate(&mut self, cmd: WheelCommand) -> Result<(), LinkFault>;
    /// Re-establish the link after an unrecovered fault. A stop command is the first thing
    /// sent.
    async fn reconnect(&mut self) -> Result<(), LinkFault>;
    /// Send a final (terminated) stop command and close the link.
    async fn close(&mut self) -> Result<(), LinkFault>;
}

/// The controller end of the loop (the control cycle of [`crate::controller`]: plan → sense → wants_camera →
/// step).
pub trait Pilot {
    /// What to read this cycle.
    fn plan(&mut self) -> SensorRequest;
    /// True when the IR shows no obstacle and a camera image is wanted (§4.2).
    fn wants_camera(&mut self, frame: &SensorFrame) -> bool;
    /// One step of the controller on this frame.
    fn step(&mut self, frame: &SensorFrame) -> PilotStep;
    /// Whether the target is visible in this frame's image (used after a success on
    /// hardware to notice that the experimenter has moved the robot).
    fn target_in_view(&self, frame: &SensorFrame) -> bool;
    /// A new run begins: reset per-run state (stop test, counters of the current run),
    /// keeping what the network has learned.
    fn begin_run(&mut self);
    /// The learned state, serialised (`null` when there is none); `Err` naming the value
    /// when it holds a non-finite number (JSON would turn it into `null`, which the next
    /// start refuses: the daemon keeps the previous file instead).
    fn snapshot(&self) -> Result<serde_json::Value, String>;
    /// Restore a learned state produced by [`Pilot::snapshot`].
    fn restore(&mut self, state: serde_json::Value) -> Result<(), String>;
    /// The full paratope and concentration matrices, for the observers (`None`: the
    /// controller has none, e.g. the hand-designed one).
    fn matrices(&self) -> Option<crate::observe::Matrices> {
        None
    }
}
