//! The LTL evaluation controller (§4.2, §4.4; docs/algorithm.md §2.5, §5.4): one robot's row
//! `B_i·` of the behaviour array driving it through one evaluation run.
//!
//! * `B_ij` starts null. The first time antigen `j` is met a random behaviour (antibody) is
//!   created for it; afterwards the same behaviour is reused.
//! * After every reading, the behaviour that acted during the last cycle — the one assigned
//!   to the previous antigen — has its cumulative RL score `E` increased by the LTL score of
//!   the change previous → current antigen (Table 4, [`crate::rl`]). `E` is capped at
//!   `knobs.e_cap` (100; the uncapped sum is kept beside it for the seeds file). If `E` falls below `knobs.e_replace_below` (−14) the behaviour is
//!   replaced by a new random one with `E = 0`: the child's genome changes during its own run.
//! * When the antigen code has not changed for `knobs.stale_antigen_s` (60 s) of simulated
//!   time, the current antigen's behaviour is replaced (`E = 0`) and the timer restarts.
//! * At the start of every evaluation run every behaviour the robot holds has `E = 0`.
//!
//! The controller follows the one control cycle of the team design (`plan`, `wants_camera`,
//! `step`): it asks for the camera speculatively when the previous antigen was a target
//! type, and the camera is consulted only when the IR shows no obstacle (§4.2).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::antibody::{Antibody, AntibodyConfig, AntibodyLimits};
use crate::antigen::{Percept, Perception, PerceptionConfig};
use crate::controller::{Controller, ScoredAntibody, Step, StepRecord};
use crate::frame::{RobotModel, SensorFrame, SensorRequest};
use crate::rl::{Phase, RlConfig, RlScorer};

use super::knobs::GaKnobs;

/// The control period, 192 ms (§4.2).
pub const CONTROL_PERIOD_S: f64 = 0.192;

/// One entry `B_ij`: a behaviour and its cumulative RL score `E`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Behaviour {
    /// The behaviour (antibody).
    pub antibody: Antibody,
    /// Cumulative LTL RL score `E` (0 at the start of each run), capped at `knobs.e_cap`;
    /// the replacement rule (`E < −14`) reads it.
    #[serde(rename = "E")]
    pub e: f64,
    /// The same score without the cap: the paper's cumulative E (§4.2), which the seeds
    /// file stores by default (`knobs.stored_e`).
    #[serde(rename = "E_uncapped", default)]
    pub e_uncapped: f64,
}

/// One robot's genome: `B_i·`, one optional behaviour per antigen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// `behaviours[j]` answers antigen `j`; `None` until antigen `j` is first met.
    pub behaviours: Vec<Option<Behaviour>>,
}

impl Robot {
    /// A robot with every behaviour null (§4.2: "the array is initialized to null").
    pub fn null(antigens: usize) -> Robot {
        Robot {
            behaviours: vec![None; antigens],
        }
    }
}

/// The configuration the LTL controller needs besides the GA knobs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct LtlConfig {
    /// Perception thresholds (the antigen scheme among them).
    pub perception: PerceptionConfig,
    /// RL scores (the LTL column is used).
    pub rl: RlConfig,
    /// Wheel-speed semantics (static turn, speed scale).
    pub antibody: AntibodyConfig,
    /// Robot model: clamps the wheel commands.
    pub model: RobotModel,
}

/// Counters of one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LtlStats {
    /// Control cycles run.
    pub steps: u64,
    /// Behaviours created for antigens met for the first time.
    pub created: u32,
    /// Behaviours replaced because `E` fell below the threshold.
    pub replaced_low_e: u32,
    /// Behaviours replaced by the 60-s rule.
    pub replaced_stale: u32,
    /// Camera images read.
    pub camera_reads: u64,
}

/// The LTL evaluation controller (see the module docs).
#[derive(Debug, Clone)]
pub struct LtlController {
    perception: Perception,
    scorer: RlScorer,
    limits: AntibodyLimits,
    antibody: AntibodyConfig,
    model: RobotModel,
    e_replace_below: f64,
    e_cap: Option<f64>,
    stale_steps: u64,
    rng: ChaCha8Rng,
    robot: Robot,
    prev: Option<Percept>,
    unchanged_steps: u64,
    stats: LtlStats,
}

impl LtlController {
    /// A controller for one evaluation run of `robot`. Every `E` is reset to 0. `seed` drives
    /// behaviour creation and the wander types' turn draws.
    pub fn new(
        robot: &Robot,
        cfg: &LtlConfig,
        limits: AntibodyLimits,
        knobs: &GaKnobs,
        seed: u64,
    ) -> LtlController {
        let mut robot = robot.clone();
        robot
            .behaviours
            .resize(cfg.perception.antigens.count(), None);
        for b in robot.behaviours.iter_mut().flatten() {
            b.e = 0.0;
            b.e_uncapped = 0.0;
        }
        LtlController {
            perception: Perception::new(cfg.perception.clone()),
            scorer: RlScorer::new(cfg.rl.clone(), Phase::Ltl),
            limits,
            antibody: cfg.antibody.clone(),
            model: cfg.model,
            e_replace_below: knobs.e_replace_below,
            e_cap: knobs.e_cap,
            stale_steps: (knobs.stale_antigen_s / CONTROL_PERIOD_S - 1e-9)
                .ceil()
                .max(1.0) as u64,
            rng: ChaCha8Rng::seed_from_u64(seed),
            robot,
            prev: None,
            unchanged_steps: 0,
            stats: LtlStats::default(),
        }
    }

    /// The robot's behaviours as they stand now (with their `E`).
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Consume the controller, returning the robot at the end of its run.
    pub fn into_robot(self) -> Robot {
        self.robot
    }

    /// The counters so far.
    pub fn stats(&self) -> LtlStats {
        self.stats
    }

    /// The previous percept.
    pub fn last_percept(&self) -> Option<&Percept> {
        self.prev.as_ref()
    }

    fn new_behaviour(&mut self) -> Behaviour {
        Behaviour {
            antibody: Antibody::random(&self.limits, &mut self.rng),
            e: 0.0,
            e_uncapped: 0.0,
        }
    }
}

impl Controller for LtlController {
    /// What to read this cycle: proximity, plus the camera speculatively when the previous
    /// antigen was a target type (the camera will most likely be needed again).
    fn plan(&self) -> SensorRequest {
        match &self.prev {
            Some(p) if !p.is_obstacle() => SensorRequest::PROXIMITY_CAMERA,
            None => SensorRequest::PROXIMITY_CAMERA,
            _ => SensorRequest::PROXIMITY,
        }
    }

    /// True when the frame has no obstacle, so the camera must be read (§4.2).
    fn wants_camera(&self, frame: &SensorFrame) -> bool {
        self.perception.needs_camera(&frame.proximity)
    }

    /// One control cycle: classify the frame, score the behaviour that just acted, apply the
    /// replacement rules, and return the wheel command of the current antigen's behaviour.
    fn step(&mut self, frame: &SensorFrame) -> Step {
        let cur = self.perception.classify(frame);
        if frame.image.is_some() && cur.target.is_some() {
            self.stats.camera_reads += 1;
        }
        self.stats.steps += 1;
        let mut score = None;
        let mut scored = None;
        let mut replaced = 0;
        if let Some(prev) = self.prev {
            let s = self.scorer.score(&prev, &cur);
            score = Some(s);
            let j = usize::from(prev.antigen);
            scored = Some(ScoredAntibody {
                set: 0,
                antigen: prev.antigen,
            });
            let mut replace = false;
            if let Some(Some(b)) = self.robot.behaviours.get_mut(j) {
                b.e += s;
                b.e_uncapped += s;
                if let Some(cap) = self.e_cap {
                    b.e = b.e.min(cap);
                }
                replace = b.e < self.e_replace_below;
            }
            if replace {
                let nb = self.new_behaviour();
                self.robot.behaviours[j] = Some(nb);
                self.stats.replaced_low_e += 1;
                replaced += 1;
            }
            if cur.antigen == prev.antigen {
                self.unchanged_steps += 1;
            } else {
                self.unchanged_steps = 0;
            }
        }
        let m = usize::from(cur.antigen);
        if m >= self.robot.behaviours.len() {
            self.robot.behaviours.resize(m + 1, None);
        }
        if self.unchanged_steps >= self.stale_steps {
            self.unchanged_steps = 0;
            if self.robot.behaviours[m].is_some() {
                let nb = self.new_behaviour();
                self.robot.behaviours[m] = Some(nb);
                self.stats.replaced_stale += 1;
                replaced += 1;
            }
        }
        if self.robot.behaviours[m].is_none() {
            let nb = self.new_behaviour();
            self.robot.behaviours[m] = Some(nb);
            self.stats.created += 1;
        }
        let antibody = self.robot.behaviours[m]
            .map(|b| b.antibody)
            .unwrap_or_else(|| Antibody::random(&self.limits, &mut self.rng));
        let speeds = antibody.wheel_speeds(&cur, self.antibody.static_turn, &mut self.rng);
        let command = speeds
            .command(self.antibody.speed_scale)
            .clamped(self.model);
        self.prev = Some(cur);
        Step {
            command,
            record: StepRecord {
                antigen: cur.antigen,
                imax: cur.imax,
                vmax: cur.vmax,
                blue_px: cur.target.map(|t| t.blue_px),
                zone: cur.zone(),
                scored,
                score,
                replaced,
                antibody: Some(antibody),
                ..StepRecord::default()
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::antibody::LimitsKind;
    use crate::frame::CameraImage;

    fn image(blue: bool) -> CameraImage {
        let mut rgb = vec![[120, 120, 120]; 45];
        if blue {
            for row in 0..3 {
                for col in 6..9 {
                    rgb[row * 15 + col] = [0, 0, 250];
                }
            }
        }
        CameraImage {
            width: 15,
            height: 3,
            rgb,
        }
    }

    fn target(seen: bool) -> SensorFrame {
        SensorFrame {
            image: Some(image(seen)),
            ..SensorFrame::default()
        }
    }

    fn collision_right() -> SensorFrame {
        SensorFrame {
            proximity: [3000, 0, 0, 0, 0, 0, 0, 0],
            ..SensorFrame::default()
        }
    }

    fn ctl(robot: &Robot, knobs: &GaKnobs) -> LtlController {
        LtlController::new(
            robot,
            &LtlConfig::default(),
            LimitsKind::Table2.limits(),
            knobs,
            5,
        )
    }

    #[test]
    fn behaviours_start_null_are_created_once_and_reused() {
        let mut c = ctl(&Robot::null(8), &GaKnobs::default());
        assert!(c.robot().behaviours.iter().all(Option::is_none));
        assert_eq!(c.plan(), SensorRequest::PROXIMITY_CAMERA);
        let s = c.step(&target(false));
        assert_eq!(s.record.antigen, 0);
        let first = c.robot().behaviours[0].unwrap().antibody;
        assert_eq!(s.record.antibody, Some(first));
        assert_eq!(c.stats().created, 1);
        for _ in 0..20 {
            let s = c.step(&target(false));
            assert_eq!(s.record.antibody, Some(first), "reused");
        }
        assert_eq!(c.stats().created, 1);
        // An obstacle: a new behaviour for antigen 5; the camera is not asked for next.
        let s = c.step(&collision_right());
        assert_eq!(s.record.antigen, 5);
        assert!(!c.wants_camera(&collision_right()));
        assert_eq!(c.plan(), SensorRequest::PROXIMITY);
        assert_eq!(c.stats().created, 2);
        assert!(c.robot().behaviours[5].is_some());
        assert_eq!(c.robot().behaviours.iter().flatten().count(), 2);
        // Commands are clamped to the model.
        assert!(s.command.left.abs() <= 1000 && s.command.right.abs() <= 1000);
    }

    #[test]
    fn scores_go_to_the_previous_antigen_and_low_e_replaces() {
        let mut c = ctl(&Robot::null(8), &GaKnobs::default());
        c.step(&target(true)); // antigen 1
        let seen = c.robot().behaviours[1].unwrap().antibody;
        let s = c.step(&target(false)); // 1 → 0: −10 to antigen 1's behaviour
        assert_eq!(s.record.score, Some(-10.0));
        assert_eq!(s.record.scored.map(|x| x.antigen), Some(1));
        assert_eq!(c.robot().behaviours[1].unwrap().e, -10.0);
        c.step(&target(true)); // 0 → 1: +10 to antigen 0's behaviour
        assert_eq!(c.robot().behaviours[0].unwrap().e, 10.0);
        assert_eq!(c.robot().behaviours[1].unwrap().antibody, seen);
        let s = c.step(&target(false)); // 1 → 0: E = −20 < −14 → replaced, E = 0
        assert_eq!(s.record.replaced, 1);
        assert_eq!(c.stats().replaced_low_e, 1);
        let b1 = c.robot().behaviours[1].unwrap();
        assert_eq!(b1.e, 0.0);
        assert_ne!(b1.antibody, seen);
    }

    #[test]
    fn e_is_capped_and_reset_at_the_start_of_a_run() {
        let knobs = GaKnobs {
            e_cap: Some(25.0),
            ..GaKnobs::default()
        };
        let mut c = ctl(&Robot::null(8), &knobs);
        // obstacle → 0 (+10) repeatedly for antigen 5's behaviour.
        for _ in 0..5 {
            c.step(&collision_right());
            c.step(&target(false));
        }
        assert_eq!(c.robot().behaviours[5].unwrap().e, 25.0);
        assert_eq!(c.robot().behaviours[5].unwrap().e_uncapped, 50.0);
        let robot = c.into_robot();
        let c2 = ctl(&robot, &knobs);
        assert!(c2.robot().behaviours.iter().flatten().all(|b| b.e == 0.0));
        assert_eq!(
            c2.robot().behaviours[5].unwrap().antibody,
            robot.behaviours[5].unwrap().antibody
        );
    }

    #[test]
    fn sixty_seconds_without_an_antigen_change_replaces() {
        let mut c = ctl(&Robot::null(8), &GaKnobs::default());
        c.step(&target(false));
        let first = c.robot().behaviours[0].unwrap().antibody;
        // 60 s / 0.192 s = 312.5: the 313th unchanged reading (60.1 s) triggers.
        for _ in 0..312 {
            c.step(&target(false));
        }
        assert_eq!(c.stats().replaced_stale, 0);
        assert_eq!(c.robot().behaviours[0].unwrap().antibody, first);
        let s = c.step(&target(false));
        assert_eq!(c.stats().replaced_stale, 1);
        assert_eq!(s.record.replaced, 1);
        let second = c.robot().behaviours[0].unwrap().antibody;
        assert_ne!(second, first);
        // The timer restarted.
        for _ in 0..312 {
            c.step(&target(false));
        }
        assert_eq!(c.stats().replaced_stale, 1);
        // A change of antigen resets it too.
        c.step(&target(true));
        for _ in 0..312 {
            c.step(&target(false));
        }
        assert_eq!(c.stats().replaced_stale, 1);
    }

    #[test]
    fn same_seed_same_run() {
        let frames: Vec<SensorFrame> = (0..50)
            .map(|i| match i % 5 {
                0 => collision_right(),
                1 | 2 => target(true),
                _ => target(false),
            })
            .collect();
        let run = || {
            let mut c = ctl(&Robot::null(8), &GaKnobs::default());
            let cmds: Vec<_> = frames.iter().map(|f| c.step(f).command).collect();
            (cmds, c.into_robot())
        };
        assert_eq!(run(), run());
    }
}
