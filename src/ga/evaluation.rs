//! Evaluation runs in the LTL worlds (world1, world2) through the simulator's supervisor
//! (§4.2): the robot starts at the start point, runs the one control cycle of the team
//! design every 192 ms with the [`LtlController`], and the run ends at the finish line or at
//! the time limit (1250 s). The supervisor reports the time, the doors passed and the
//! collisions.
//!
//! [`LtlProblem`] ties this to the GA [`Problem`]: genomes are [`Robot`]s (rows of `B_ij`),
//! generation 0 is all null, children are bred per antigen with [`breed_antibody`].
//!
//! This module runs the direct path itself ([`evaluate_direct`]) and picks, per
//! [`EvalPath`], between it and [`evaluate_through_link`]. What a run is given and what it
//! reports ([`EvalConfig`], [`RunReport`]) is defined one floor down in `ga::run`, which
//! both paths use, so the through-link path never imports this module.

use std::cell::RefCell;
use std::time::Duration;

use epuck_sim::{Body, Sim, World};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::antibody::{AntibodyLimits, LimitsKind};
use crate::controller::{Controller, Step, run_cycle};
use crate::frame::{CameraImage, SensorFrame, SensorRequest};

use super::engine::Problem;
use super::fitness::RunOutcome;
use super::knobs::GaKnobs;
use super::ltl::{Behaviour, LtlController, Robot};
use super::operators::breed_antibody;
use super::through_link::evaluate_through_link;

// What a run is given and what it reports, shared with the through-link path, live in
// `run`; re-exported so `ga::evaluation::EvalConfig` and the others still name them.
pub use super::run::{CameraSpec, CollisionCount, EvalConfig, RunReport};

thread_local! {
    /// [`sense`]'s RGB565 buffer, reused from cycle to cycle (one per evaluation thread).
    static PIXELS: RefCell<Vec<u16>> = const { RefCell::new(Vec::new()) };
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
        let rgb = PIXELS.with_borrow_mut(|px| {
            body.camera_into(camera.width, camera.height, camera.fov_rad, px);
            px.iter()
                .map(|&p| {
                    let [b0, b1] = p.to_be_bytes();
                    CameraImage::rgb565_to_rgb888(b0, b1)
                })
                .collect()
        });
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
    // `finished` and `sim_time` rather than the whole `supervisor()` status, which also
    // works out the pose and the target gap.
    while !sim.finished() && sim.sim_time() < limit {
        direct_cycle(&mut ctl, &mut sim, &cfg.camera);
    }
    sim.set_wheel_speeds(0, 0);
    RunReport::at_end(ctl, &sim.supervisor(), cfg.collisions)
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
