//! The simulator as the daemon's [`Arena`]: its clock times the runs and its supervisor
//! re-places robot, target and obstacles between runs (§6.4).

use std::time::Duration;

use epuck_sim::sim::Static;
use epuck_sim::{Body, Sim};

use crate::observe::{ArenaPose, Planar};

use super::engine::Arena;
use crate::virtual_robot::SharedBody;

/// A [`Sim`] shared with the virtual robot, numbered by run.
#[derive(Debug, Clone)]
pub struct SimArena {
    body: SharedBody<Sim>,
    run: u32,
    t0: Duration,
}

impl SimArena {
    /// Put the simulator at layout `run` (0-based: the daemon's run `run + 1`).
    pub fn new(body: SharedBody<Sim>, run: u32) -> Self {
        body.lock().reset_run(run);
        SimArena {
            body,
            run,
            t0: Duration::ZERO,
        }
    }

    /// The shared simulator.
    pub fn body(&self) -> &SharedBody<Sim> {
        &self.body
    }
}

impl Arena for SimArena {
    fn run_time(&self) -> Duration {
        self.body.sim_time().saturating_sub(self.t0)
    }

    fn begin_run(&mut self) {
        // Connecting (drain, probe) takes simulated time too; the run starts now.
        self.t0 = self.body.sim_time();
    }

    fn next_run(&mut self) {
        self.run += 1;
        self.body.lock().reset_run(self.run);
    }

    fn contacts(&self) -> Option<u32> {
        Some(self.body.lock().supervisor().contacts)
    }

    fn pose(&self) -> Option<ArenaPose> {
        let sim = self.body.lock();
        let planar = |p: epuck_sim::Pose| Planar {
            x: p.x,
            y: p.y,
            heading: p.heading,
        };
        Some(ArenaPose {
            robot: planar(sim.pose()),
            wanderers: sim.wanderer_poses().into_iter().map(planar).collect(),
        })
    }

    fn statics(&self) -> Option<Vec<Static>> {
        Some(self.body.lock().statics().to_vec())
    }
}
