//! One short-term-learning trial in the simulator, synchronously (paper §6.4): the control
//! cycle of the control cycle of [`crate::controller`] on the direct sim path ([`crate::controller::run_cycle`],
//! then `body.advance(192 ms)`), until the stop test fires or the time cap is reached.
//!
//! Accounting follows the paper's Table 10, which counts a run that exceeded both caps under
//! both causes and whose Table 8 means cap ˢC at 100 (e.g. URL R1 in the real world: ˢC = 100,
//! ˢT = 1678 s, ˢq = 1239 with 100 % collision failures but only 20 % time failures): a run
//! therefore continues past the collision cap until the target is found or the time cap, and
//! the caller caps T and C when it computes means and eq 14. With
//! [`TrialSettings::stop_at_collision_cap`] a run ends at the collision cap instead (the
//! daemon's behaviour, which protects a real robot).
//!
//! Frames are read with the GA's [`sense`] (the same camera request as its evaluations).
//! Collisions are counted with the daemon's [`RunTracker`] (rising edges of max(IR) ≥ 2400,
//! what a real robot can count); physical contacts come from the simulator's supervisor.
//! Sans-IO and deterministic: no clock, no I/O; the controller carries its own seeded RNG.

use epuck_sim::{Body, CONTROL_PERIOD, Sim};

use crate::controller::{Controller, run_cycle};
use crate::ga::evaluation::{CameraSpec, sense};
use crate::runs::{CycleObservation, Outcome, RunLimits, RunTracker};

/// How a trial is bounded.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrialSettings {
    /// Caps and collision threshold (§6.4: 4000 s, 100 collisions, 2400, ρ = 8).
    pub limits: RunLimits,
    /// End the run at the collision cap (daemon behaviour) instead of continuing until the
    /// target is found or time runs out (the paper's accounting; default false).
    pub stop_at_collision_cap: bool,
    /// The camera request (default: the GA's, 15 × 3 over what `J,1,15,3,15` covers on a real
    /// e-puck, so direct path = wire path).
    pub camera: CameraSpec,
}

/// How a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrialEnd {
    /// The stop test fired.
    Found,
    /// The time cap was reached first.
    TimeCap,
    /// The collision cap was reached (only with `stop_at_collision_cap`).
    CollisionCap,
}

impl TrialEnd {
    /// Name in CSVs and summaries (`found`, `time_cap`, `collision_cap`).
    pub const fn name(self) -> &'static str {
        match self {
            TrialEnd::Found => "found",
            TrialEnd::TimeCap => "time_cap",
            TrialEnd::CollisionCap => "collision_cap",
        }
    }
}

/// The result of one trial (uncapped T and C).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialResult {
    /// How it ended.
    pub end: TrialEnd,
    /// Task time ˢT in simulated seconds.
    pub t_s: f64,
    /// Collisions ˢC: rising edges of max(IR) ≥ the collision threshold.
    pub collisions: u32,
    /// Physical contacts counted by the supervisor (ground truth).
    pub contacts: u32,
    /// Control cycles.
    pub cycles: u64,
    /// Share of cycles with α ≠ β.
    pub difference_rate: f64,
}

/// Run one trial of `controller` in `sim` from the sim's current placement.
pub fn run_stl_trial<C: Controller + ?Sized>(
    controller: &mut C,
    sim: &mut Sim,
    settings: &TrialSettings,
) -> TrialResult {
    run_stl_trial_observed(controller, sim, settings, |_, _| {})
}

/// [`run_stl_trial`] that shows every step to `observe`: the simulator as the controller
/// saw it (pose and time *before* the step's command is driven) and the step (command and
/// [`StepRecord`](crate::controller::StepRecord)). The trace, the renderer and the
/// experiments' per-set tallies use this, so they watch the very loop the results come from.
pub fn run_stl_trial_observed<C, F>(
    controller: &mut C,
    sim: &mut Sim,
    settings: &TrialSettings,
    mut observe: F,
) -> TrialResult
where
    C: Controller + ?Sized,
    F: FnMut(&Sim, &crate::controller::Step),
{
    let limits = settings.limits;
    let mut tracker = RunTracker::new(limits, 1);
    let start = sim.sim_time();
    let end = loop {
        let mut command = None;
        let camera = settings.camera;
        let step = run_cycle(
            controller,
            |req| sense(sim, req, &camera),
            |cmd| command = Some(cmd),
        );
        if let Some(cmd) = command {
            sim.set_wheel_speeds(cmd.left, cmd.right);
        }
        observe(sim, &step);
        let found = step.record.target_found;
        if !found {
            sim.advance(CONTROL_PERIOD);
        }
        let elapsed = sim.sim_time().saturating_sub(start);
        let outcome = tracker.observe(CycleObservation {
            elapsed,
            max_proximity: step.record.vmax,
            found,
            idiotypic_difference: step.record.idiotypic_difference,
        });
        match outcome {
            Some(Outcome::Found) => break TrialEnd::Found,
            Some(Outcome::CollisionCap) if settings.stop_at_collision_cap => {
                break TrialEnd::CollisionCap;
            }
            _ if elapsed >= limits.max_time => break TrialEnd::TimeCap,
            _ => {}
        }
    };
    sim.set_wheel_speeds(0, 0);
    let s = tracker.summary(Outcome::Found);
    TrialResult {
        end,
        t_s: s.t_s,
        collisions: s.collisions,
        contacts: sim.supervisor().contacts,
        cycles: s.cycles,
        difference_rate: s.idiotypic_difference_rate,
    }
}

/// One control step of a trial as the controller saw it: the time and pose at the reading,
/// and the step's telemetry (antigen, α, β, the scored antibody, P and C of the antigen's
/// column, penalties). `experiments trace` writes these as CSV and `epuckd sim render`
/// colours the trajectory with them.
#[derive(Debug, Clone, PartialEq)]
pub struct TracePoint {
    /// Seconds since the start of the run.
    pub t_s: f64,
    /// The robot's pose at the reading.
    pub pose: epuck_sim::Pose,
    /// The step's telemetry.
    pub record: crate::controller::StepRecord,
}

/// Per-run tallies of what an AIS controller did: how often each set acted per antigen, the
/// penalties, and the antibody each antigen started with.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ActingTally {
    /// `acted[antigen][set]`: steps in which `set`'s antibody acted (β) for `antigen`.
    pub acted: Vec<Vec<u64>>,
    /// `first[antigen]`: the acting set the first time the antigen was presented.
    pub first: Vec<Option<usize>>,
    /// §5.3 penalties applied.
    pub penalties: u64,
    /// Steps with α ≠ β.
    pub differences: u64,
    /// Steps.
    pub steps: u64,
}

impl ActingTally {
    /// Count one step.
    pub fn observe(&mut self, record: &crate::controller::StepRecord) {
        self.steps += 1;
        self.penalties += u64::from(record.penalised);
        self.differences += u64::from(record.idiotypic_difference);
        let Some(beta) = record.beta else { return };
        let m = usize::from(record.antigen);
        if self.acted.len() <= m {
            self.acted.resize(m + 1, Vec::new());
            self.first.resize(m + 1, None);
        }
        let row = &mut self.acted[m];
        if row.len() <= beta {
            row.resize(beta + 1, 0);
        }
        row[beta] += 1;
        self.first[m].get_or_insert(beta);
    }
}

/// Run one trial and keep every step ([`run_stl_trial_observed`]).
pub fn trace_stl_trial<C: Controller + ?Sized>(
    controller: &mut C,
    sim: &mut Sim,
    settings: &TrialSettings,
) -> (TrialResult, Vec<TracePoint>) {
    let mut points = Vec::new();
    let start = sim.sim_time();
    let r = run_stl_trial_observed(controller, sim, settings, |sim, step| {
        points.push(TracePoint {
            t_s: sim.sim_time().saturating_sub(start).as_secs_f64(),
            pose: sim.pose(),
            record: step.record.clone(),
        });
    });
    (r, points)
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::config::Config;
    use crate::controller::HandDesignedController;
    use crate::controller::{Step, StepRecord};
    use crate::frame::{SensorFrame, SensorRequest, WheelCommand};
    use epuck_sim::World;

    /// Drives straight ahead forever and never finds anything.
    struct Straight;
    impl Controller for Straight {
        fn plan(&self) -> SensorRequest {
            SensorRequest::PROXIMITY
        }
        fn wants_camera(&self, _: &SensorFrame) -> bool {
            false
        }
        fn step(&mut self, frame: &SensorFrame) -> Step {
            Step {
                command: WheelCommand::speeds(800, 800),
                record: StepRecord {
                    vmax: *frame.proximity.iter().max().unwrap_or(&0),
                    ..Default::default()
                },
            }
        }
    }

    #[test]
    fn time_cap_ends_a_run_and_collisions_continue_past_their_cap() {
        let world = World::builtin("pen").unwrap();
        let mut sim = Sim::new(&world, 3);
        let settings = TrialSettings {
            limits: RunLimits {
                max_time: Duration::from_secs(60),
                max_collisions: 1,
                ..RunLimits::default()
            },
            ..TrialSettings::default()
        };
        let r = run_stl_trial(&mut Straight, &mut sim, &settings);
        assert_eq!(r.end, TrialEnd::TimeCap);
        assert!(r.t_s >= 60.0 && r.t_s < 60.2, "{r:?}");
        assert_eq!(r.cycles, (r.t_s / 0.192).round() as u64);
        let mut sim = Sim::new(&world, 3);
        let stop = TrialSettings {
            stop_at_collision_cap: true,
            ..settings
        };
        let s = run_stl_trial(&mut Straight, &mut sim, &stop);
        if r.collisions >= 1 {
            assert_eq!(s.end, TrialEnd::CollisionCap);
            assert_eq!(s.collisions, 1);
        }
    }

    #[test]
    fn hdc_trial_is_deterministic() {
        let world = World::builtin("world3").unwrap();
        let cfg = Config::default();
        let settings = TrialSettings {
            limits: RunLimits {
                max_time: Duration::from_secs(120),
                ..RunLimits::default()
            },
            ..TrialSettings::default()
        };
        let run = || {
            let mut sim = Sim::new(&world, 11);
            let mut c = HandDesignedController::new(&cfg, 5);
            run_stl_trial(&mut c, &mut sim, &settings)
        };
        assert_eq!(run(), run());
    }
}
