//! `--system teleop`: no learning, the robot follows velocity commands (ROS 2 `cmd_vel`).
//!
//! The loop stays sans-IO: whoever receives the commands (the ROS 2 node's thread,
//! `observe::ros2`) writes the latest one into a [`CmdVelSlot`]; the [`TeleopPilot`] reads
//! the slot once per cycle and time-stamps a *new* command with the loop's own clock
//! (tokio's, so `--fast` and paused-clock tests see virtual time). The robot stands still
//! at start (a command written before the run began is ignored), when no new command came
//! for the timeout, and on every stop path of the loop (which sends its own stop).
//!
//! The geometry, the command slot and the follower are in `crate::teleop`.

use std::time::Duration;

use crate::frame::{RobotModel, SensorFrame, SensorRequest};
pub use crate::teleop::*;

use super::io::{Pilot, PilotStep};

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
    use crate::frame::WheelCommand;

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
