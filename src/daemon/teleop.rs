//! `--system teleop`: no learning, the robot follows velocity commands (ROS 2 `cmd_vel`).
//!
//! The loop stays sans-IO: whoever receives the commands (the ROS 2 node's thread,
//! `observe::ros2`) writes the latest one into a [`CmdVelSlot`]; the [`TeleopPilot`] reads
//! the slot once per cycle and time-stamps a *new* command with the loop's own clock
//! (tokio's, so `--fast` and paused-clock tests see virtual time). The robot stands still
//! at start (a command written before the run began is ignored), when no new command came
//! for the timeout, and on every stop path of the loop (which sends its own stop).
//!
//! Geometry (e-puck, docs/protocols.md §4.1): 1000 steps per wheel revolution, wheel
//! radius 0.0205 m, axle (wheel separation) 0.053 m.

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use crate::frame::{RobotModel, SensorFrame, SensorRequest, WheelCommand};

use super::io::{Pilot, PilotStep};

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

/// The teleoperation controller as the loop's [`Pilot`]: reads everything every cycle
/// (proximity, ambient light, camera, step counters) so the ROS 2 topics keep flowing.
#[derive(Debug, Clone)]
pub struct TeleopPilot {
    slot: CmdVelSlot,
    logic: Teleop,
    t0: tokio::time::Instant,
}

impl TeleopPilot {
    /// A pilot reading `slot`; stop after `timeout` without a new command.
    pub fn new(slot: CmdVelSlot, model: RobotModel, timeout: Duration) -> Self {
        let mut logic = Teleop::new(model, timeout);
        logic.reset(slot.latest());
        TeleopPilot {
            slot,
            logic,
            t0: tokio::time::Instant::now(),
        }
    }

    /// The slot the receiver writes into.
    pub fn slot(&self) -> &CmdVelSlot {
        &self.slot
    }
}

impl Pilot for TeleopPilot {
    fn plan(&mut self) -> SensorRequest {
        SensorRequest {
            proximity: true,
            ambient: true,
            camera: true,
            steps: true,
        }
    }
    fn wants_camera(&mut self, _frame: &SensorFrame) -> bool {
        false
    }
    fn step(&mut self, _frame: &SensorFrame) -> PilotStep {
        let now = self.t0.elapsed();
        PilotStep {
            command: self.logic.command(self.slot.latest(), now),
            ..PilotStep::default()
        }
    }
    fn target_in_view(&self, _frame: &SensorFrame) -> bool {
        false
    }
    fn begin_run(&mut self) {
        self.logic.reset(self.slot.latest());
    }
    fn snapshot(&self) -> Result<serde_json::Value, String> {
        Ok(serde_json::Value::Null)
    }
    fn restore(&mut self, _state: serde_json::Value) -> Result<(), String> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: fn(f64) -> Duration = Duration::from_secs_f64;

    #[test]
    fn geometry_and_clamp() {
        // 0.1 m/s straight: 0.1 / (2π·0.0205/1000) = 776.4 steps/s on both wheels.
        let c = wheel_command(
            CmdVel {
                linear_x: 0.1,
                angular_z: 0.0,
            },
            RobotModel::Epuck1,
        );
        assert_eq!((c.left, c.right), (776, 776));
        // Turning left in place at 1 rad/s: each wheel 0.0265 m/s → 205.7 steps/s.
        let c = wheel_command(
            CmdVel {
                linear_x: 0.0,
                angular_z: 1.0,
            },
            RobotModel::Epuck1,
        );
        assert_eq!((c.left, c.right), (-206, 206));
        let fast = CmdVel {
            linear_x: 5.0,
            angular_z: 0.0,
        };
        assert_eq!(wheel_command(fast, RobotModel::Epuck1).left, 1000);
        assert_eq!(wheel_command(fast, RobotModel::Epuck2).right, 1100);
        let bad = CmdVel {
            linear_x: f64::NAN,
            angular_z: 0.0,
        };
        assert_eq!(wheel_command(bad, RobotModel::Epuck1), WheelCommand::STOP);
        let huge = CmdVel {
            linear_x: -1e300,
            angular_z: 0.0,
        };
        assert_eq!(wheel_command(huge, RobotModel::Epuck2).left, -1100);
    }

    #[test]
    fn stale_at_start_then_follow_then_time_out() {
        let slot = CmdVelSlot::new();
        let v = CmdVel {
            linear_x: 0.05,
            angular_z: 0.0,
        };
        slot.set(v);
        let mut t = Teleop::new(RobotModel::Epuck1, S(0.5));
        t.reset(slot.latest());
        // The command from before the start is not followed.
        assert!(t.command(slot.latest(), S(0.0)).is_stop());
        slot.set(v);
        assert!(!t.command(slot.latest(), S(1.0)).is_stop());
        // The same command, seen again, keeps its arrival time: it times out.
        assert!(!t.command(slot.latest(), S(1.49)).is_stop());
        assert!(t.command(slot.latest(), S(1.5)).is_stop());
        assert!(t.command(slot.latest(), S(9.0)).is_stop());
        // A new one restarts the robot.
        slot.set(v);
        assert!(!t.command(slot.latest(), S(9.1)).is_stop());
        // A new run stops it until the next command.
        t.reset(slot.latest());
        assert!(t.command(slot.latest(), S(9.2)).is_stop());
    }

    #[tokio::test(start_paused = true)]
    async fn the_pilot_uses_the_loop_clock() {
        let slot = CmdVelSlot::new();
        let mut p = TeleopPilot::new(slot.clone(), RobotModel::Epuck1, S(0.5));
        let f = SensorFrame::default();
        assert!(p.step(&f).command.is_stop());
        slot.set(CmdVel {
            linear_x: 0.0,
            angular_z: -1.0,
        });
        let c = p.step(&f).command;
        assert_eq!((c.left, c.right), (206, -206));
        tokio::time::advance(S(0.4)).await;
        assert!(!p.step(&f).command.is_stop());
        tokio::time::advance(S(0.2)).await;
        assert!(p.step(&f).command.is_stop());
        assert!(p.plan().steps && p.plan().camera && p.plan().ambient);
    }
}
