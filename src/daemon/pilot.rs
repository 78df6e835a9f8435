//! The learning core's controllers as the loop's [`Pilot`]: the AIS controller for SIE, SRL,
//! UIE and URL (with its learned-state snapshot) and the hand-designed controller.

use std::path::Path;

use crate::ais::{AisConfig, IdiotypicNetwork, NetworkSnapshot, System};
use crate::antigen::Perception;
use crate::config::Config;
use crate::controller::{AisController, Controller, HandDesignedController, Step};
use crate::frame::{SensorFrame, SensorRequest};
use crate::observe::Matrices;
use crate::seeds::{SeedsError, SeedsFile};

use super::io::{Pilot, PilotStep};
use super::teleop::{CmdVelSlot, TeleopPilot};
use crate::config::daemon::SystemKind;

/// Why a controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum PilotError {
    /// The seeds file is missing or malformed (the message names file and field).
    #[error(transparent)]
    Seeds(#[from] SeedsError),
    /// The network could not be built from the seeds.
    #[error("{origin}: {message}")]
    Network {
        /// The seeds file (or the system, when unseeded).
        origin: String,
        /// What went wrong.
        message: String,
    },
}

fn to_pilot_step(step: Step) -> PilotStep {
    let r = step.record;
    PilotStep {
        command: step.command,
        found: r.target_found,
        antigen: Some(r.antigen),
        alpha: r.alpha.map(|a| a as u8),
        beta: r.beta.map(|b| b as u8),
        score: r.score,
        p: r.paratope,
        concentration: r.concentrations,
    }
}

/// The AIS controller (SIE, SRL, UIE, URL) as a [`Pilot`].
#[derive(Debug, Clone)]
pub struct AisPilot {
    ctl: AisController,
    ais: AisConfig,
}

impl AisPilot {
    /// Wrap a controller; `ais` is needed to restore a snapshot.
    pub fn new(ctl: AisController, ais: AisConfig) -> Self {
        AisPilot { ctl, ais }
    }

    /// The controller.
    pub fn controller(&self) -> &AisController {
        &self.ctl
    }
}

impl Pilot for AisPilot {
    fn plan(&mut self) -> SensorRequest {
        self.ctl.plan()
    }
    fn wants_camera(&mut self, frame: &SensorFrame) -> bool {
        self.ctl.wants_camera(frame)
    }
    fn step(&mut self, frame: &SensorFrame) -> PilotStep {
        to_pilot_step(self.ctl.step(frame))
    }
    fn target_in_view(&self, frame: &SensorFrame) -> bool {
        self.ctl
            .perception()
            .classify(frame)
            .target
            .is_some_and(|t| t.seen)
    }
    fn begin_run(&mut self) {
        self.ctl.begin_run();
    }
    fn snapshot(&self) -> Result<serde_json::Value, String> {
        let snap = self.ctl.network().snapshot();
        let rows = |name: &str, m: &[Vec<f64>]| -> Result<(), String> {
            for (i, r) in m.iter().enumerate() {
                if let Some((j, x)) = r.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                    return Err(format!("controller.{name}[{i}][{j}] = {x}"));
                }
            }
            Ok(())
        };
        rows("paratope", &snap.paratope)?;
        rows("clones", &snap.clones)?;
        rows("initial_means", std::slice::from_ref(&snap.initial_means))?;
        serde_json::to_value(snap).map_err(|e| format!("controller: {e}"))
    }
    fn restore(&mut self, state: serde_json::Value) -> Result<(), String> {
        let snap: NetworkSnapshot =
            serde_json::from_value(state).map_err(|e| format!("controller: {e}"))?;
        let net = IdiotypicNetwork::restore(self.ais.clone(), &snap)
            .map_err(|e| format!("controller: {e}"))?;
        self.ctl.set_network(net);
        Ok(())
    }
    fn matrices(&self) -> Option<Matrices> {
        let net = self.ctl.network();
        let row_major = |m: &nalgebra::DMatrix<f64>| {
            let mut v = Vec::with_capacity(m.len());
            for r in m.row_iter() {
                v.extend(r.iter().copied());
            }
            v
        };
        Some(Matrices {
            sets: net.sets(),
            antigens: net.antigens(),
            p: row_major(net.paratope()),
            c: row_major(net.concentrations()),
        })
    }
}

/// The hand-designed controller as a [`Pilot`] (no learned state).
#[derive(Debug, Clone)]
pub struct HdcPilot {
    ctl: HandDesignedController,
    perception: Perception,
}

impl HdcPilot {
    /// Wrap a controller built from `cfg`.
    pub fn new(cfg: &Config, seed: u64) -> Self {
        HdcPilot {
            ctl: HandDesignedController::new(cfg, seed),
            perception: Perception::new(cfg.perception.clone()),
        }
    }
}

impl Pilot for HdcPilot {
    fn plan(&mut self) -> SensorRequest {
        self.ctl.plan()
    }
    fn wants_camera(&mut self, frame: &SensorFrame) -> bool {
        self.ctl.wants_camera(frame)
    }
    fn step(&mut self, frame: &SensorFrame) -> PilotStep {
        to_pilot_step(self.ctl.step(frame))
    }
    fn target_in_view(&self, frame: &SensorFrame) -> bool {
        self.perception
            .classify(frame)
            .target
            .is_some_and(|t| t.seen)
    }
    fn begin_run(&mut self) {
        self.ctl.begin_run();
    }
    fn snapshot(&self) -> Result<serde_json::Value, String> {
        Ok(serde_json::Value::Null)
    }
    fn restore(&mut self, _state: serde_json::Value) -> Result<(), String> {
        Ok(())
    }
}

/// Either controller.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
pub enum AnyPilot {
    /// SIE, SRL, UIE, URL.
    Ais(AisPilot),
    /// The hand-designed controller.
    Hdc(HdcPilot),
    /// `--system teleop`: follows ROS 2 `cmd_vel`.
    Teleop(TeleopPilot),
}

impl AnyPilot {
    /// Build the controller for `system`; the seeded systems read `seeds`.
    pub fn build(
        cfg: &Config,
        system: SystemKind,
        seeds: &Path,
        seed: u64,
    ) -> Result<AnyPilot, PilotError> {
        let sys = match system {
            SystemKind::Hdc => return Ok(AnyPilot::Hdc(HdcPilot::new(cfg, seed))),
            SystemKind::Teleop => {
                let d = &cfg.daemon;
                let model = d
                    .endpoint()
                    .map_or(d.robot.unwrap_or_default(), |e| d.robot_model(&e));
                return Ok(AnyPilot::Teleop(TeleopPilot::new(
                    CmdVelSlot::new(),
                    model,
                    std::time::Duration::from_secs_f64(cfg.ros2.cmd_vel_timeout_s),
                )));
            }
            SystemKind::Sie => System::Sie,
            SystemKind::Srl => System::Srl,
            SystemKind::Uie => System::Uie,
            SystemKind::Url => System::Url,
        };
        let file = if system.is_seeded() {
            Some(SeedsFile::load(seeds)?)
        } else {
            None
        };
        let ctl = AisController::for_system(cfg, sys, file.as_ref(), seed).map_err(|e| {
            PilotError::Network {
                origin: if system.is_seeded() {
                    seeds.display().to_string()
                } else {
                    format!("system {}", system.name())
                },
                message: e.to_string(),
            }
        })?;
        Ok(AnyPilot::Ais(AisPilot::new(ctl, cfg.ais.clone())))
    }

    /// The `cmd_vel` slot of the teleoperation pilot (`None` for the other controllers).
    pub fn cmd_vel_slot(&self) -> Option<CmdVelSlot> {
        match self {
            AnyPilot::Teleop(p) => Some(p.slot().clone()),
            _ => None,
        }
    }

    fn inner(&mut self) -> &mut dyn Pilot {
        match self {
            AnyPilot::Ais(p) => p,
            AnyPilot::Hdc(p) => p,
            AnyPilot::Teleop(p) => p,
        }
    }

    fn inner_ref(&self) -> &dyn Pilot {
        match self {
            AnyPilot::Ais(p) => p,
            AnyPilot::Hdc(p) => p,
            AnyPilot::Teleop(p) => p,
        }
    }
}

impl Pilot for AnyPilot {
    fn plan(&mut self) -> SensorRequest {
        self.inner().plan()
    }
    fn wants_camera(&mut self, frame: &SensorFrame) -> bool {
        self.inner().wants_camera(frame)
    }
    fn step(&mut self, frame: &SensorFrame) -> PilotStep {
        self.inner().step(frame)
    }
    fn target_in_view(&self, frame: &SensorFrame) -> bool {
        self.inner_ref().target_in_view(frame)
    }
    fn begin_run(&mut self) {
        self.inner().begin_run();
    }
    fn snapshot(&self) -> Result<serde_json::Value, String> {
        self.inner_ref().snapshot()
    }
    fn restore(&mut self, state: serde_json::Value) -> Result<(), String> {
        self.inner().restore(state)
    }
    fn matrices(&self) -> Option<Matrices> {
        self.inner_ref().matrices()
    }
}
