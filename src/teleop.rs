//! Teleoperation without a clock: the e-puck's drive geometry, the velocity command
//! (ROS 2 `cmd_vel`'s `linear.x` and `angular.z`), the slot its receiver writes into, and the
//! follower that turns the latest command into wheel speeds and stops after a timeout
//! (`--system teleop`; the daemon's `TeleopPilot` feeds it the loop's clock).
//!
//! Geometry (e-puck, docs/protocols.md §4.1): 1000 steps per wheel revolution, wheel
//! radius 0.0205 m, axle (wheel separation) 0.053 m.

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use crate::frame::{RobotModel, WheelCommand};

/// Wheel steps per revolution.
pub const STEPS_PER_REV: f64 = 1000.0;
/// Wheel radius, m.
pub const WHEEL_RADIUS_M: f64 = 0.0205;
/// Distance between the wheels, m.
pub const AXLE_M: f64 = 0.053;

/// Metres travelled by a wheel per step.
pub fn metres_per_step() -> f64 {
    2.0 * std::f64::consts::PI * WHEEL_RADIUS_M / STEPS_PER_REV
}

/// A planar velocity command: forward speed (m/s, `linear.x`) and turn rate (rad/s,
/// `angular.z`, positive = counter-clockwise seen from above, i.e. to the left).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CmdVel {
    /// Forward speed, m/s.
    pub linear_x: f64,
    /// Turn rate, rad/s.
    pub angular_z: f64,
}

/// Wheel speeds for `v`: left = v − ω·axle/2, right = v + ω·axle/2, in steps/s, rounded and
/// clamped to the model's firmware limit (±1000 e-puck1, ±1100 e-puck2). A non-finite
/// component gives a stop.
pub fn wheel_command(v: CmdVel, model: RobotModel) -> WheelCommand {
    if !(v.linear_x.is_finite() && v.angular_z.is_finite()) {
        return WheelCommand::STOP;
    }
    let half = v.angular_z * AXLE_M / 2.0;
    let to_steps = |mps: f64| -> i32 {
        let s = (mps / metres_per_step()).round();
        // Saturate before the cast (the clamp below then applies the firmware limit).
        s.clamp(-1.0e6, 1.0e6) as i32
    };
    WheelCommand::speeds(
        model.clamp_speed(to_steps(v.linear_x - half)),
        model.clamp_speed(to_steps(v.linear_x + half)),
    )
}

/// The latest velocity command, shared between its receiver and the pilot. Each write gets
/// a new sequence number, so the pilot can tell a fresh command from the one it already saw.
#[derive(Debug, Clone, Default)]
pub struct CmdVelSlot(Arc<Mutex<Option<(CmdVel, u64)>>>);

impl CmdVelSlot {
    /// An empty slot.
    pub fn new() -> Self {
        Self::default()
    }

    /// Store a new command (the receiver's side).
    pub fn set(&self, v: CmdVel) {
        let mut g = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        let seq = g.map_or(1, |(_, s)| s.wrapping_add(1));
        *g = Some((v, seq));
    }

    /// The latest command and its sequence number (the pilot's side).
    pub fn latest(&self) -> Option<(CmdVel, u64)> {
        *self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The teleoperation logic without a clock: feed it the slot's content and "now".
#[derive(Debug, Clone)]
pub struct Teleop {
    model: RobotModel,
    timeout: Duration,
    /// The sequence number already seen.
    seen: Option<u64>,
    /// The command being followed and when (loop clock) it arrived.
    active: Option<(CmdVel, Duration)>,
}

impl Teleop {
    /// Stop after `timeout` without a new command.
    pub fn new(model: RobotModel, timeout: Duration) -> Self {
        Teleop {
            model,
            timeout,
            seen: None,
            active: None,
        }
    }

    /// Forget the current command and treat `latest` as already seen: the robot stands
    /// still until a newer command arrives (the start of a run).
    pub fn reset(&mut self, latest: Option<(CmdVel, u64)>) {
        self.seen = latest.map(|(_, s)| s);
        self.active = None;
    }

    /// The wheel command at time `now` given the slot's content.
    pub fn command(&mut self, latest: Option<(CmdVel, u64)>, now: Duration) -> WheelCommand {
        if let Some((v, seq)) = latest
            && self.seen != Some(seq)
        {
            self.seen = Some(seq);
            self.active = Some((v, now));
        }
        match self.active {
            Some((v, at)) if now.saturating_sub(at) < self.timeout => wheel_command(v, self.model),
            _ => {
                self.active = None;
                WheelCommand::STOP
            }
        }
    }
}
