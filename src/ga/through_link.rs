//! Evaluation runs through the wire protocol (`--through-link`): the controller talks
//! e-puck1 advanced sercom over an in-memory loopback link to the virtual robot, which
//! drives the simulator, all in tokio's paused (virtual) time.
//!
//! The cycle is the same as on the direct path (the control cycle of [`crate::controller`]): `sense(plan)`, a
//! follow-up camera exchange when the IR shows no obstacle, `step`, `actuate` (set-speed
//! written at once, without the terminator), then sleep until the next 192 ms tick. The
//! virtual robot advances the body by the tokio time elapsed before each command it executes
//! (decision 4), so the body sees exactly the direct path's sequence of `advance`s and
//! sensor reads, and the seeds come out bit-identical — the proof that the link is
//! transparent.
//!
//! Alignment: the session's connect handshake (drain until silence, `V`, `J`, stop) takes
//! virtual time and drives the body; once it is done, one proximity exchange pins the
//! virtual robot's clock to "now", the body is replaced by a fresh simulator of the same
//! seed, and the first control cycle starts at that same instant.

use std::time::Duration;

use epuck_sim::{Sim, World};

use crate::antibody::AntibodyLimits;
use crate::controller::Controller;
use crate::frame::{RobotModel, SensorRequest};
use crate::link::{LinkConfig, Session};
use crate::proto::Protocol;
use crate::virtual_robot::{self, Options, SharedBody, VirtualRobot};

use super::knobs::GaKnobs;
use super::ltl::{LtlController, Robot};
use super::run::{EvalConfig, RunReport};

/// Evaluate `robot` through the link (see the module docs). Same arguments and, for the
/// same seeds, the same report as the direct path (`evaluation::evaluate_direct`).
pub fn evaluate_through_link(
    robot: &Robot,
    world: &World,
    cfg: &EvalConfig,
    limits: AntibodyLimits,
    knobs: &GaKnobs,
    sim_seed: u64,
    ctl_seed: u64,
) -> Result<RunReport, String> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .start_paused(true)
        .build()
        .map_err(|e| format!("cannot start a tokio runtime: {e}"))?;
    rt.block_on(run(robot, world, cfg, limits, knobs, sim_seed, ctl_seed))
}

async fn run(
    robot: &Robot,
    world: &World,
    cfg: &EvalConfig,
    limits: AntibodyLimits,
    knobs: &GaKnobs,
    sim_seed: u64,
    ctl_seed: u64,
) -> Result<RunReport, String> {
    let model = RobotModel::Epuck1;
    if cfg.ltl.model != model {
        return Err(format!(
            "--through-link runs an e-puck1 over advanced sercom; eval.ltl.model is {:?}",
            cfg.ltl.model
        ));
    }
    let mut sim_cfg = cfg.sim;
    sim_cfg.record_trajectory = false;
    let body = SharedBody::new(Sim::with_config(world, sim_seed, sim_cfg));
    let vr = VirtualRobot::new(body.clone(), model, Protocol::Sercom, Options::default());
    let connector = virtual_robot::loopback(virtual_robot::shared(vr), |s| s);
    let link_cfg = LinkConfig {
        camera_width: cfg.camera.width,
        camera_height: cfg.camera.height,
        camera_fov_rad: cfg.camera.fov_rad,
        ..LinkConfig::default()
    };
    let link = |e: crate::link::LinkError| format!("link: {e}");
    let mut session = Session::open(connector, model, Protocol::Sercom, &link_cfg)
        .await
        .map_err(link)?;
    let g = session.camera_geometry();
    if (g.width, g.height, g.fov_rad()) != (cfg.camera.width, cfg.camera.height, cfg.camera.fov_rad)
    {
        return Err(format!(
            "the robot's camera is {}x{} over {} rad (J,{},{},{},{}) but the evaluation expects {}x{} over {} rad",
            g.width,
            g.height,
            g.fov_rad(),
            g.mode,
            g.width,
            g.height,
            g.zoom,
            cfg.camera.width,
            cfg.camera.height,
            cfg.camera.fov_rad
        ));
    }
    // Align the virtual robot's clock with now, then start the run on a fresh body.
    session
        .sense(SensorRequest::PROXIMITY)
        .await
        .map_err(link)?;
    body.with(|b| *b = Sim::with_config(world, sim_seed, sim_cfg));

    let mut ctl = LtlController::new(robot, &cfg.ltl, limits, knobs, ctl_seed);
    let limit = Duration::from_secs_f64(knobs.time_limit_s);
    let start = tokio::time::Instant::now();
    let mut k: u32 = 0;
    loop {
        // The sense catches the body up to this tick; then the supervisor is read exactly
        // where the direct path reads it (reads never change the trajectory).
        let mut frame = session.sense(ctl.plan()).await.map_err(link)?;
        let st = body.with(|b| b.supervisor());
        if st.finished || st.sim_time >= limit {
            break;
        }
        if frame.image.is_none() && ctl.wants_camera(&frame) {
            let follow = session.sense(SensorRequest::CAMERA).await.map_err(link)?;
            frame.image = follow.image;
            frame.image_captured_at = follow.image_captured_at;
        }
        let step = ctl.step(&frame);
        session.actuate(step.command).await.map_err(link)?;
        k += 1;
        tokio::time::sleep_until(start + epuck_sim::CONTROL_PERIOD * k).await;
    }
    let st = body.with(|b| b.supervisor());
    session.close().await.map_err(link)?;
    Ok(RunReport::at_end(ctl, &st, cfg.collisions))
}
