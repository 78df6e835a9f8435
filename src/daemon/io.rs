//! The two seams of the loop: the robot link ([`RobotIo`]) and the controller ([`Pilot`]).
//! The loop is generic over both, so tests drive it with scripted fakes and the daemon with
//! the link `Session` and the learning core's controllers.

use crate::frame::{SensorFrame, SensorRequest, WheelCommand};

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

/// One controller step as the loop records it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PilotStep {
    /// The wheel command to send now.
    pub command: WheelCommand,
    /// The stop test fired (§6.4): the target is found and the run is over.
    pub found: bool,
    /// The presenting antigen (Table 1 / 11).
    pub antigen: Option<u8>,
    /// Set index of the first-stage winner α (§5.2).
    pub alpha: Option<u8>,
    /// Set index of the third-stage winner β (§5.2).
    pub beta: Option<u8>,
    /// RL score awarded this step (§5.3), when there is one.
    pub score: Option<f64>,
    /// P_{i,m} of the presenting antigen m for every set i.
    pub p: Vec<f64>,
    /// C_{i,m} of the presenting antigen m for every set i.
    pub concentration: Vec<f64>,
}

impl PilotStep {
    /// α ≠ β: an idiotypic difference (§6.4).
    pub fn idiotypic_difference(&self) -> bool {
        matches!((self.alpha, self.beta), (Some(a), Some(b)) if a != b)
    }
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
