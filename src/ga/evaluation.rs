//! Evaluation runs in the LTL worlds (world1, world2) through the simulator's supervisor
//! (§4.2): the robot starts at the start point, runs the one control cycle of the team
//! design every 192 ms with the [`LtlController`], and the run ends at the finish line or at
//! the time limit (1250 s). The supervisor reports the time, the doors passed and the
//! collisions.
//!
//! [`LtlProblem`] ties this to the GA [`Problem`]: genomes are [`Robot`]s (rows of `B_ij`),
//! generation 0 is all null, children are bred per antigen with [`breed_antibody`].

use std::cell::RefCell;
use std::time::Duration;

use epuck_sim::{Body, Sim, SimConfig, World};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::antibody::{AntibodyLimits, LimitsKind};
use crate::controller::{Controller, Step, run_cycle};
use crate::frame::{CameraImage, SensorFrame, SensorRequest};
use crate::proto::camera::{CameraGeometry, MODE_RGB565};

use super::GaKnobs;
use super::engine::Problem;
use super::fitness::RunOutcome;
use super::ltl::{Behaviour, LtlConfig, LtlController, LtlStats, Robot};
use super::operators::breed_antibody;
use super::through_link::evaluate_through_link;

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

/// Read what `req` asks for from a simulated body into a frame.
pub fn sense<B: Body + ?Sized>(
    body: &mut B,
    req: SensorRequest,
    camera: &CameraSpec,
) -> SensorFrame {
    let mut frame = SensorFrame::default();
    if req.proximity {
        frame.proximity = body.proximity();
    }
    if req.ambient {
        frame.ambient = Some(body.ambient());
    }
    if req.steps {
        let [l, r] = body.steps();
        frame.steps = Some([i64::from(l), i64::from(r)]);
    }
    if req.camera {
        let px = body.camera(camera.width, camera.height, camera.fov_rad);
        let rgb = px
            .iter()
            .map(|&p| {
                let [b0, b1] = p.to_be_bytes();
                CameraImage::rgb565_to_rgb888(b0, b1)
            })
            .collect();
        frame.image = Some(CameraImage {
            width: camera.width,
            height: camera.height,
            rgb,
        });
        frame.image_captured_at = Some(body.sim_time());
    }
    frame
}

/// One control cycle on the direct simulator path (the control cycle of [`crate::controller`], via core's
/// [`run_cycle`]): plan, sense, a follow-up camera read when the IR shows no obstacle, step,
/// actuate now, then advance the body by 192 ms.
pub fn direct_cycle<C: Controller + ?Sized>(
    ctl: &mut C,
    sim: &mut Sim,
    camera: &CameraSpec,
) -> Step {
    let body = RefCell::new(sim);
    let step = run_cycle(
        ctl,
        |req| sense(&mut **body.borrow_mut(), req, camera),
        |cmd| body.borrow_mut().set_wheel_speeds(cmd.left, cmd.right),
    );
    body.into_inner().advance(epuck_sim::CONTROL_PERIOD);
    step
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

/// Evaluate `robot` in `world` on the direct path: a fresh simulator seeded with `sim_seed`,
/// a controller seeded with `ctl_seed`, until the finish line or `knobs.time_limit_s`.
pub fn evaluate_direct(
    robot: &Robot,
    world: &World,
    cfg: &EvalConfig,
    limits: AntibodyLimits,
    knobs: &GaKnobs,
    sim_seed: u64,
    ctl_seed: u64,
) -> RunReport {
    let mut sim_cfg = cfg.sim;
    sim_cfg.record_trajectory = false;
    let mut sim = Sim::with_config(world, sim_seed, sim_cfg);
    let mut ctl = LtlController::new(robot, &cfg.ltl, limits, knobs, ctl_seed);
    let limit = Duration::from_secs_f64(knobs.time_limit_s);
    loop {
        let st = sim.supervisor();
        if st.finished || st.sim_time >= limit {
            break;
        }
        direct_cycle(&mut ctl, &mut sim, &cfg.camera);
    }
    sim.set_wheel_speeds(0, 0);
    RunReport::at_end(ctl, &sim.supervisor(), cfg.collisions)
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

/// How an evaluation reaches the simulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EvalPath {
    /// Calling the simulator's body directly.
    #[default]
    Direct,
    /// Real protocol bytes to the virtual robot over a loopback link in virtual time
    /// ([`super::through_link`]); gives the same results as `Direct`.
    ThroughLink,
}

/// The LTL as a GA [`Problem`]: evolve rows of `B_ij` in one world.
#[derive(Debug, Clone)]
pub struct LtlProblem {
    path: EvalPath,
    world_name: String,
    world: World,
    cfg: EvalConfig,
    limits_kind: LimitsKind,
    limits: AntibodyLimits,
    knobs: GaKnobs,
}

impl LtlProblem {
    /// A problem in `world` (named `world_name` in checkpoints and seeds files).
    pub fn new(
        world_name: &str,
        world: World,
        cfg: EvalConfig,
        limits: LimitsKind,
        knobs: GaKnobs,
    ) -> LtlProblem {
        LtlProblem {
            path: EvalPath::Direct,
            world_name: world_name.to_string(),
            world,
            cfg,
            limits_kind: limits,
            limits: limits.limits(),
            knobs,
        }
    }

    /// This problem evaluating through `path` (not part of [`Problem::describe`]: both
    /// paths give the same results, so their checkpoints are interchangeable).
    pub fn with_path(mut self, path: EvalPath) -> LtlProblem {
        self.path = path;
        self
    }

    /// The evaluation path.
    pub fn path(&self) -> EvalPath {
        self.path
    }

    /// The world's name.
    pub fn world_name(&self) -> &str {
        &self.world_name
    }

    /// The evaluation configuration.
    pub fn config(&self) -> &EvalConfig {
        &self.cfg
    }

    /// The limit set.
    pub fn limits_kind(&self) -> LimitsKind {
        self.limits_kind
    }

    /// Number of antigens `y`.
    pub fn antigens(&self) -> usize {
        self.cfg.ltl.perception.antigens.count()
    }

    /// The two seeds of one evaluation (simulator, controller), drawn from its RNG.
    pub fn seeds(rng: &mut ChaCha8Rng) -> (u64, u64) {
        (rng.next_u64(), rng.next_u64())
    }

    /// Evaluate with the seeds drawn from `rng` (as the GA does) on this problem's path,
    /// returning the full report.
    pub fn run(&self, robot: &Robot, mut rng: ChaCha8Rng) -> Result<RunReport, String> {
        let (sim_seed, ctl_seed) = Self::seeds(&mut rng);
        let (w, c, l, k) = (&self.world, &self.cfg, self.limits, &self.knobs);
        match self.path {
            EvalPath::Direct => Ok(evaluate_direct(robot, w, c, l, k, sim_seed, ctl_seed)),
            EvalPath::ThroughLink => evaluate_through_link(robot, w, c, l, k, sim_seed, ctl_seed),
        }
    }
}

impl Problem for LtlProblem {
    type Genome = Robot;

    fn describe(&self) -> serde_json::Value {
        serde_json::json!({
            "world": self.world_name,
            "limits": self.limits_kind,
            "eval": self.cfg,
        })
    }

    fn initial(&self, _rng: &mut ChaCha8Rng) -> Robot {
        Robot::null(self.antigens())
    }

    fn evaluate(&self, genome: &Robot, rng: ChaCha8Rng) -> Result<(Robot, RunOutcome), String> {
        let r = self.run(genome, rng)?;
        Ok((r.robot, r.outcome))
    }

    fn breed(&self, first: &Robot, second: &Robot, rng: &mut ChaCha8Rng) -> Robot {
        let y = self.antigens();
        let behaviours = (0..y)
            .map(|j| {
                let a = first.behaviours.get(j).copied().flatten();
                let b = second.behaviours.get(j).copied().flatten();
                breed_antibody(
                    a.as_ref().map(|x| &x.antibody),
                    b.as_ref().map(|x| &x.antibody),
                    &self.limits,
                    &self.knobs,
                    rng,
                )
                .map(|antibody| Behaviour {
                    antibody,
                    e: 0.0,
                    e_uncapped: 0.0,
                })
            })
            .collect();
        Robot { behaviours }
    }

    fn type_and_speed(&self, genome: &Robot) -> Vec<(Option<u8>, Option<u16>)> {
        genome
            .behaviours
            .iter()
            .map(|b| match b {
                Some(b) => (Some(b.antibody.u.u()), Some(b.antibody.s)),
                None => (None, None),
            })
            .collect()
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
