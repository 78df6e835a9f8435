//! One evaluation run's inputs and result, shared by both ways of running it: the direct
//! simulator path (`evaluation`) and the wire-protocol path (`through_link`).
//!
//! [`EvalConfig`] is the `[eval]` section (controller, simulator, camera, which collision
//! count is `^L C`), and [`RunReport`] is what the supervisor and the controller say at the
//! end of a run (§4.2). Both paths depend on this module and it on neither, so the
//! evaluation module can choose a path without the through-link path reaching back up.

use serde::{Deserialize, Serialize};

use epuck_sim::SimConfig;

use crate::proto::camera::{CameraGeometry, MODE_RGB565};

use super::fitness::RunOutcome;
use super::ltl::{LtlConfig, LtlController, LtlStats, Robot};

/// Which collision count is `^L C` (docs/algorithm.md §5.6, decision 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionCount {
    /// Rising edges of `Vmax ≥ 2400`, what a real robot can count (default).
    #[default]
    IrEdges,
    /// Physical contact events (the simulator's ground truth).
    Contacts,
}

/// The camera the controller reads (§3: 15 × 3 pixels over 0.3 rad). The default field of
/// view is computed from the geometry an e-puck1 is set to for that request, `J,1,15,3,15`
/// (15 × 15 of the 640 sensor columns, [`CameraGeometry::fov_rad`], 0.3 rad with the
/// link's lens model), so that the direct path, the through-link path and a real robot see
/// the same image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// Horizontal field of view, rad.
    pub fov_rad: f32,
}

impl Default for CameraSpec {
    fn default() -> Self {
        let g = CameraGeometry {
            mode: MODE_RGB565,
            width: 15,
            height: 3,
            zoom: 15,
        };
        CameraSpec {
            width: g.width,
            height: g.height,
            fov_rad: g.fov_rad(),
        }
    }
}

/// Everything an evaluation run needs besides the genome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Controller configuration (perception, RL, wheel semantics, model).
    pub ltl: LtlConfig,
    /// Simulator knobs.
    pub sim: SimConfig,
    /// Camera geometry.
    pub camera: CameraSpec,
    /// Which collision count is `C`.
    pub collisions: CollisionCount,
}

impl EvalConfig {
    /// Check the `[eval]` knobs: the controller's `[eval.ltl.perception]`, `[eval.ltl.rl]`
    /// and `[eval.ltl.antibody]` with the core's checks, and the camera (width and height
    /// ≥ 1, the field of view in (0, π)) and the simulator's `[eval.sim]` with
    /// [`SimConfig::validate`]. The error names the key as `eval.ltl.perception.key = value`
    /// (or `eval.camera.key = value`, `eval.sim.key = value`) and the allowed interval.
    pub fn validate(&self) -> Result<(), String> {
        // The core's messages name `section.key`; here every key is under `eval.ltl.`.
        let within = |sec: &str| {
            let sec = format!("{sec}.");
            move |e: String| e.replace(&sec, &format!("eval.ltl.{sec}"))
        };
        self.ltl
            .perception
            .validate()
            .map_err(within("perception"))?;
        self.ltl.rl.validate().map_err(within("rl"))?;
        self.ltl.antibody.validate().map_err(within("antibody"))?;
        use crate::validate::integer;
        integer("eval.camera.width", self.camera.width.into(), 1, None)?;
        integer("eval.camera.height", self.camera.height.into(), 1, None)?;
        let fov = f64::from(self.camera.fov_rad);
        if !(fov > 0.0 && fov < std::f64::consts::PI) {
            return Err(format!(
                "eval.camera.fov_rad = {fov} is outside its allowed interval (0, π)"
            ));
        }
        // The simulator's messages name `sim.key`; here it is `eval.sim.key`.
        self.sim.validate().map_err(|e| format!("eval.{e}"))?;
        Ok(())
    }
}

/// The result of one evaluation run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The robot at the end of the run (behaviours created and replaced, final `E`).
    pub robot: Robot,
    /// The supervisor's outcome.
    pub outcome: RunOutcome,
    /// The controller's counters.
    pub stats: LtlStats,
}

impl RunReport {
    /// The report of a run that has ended: the controller's robot and counters, and the
    /// supervisor's outcome with collisions counted as `collisions` says.
    pub(crate) fn at_end(
        ctl: LtlController,
        st: &epuck_sim::SupervisorStatus,
        collisions: CollisionCount,
    ) -> RunReport {
        let stats = ctl.stats();
        RunReport {
            robot: ctl.into_robot(),
            outcome: RunOutcome {
                finished: st.finished,
                time_s: st.sim_time.as_secs_f64(),
                doors_passed: st.doors_passed,
                collisions: match collisions {
                    CollisionCount::IrEdges => st.collisions_ir,
                    CollisionCount::Contacts => st.contacts,
                },
            },
            stats,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eval_config_validation_names_key() {
        EvalConfig::default().validate().unwrap();
        let mut c = EvalConfig::default();
        c.ltl.perception.stop_frames = 0;
        assert_eq!(
            c.validate().unwrap_err(),
            "eval.ltl.perception.stop_frames must be ≥ 1"
        );
        let mut c = EvalConfig::default();
        c.ltl.rl.obstacle.max = f64::NAN;
        assert_eq!(
            c.validate().unwrap_err(),
            "eval.ltl.rl.obstacle.max = NaN must be a finite number"
        );
        let mut c = EvalConfig::default();
        c.ltl.antibody.speed_scale = -1.0;
        assert!(
            c.validate()
                .unwrap_err()
                .starts_with("eval.ltl.antibody.speed_scale = -1 is outside")
        );
        let mut c = EvalConfig::default();
        c.ltl.rl.obstacle.min = 1.0;
        assert_eq!(
            c.validate().unwrap_err(),
            "eval.ltl.rl.obstacle.min = 1 must not exceed eval.ltl.rl.obstacle.max = 0.5"
        );
        let mut c = EvalConfig::default();
        c.camera.width = 0;
        assert_eq!(
            c.validate().unwrap_err(),
            "eval.camera.width = 0 is outside its allowed interval [1, ∞)"
        );
        let mut c = EvalConfig::default();
        c.camera.fov_rad = 4.0;
        assert_eq!(
            c.validate().unwrap_err(),
            "eval.camera.fov_rad = 4 is outside its allowed interval (0, π)"
        );
        let mut c = EvalConfig::default();
        c.sim.camera_range = -1.0;
        assert_eq!(
            c.validate().unwrap_err(),
            "eval.sim.camera_range = -1 is outside its allowed interval (0, ∞)"
        );
        let mut c = EvalConfig::default();
        c.sim.speed_limit = 0;
        assert_eq!(
            c.validate().unwrap_err(),
            "eval.sim.speed_limit = 0 is outside its allowed interval [1, 1100]"
        );
    }
}
