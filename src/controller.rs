//! Controllers: the trait every controller implements, the AIS controller (§5) and the
//! hand-designed controller (§3, §6.5), and the one control cycle that the daemon, the GA and the
//! experiments all run, as a plain synchronous helper ([`run_cycle`]).
//!
//! One cycle:
//!
//! ```text
//! req   = controller.plan()          // proximity, + camera when the previous antigen was a target type
//! frame = sense(req)
//! if frame.image.is_none() && controller.wants_camera(&frame) {      // no obstacle (§4.2)
//!     frame.image = sense(SensorRequest::CAMERA).image
//! }
//! step  = controller.step(&frame)    // wheel command + telemetry record
//! actuate(step.command)             // applied at once, not at the next cycle
//! ```
//!
//! On the serial protocols `actuate` writes the set-speed command without the 0x00
//! terminator (e-puck1 `BC l l r r`, e-puck2 `F7 <19 bytes>`): the firmware runs each binary
//! command as soon as it is parsed and waits for the 0x00 only to send replies, so the speed
//! applies at once and the next cycle's sense request (`B2 [B7] 00` / `F8 00`) completes the
//! batch — 8 bytes out and 109 in per paper-style e-puck1 cycle, with no extra cycle of
//! actuation latency.
//!
//! The AIS controller's step: perceive the antigen; score the change from the previous
//! antigen (Table 4 STL column) and give it to the antibody that acted; the §5.3 counters;
//! select α / β (§5.2); run β's behaviour; the stop test (§6.4) — when it fires the command
//! is [`WheelCommand::STOP`] and [`StepRecord::target_found`] is set.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::ais::{AisError, Feedback, IdiotypicNetwork, System};
use crate::antibody::{Antibody, StaticTurnMode};
use crate::antigen::{Percept, Perception, StopTest, Zone};
use crate::config::Config;
use crate::frame::{SensorFrame, SensorRequest, WheelCommand};
use crate::hdc::HdcPolicy;
use crate::rl::{Phase, RlScorer};
use crate::seeds::SeedsFile;

/// The antibody that received an RL score this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScoredAntibody {
    /// Its set.
    pub set: usize,
    /// Its antigen.
    pub antigen: u8,
}

/// Telemetry of one step.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StepRecord {
    /// Antigen code of this reading.
    pub antigen: u8,
    /// IR sensor with the highest reading.
    pub imax: u8,
    /// Its value.
    pub vmax: u16,
    /// Blue pixels in the frame (when the camera was read).
    pub blue_px: Option<u32>,
    /// Target zone (when seen).
    pub zone: Option<Zone>,
    /// First-stage winner α (AIS only).
    pub alpha: Option<usize>,
    /// Third-stage winner β, the set that acts (AIS only).
    pub beta: Option<usize>,
    /// The antibody scored this step (the one that acted in the previous step).
    pub scored: Option<ScoredAntibody>,
    /// Its RL score.
    pub score: Option<f64>,
    /// α ≠ β.
    pub idiotypic_difference: bool,
    /// A §5.3 penalty was applied.
    pub penalised: bool,
    /// Antibodies replaced (unseeded systems).
    pub replaced: u32,
    /// The behaviour that ran.
    pub antibody: Option<Antibody>,
    /// `P_im` of this antigen for every set (AIS only).
    pub paratope: Vec<f64>,
    /// `C_im` of this antigen for every set (AIS only).
    pub concentrations: Vec<f64>,
    /// The stop test fired: the target is found and the command is a stop.
    pub target_found: bool,
}

/// What a controller does with one sensor frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Apply now.
    pub command: WheelCommand,
    /// Telemetry.
    pub record: StepRecord,
}

/// Every controller (the control cycle of [`crate::controller`]).
pub trait Controller {
    /// What to read in this cycle's first exchange.
    fn plan(&self) -> SensorRequest;
    /// Whether the camera is needed for this frame (no obstacle, §4.2).
    fn wants_camera(&self, frame: &SensorFrame) -> bool;
    /// Decide on one frame.
    fn step(&mut self, frame: &SensorFrame) -> Step;
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn plan(&self) -> SensorRequest {
        (**self).plan()
    }
    fn wants_camera(&self, frame: &SensorFrame) -> bool {
        (**self).wants_camera(frame)
    }
    fn step(&mut self, frame: &SensorFrame) -> Step {
        (**self).step(frame)
    }
}

/// Run one control cycle against a synchronous sensor source and actuator (the GA's direct
/// path, tests).
pub fn run_cycle<C, S, A>(controller: &mut C, mut sense: S, mut actuate: A) -> Step
where
    C: Controller + ?Sized,
    S: FnMut(SensorRequest) -> SensorFrame,
    A: FnMut(WheelCommand),
{
    let mut frame = sense(controller.plan());
    if frame.image.is_none() && controller.wants_camera(&frame) {
        let follow = sense(SensorRequest::CAMERA);
        frame.image = follow.image;
        frame.image_captured_at = follow.image_captured_at;
    }
    let step = controller.step(&frame);
    actuate(step.command);
    step
}

/// A synchronous robot (or simulated body) for [`run_cycle_io`]: one object for both
/// directions, so sensing and actuation can share mutable state.
pub trait CycleIo {
    /// One exchange: read what `req` asks for.
    fn sense(&mut self, req: SensorRequest) -> SensorFrame;
    /// Apply a wheel command now.
    fn actuate(&mut self, command: WheelCommand);
}

/// [`run_cycle`] against a [`CycleIo`].
pub fn run_cycle_io<C, I>(controller: &mut C, io: &mut I) -> Step
where
    C: Controller + ?Sized,
    I: CycleIo + ?Sized,
{
    let mut frame = io.sense(controller.plan());
    if frame.image.is_none() && controller.wants_camera(&frame) {
        let follow = io.sense(SensorRequest::CAMERA);
        frame.image = follow.image;
        frame.image_captured_at = follow.image_captured_at;
    }
    let step = controller.step(&frame);
    io.actuate(step.command);
    step
}

/// [`run_cycle`] with fallible I/O: the first error ends the cycle (no step taken after a
/// failed read).
pub fn try_run_cycle<C, E, S, A>(
    controller: &mut C,
    mut sense: S,
    mut actuate: A,
) -> Result<Step, E>
where
    C: Controller + ?Sized,
    S: FnMut(SensorRequest) -> Result<SensorFrame, E>,
    A: FnMut(WheelCommand) -> Result<(), E>,
{
    let mut frame = sense(controller.plan())?;
    if frame.image.is_none() && controller.wants_camera(&frame) {
        let follow = sense(SensorRequest::CAMERA)?;
        frame.image = follow.image;
        frame.image_captured_at = follow.image_captured_at;
    }
    let step = controller.step(&frame);
    actuate(step.command)?;
    Ok(step)
}

/// Idiotypic difference rate bookkeeping: share of steps with α ≠ β.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DifferenceRate {
    /// Selections counted.
    pub steps: u64,
    /// Of which α ≠ β.
    pub differences: u64,
}

impl DifferenceRate {
    /// Count one selection.
    pub fn record(&mut self, difference: bool) {
        self.steps += 1;
        self.differences += u64::from(difference);
    }

    /// differences / steps, `None` before the first step.
    pub fn rate(&self) -> Option<f64> {
        (self.steps > 0).then(|| self.differences as f64 / self.steps as f64)
    }
}

fn plan_after(prev: Option<&Percept>) -> SensorRequest {
    match prev {
        Some(p) if p.is_obstacle() => SensorRequest::PROXIMITY,
        _ => SensorRequest::PROXIMITY_CAMERA,
    }
}

/// The AIS controller: perception, the STL scorer, the idiotypic network and its own RNG.
#[derive(Debug, Clone)]
pub struct AisController {
    perception: Perception,
    scorer: RlScorer,
    network: IdiotypicNetwork,
    rng: ChaCha8Rng,
    static_turn: StaticTurnMode,
    speed_scale: f64,
    stop: StopTest,
    prev: Option<(Percept, usize)>,
    run: DifferenceRate,
    total: DifferenceRate,
}

impl AisController {
    /// A controller around an existing network, with a ChaCha8 RNG seeded from `seed`.
    pub fn new(cfg: &Config, network: IdiotypicNetwork, seed: u64) -> AisController {
        Self::with_rng(cfg, network, ChaCha8Rng::seed_from_u64(seed))
    }

    /// A controller around an existing network and RNG (e.g. the one that built it).
    pub fn with_rng(cfg: &Config, network: IdiotypicNetwork, rng: ChaCha8Rng) -> AisController {
        let mut pcfg = cfg.perception.clone();
        pcfg.antigens = network.scheme();
        AisController {
            stop: StopTest::new(&pcfg),
            perception: Perception::new(pcfg),
            scorer: RlScorer::new(cfg.rl.clone(), Phase::Stl),
            network,
            rng,
            static_turn: cfg.antibody.static_turn,
            speed_scale: cfg.antibody.speed_scale,
            prev: None,
            run: DifferenceRate::default(),
            total: DifferenceRate::default(),
        }
    }

    /// Build the network for `system` (seeded from `seeds` for SIE/SRL, random for UIE/URL)
    /// with one RNG seeded from `seed` used for initialisation and then for the run.
    pub fn for_system(
        cfg: &Config,
        system: System,
        seeds: Option<&SeedsFile>,
        seed: u64,
    ) -> Result<AisController, AisError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let net = if system.seeded() {
            let seeds = seeds.ok_or_else(|| {
                AisError::Seeds(format!("system {} needs a seeds file", system.name()))
            })?;
            IdiotypicNetwork::seeded(
                cfg.ais.clone(),
                system,
                seeds,
                cfg.antibody.limits,
                &mut rng,
            )?
        } else {
            IdiotypicNetwork::unseeded(
                cfg.ais.clone(),
                system,
                cfg.perception.antigens,
                cfg.antibody.limits,
                &mut rng,
            )?
        };
        Ok(Self::with_rng(cfg, net, rng))
    }

    /// The network.
    pub fn network(&self) -> &IdiotypicNetwork {
        &self.network
    }

    /// Replace the network (e.g. restored from `--state`), keeping the RNG.
    pub fn set_network(&mut self, network: IdiotypicNetwork) {
        self.network = network;
        self.prev = None;
    }

    /// The perception front end.
    pub fn perception(&self) -> &Perception {
        &self.perception
    }

    /// Start a new run keeping what the network learned: forgets the previous percept, the
    /// stop test, the RL tallies and the per-run difference rate.
    pub fn begin_run(&mut self) {
        self.prev = None;
        self.stop.reset();
        self.scorer.reset();
        self.run = DifferenceRate::default();
    }

    /// Idiotypic difference rate of the current run.
    pub fn run_difference_rate(&self) -> DifferenceRate {
        self.run
    }

    /// Idiotypic difference rate since the controller was built.
    pub fn difference_rate(&self) -> DifferenceRate {
        self.total
    }

    /// True once the stop test has fired in this run.
    pub fn target_found(&self) -> bool {
        self.stop.found()
    }
}

impl Controller for AisController {
    fn plan(&self) -> SensorRequest {
        plan_after(self.prev.as_ref().map(|(p, _)| p))
    }

    fn wants_camera(&self, frame: &SensorFrame) -> bool {
        self.perception.needs_camera(&frame.proximity)
    }

    fn step(&mut self, frame: &SensorFrame) -> Step {
        let percept = self.perception.classify(frame);
        let m = usize::from(percept.antigen);
        let feedback = self.prev.map(|(pp, set)| Feedback {
            set,
            antigen: usize::from(pp.antigen),
            score: self.scorer.score(&pp, &percept),
        });
        let out = self.network.cycle(feedback, m, &mut self.rng);
        let sel = out.selection;
        let acting = sel.acting();
        let antibody = *self.network.antibody(acting, m);
        let mut command = antibody
            .wheel_speeds(&percept, self.static_turn, &mut self.rng)
            .command(self.speed_scale);
        let found = self.stop.update_percept(&percept);
        if found {
            command = WheelCommand::STOP;
        }
        self.run.record(sel.is_difference());
        self.total.record(sel.is_difference());
        self.prev = Some((percept, acting));
        let record = StepRecord {
            antigen: percept.antigen,
            imax: percept.imax,
            vmax: percept.vmax,
            blue_px: percept.target.map(|t| t.blue_px),
            zone: percept.zone(),
            alpha: Some(sel.alpha),
            beta: Some(sel.beta),
            scored: feedback.map(|f| ScoredAntibody {
                set: f.set,
                antigen: f.antigen as u8,
            }),
            score: feedback.map(|f| f.score),
            idiotypic_difference: sel.is_difference(),
            penalised: out.penalised,
            replaced: out.replaced,
            antibody: Some(antibody),
            paratope: self.network.paratope_of(m),
            concentrations: self.network.concentrations_of(m),
            target_found: found,
        };
        Step { command, record }
    }
}

/// The hand-designed controller (§3, §6.5; docs/algorithm.md §7), with its own RNG.
#[derive(Debug, Clone)]
pub struct HandDesignedController {
    perception: Perception,
    policy: HdcPolicy,
    rng: ChaCha8Rng,
    speed_scale: f64,
    stop: StopTest,
    prev: Option<Percept>,
}

impl HandDesignedController {
    /// An HDC with the `[perception]`, `[antibody]` and `[hdc]` knobs of `cfg` and a ChaCha8
    /// RNG seeded from `seed`.
    pub fn new(cfg: &Config, seed: u64) -> HandDesignedController {
        HandDesignedController {
            perception: Perception::new(cfg.perception.clone()),
            policy: HdcPolicy::new(cfg.hdc.clone()),
            rng: ChaCha8Rng::seed_from_u64(seed),
            speed_scale: cfg.antibody.speed_scale,
            stop: StopTest::new(&cfg.perception),
            prev: None,
        }
    }

    /// Start a new run.
    pub fn begin_run(&mut self) {
        self.prev = None;
        self.stop.reset();
        self.policy.reset();
    }

    /// True once the stop test has fired in this run.
    pub fn target_found(&self) -> bool {
        self.stop.found()
    }
}

impl Controller for HandDesignedController {
    fn plan(&self) -> SensorRequest {
        plan_after(self.prev.as_ref())
    }

    fn wants_camera(&self, frame: &SensorFrame) -> bool {
        self.perception.needs_camera(&frame.proximity)
    }

    fn step(&mut self, frame: &SensorFrame) -> Step {
        let percept = self.perception.classify(frame);
        let antibody = self.policy.behaviour(&percept);
        let mut command = antibody
            .wheel_speeds(&percept, HdcPolicy::STATIC_TURN, &mut self.rng)
            .command(self.speed_scale);
        let found = self.stop.update_percept(&percept);
        if found {
            command = WheelCommand::STOP;
        }
        self.prev = Some(percept);
        Step {
            command,
            record: StepRecord {
                antigen: percept.antigen,
                imax: percept.imax,
                vmax: percept.vmax,
                blue_px: percept.target.map(|t| t.blue_px),
                zone: percept.zone(),
                antibody: Some(antibody),
                target_found: found,
                ..Default::default()
            },
        }
    }
}

/// The five controllers of the STL experiments (§6.4, §6.5): the four AIS systems and the
/// hand-designed controller. Parses from `sie`, `srl`, `uie`, `url`, `hdc`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Seeded, idiotypic effects.
    Sie,
    /// Seeded, RL only.
    Srl,
    /// Unseeded, idiotypic effects.
    Uie,
    /// Unseeded, RL only.
    Url,
    /// Hand-designed controller.
    Hdc,
}

impl ControllerKind {
    /// The AIS system, or `None` for the HDC.
    pub const fn system(self) -> Option<System> {
        match self {
            ControllerKind::Sie => Some(System::Sie),
            ControllerKind::Srl => Some(System::Srl),
            ControllerKind::Uie => Some(System::Uie),
            ControllerKind::Url => Some(System::Url),
            ControllerKind::Hdc => None,
        }
    }

    /// Needs a seeds file.
    pub const fn needs_seeds(self) -> bool {
        matches!(self, ControllerKind::Sie | ControllerKind::Srl)
    }

    /// Lower-case name.
    pub const fn name(self) -> &'static str {
        match self {
            ControllerKind::Sie => "sie",
            ControllerKind::Srl => "srl",
            ControllerKind::Uie => "uie",
            ControllerKind::Url => "url",
            ControllerKind::Hdc => "hdc",
        }
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "sie" => Ok(ControllerKind::Sie),
            "srl" => Ok(ControllerKind::Srl),
            "uie" => Ok(ControllerKind::Uie),
            "url" => Ok(ControllerKind::Url),
            "hdc" => Ok(ControllerKind::Hdc),
            _ => Err(format!(
                "unknown controller {s:?}: expected sie, srl, uie, url or hdc"
            )),
        }
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Any of the five controllers behind one type (for the daemon and the experiments).
#[derive(Debug, Clone)]
pub enum AnyController {
    /// One of the AIS systems.
    Ais(Box<AisController>),
    /// The hand-designed controller.
    Hdc(Box<HandDesignedController>),
}

impl AnyController {
    /// Build `kind` with an RNG seeded from `seed`; SIE and SRL need `seeds`.
    pub fn new(
        cfg: &Config,
        kind: ControllerKind,
        seeds: Option<&SeedsFile>,
        seed: u64,
    ) -> Result<AnyController, AisError> {
        Ok(match kind.system() {
            Some(system) => AnyController::Ais(Box::new(AisController::for_system(
                cfg, system, seeds, seed,
            )?)),
            None => AnyController::Hdc(Box::new(HandDesignedController::new(cfg, seed))),
        })
    }

    /// Start a new run, keeping what was learned.
    pub fn begin_run(&mut self) {
        match self {
            AnyController::Ais(c) => c.begin_run(),
            AnyController::Hdc(c) => c.begin_run(),
        }
    }

    /// True once the stop test fired in this run.
    pub fn target_found(&self) -> bool {
        match self {
            AnyController::Ais(c) => c.target_found(),
            AnyController::Hdc(c) => c.target_found(),
        }
    }

    /// The AIS controller, if this is one.
    pub fn ais(&self) -> Option<&AisController> {
        match self {
            AnyController::Ais(c) => Some(c),
            AnyController::Hdc(_) => None,
        }
    }

    /// The AIS controller, mutably, if this is one.
    pub fn ais_mut(&mut self) -> Option<&mut AisController> {
        match self {
            AnyController::Ais(c) => Some(c),
            AnyController::Hdc(_) => None,
        }
    }

    /// Idiotypic difference rate of the current run (zero steps for the HDC).
    pub fn run_difference_rate(&self) -> DifferenceRate {
        self.ais()
            .map_or_else(DifferenceRate::default, |c| c.run_difference_rate())
    }
}

impl Controller for AnyController {
    fn plan(&self) -> SensorRequest {
        match self {
            AnyController::Ais(c) => c.plan(),
            AnyController::Hdc(c) => c.plan(),
        }
    }
    fn wants_camera(&self, frame: &SensorFrame) -> bool {
        match self {
            AnyController::Ais(c) => c.wants_camera(frame),
            AnyController::Hdc(c) => c.wants_camera(frame),
        }
    }
    fn step(&mut self, frame: &SensorFrame) -> Step {
        match self {
            AnyController::Ais(c) => c.step(frame),
            AnyController::Hdc(c) => c.step(frame),
        }
    }
}
