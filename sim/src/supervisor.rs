//! The supervisor (paper §4.2, §6.4): the trial's bookkeeping that a Webots supervisor
//! would do. It counts physical contacts (rising edges of touching anything) and IR
//! collisions (rising edges of Vmax ≥ 2400, sampled every 192 ms), follows the room the
//! robot is in, watches the finish line (LTL worlds) and the target's reach (STL worlds),
//! and logs the trajectory for pictures. Doors are closed by the stepper when this says the
//! robot has passed them.

use std::time::Duration;

use serde::Serialize;

use crate::epuck::Pose;
use crate::geom::{V2, segments_cross};
use crate::scene::Robot;
use crate::world::World;

/// What the supervisor knows now (paper §4.2, §6.4).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SupervisorStatus {
    /// Run index (see [`crate::Sim::reset_run`]).
    pub run: u32,
    /// Simulated time since the start of the run.
    pub sim_time: Duration,
    /// Doors the robot has passed (they closed behind it).
    pub doors_passed: u32,
    /// Doors in the world.
    pub doors_total: u32,
    /// The robot's centre crossed the finish line (LTL worlds).
    pub finished: bool,
    /// The robot's body came within the target's `reach` (STL worlds).
    pub target_reached: bool,
    /// Gap (m) between the robot's body and the target now, if there is a target.
    pub target_gap: Option<f64>,
    /// Collisions as a robot counts them: rising edges of Vmax ≥ 2400, sampled every 192 ms.
    pub collisions_ir: u32,
    /// Physical contacts (ground truth): rising edges of touching anything.
    pub contacts: u32,
    /// The mission robot's pose.
    pub pose: Pose,
    /// The room the robot is in (last known).
    pub room: Option<usize>,
}

/// One trajectory sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajectoryPoint {
    /// Seconds since the start of the run.
    pub t: f64,
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading as a unit vector `(cos, sin)` (no trigonometry in the loop).
    pub heading: [f64; 2],
}

impl TrajectoryPoint {
    /// The pose (heading in radians).
    pub fn pose(&self) -> Pose {
        Pose {
            x: self.x,
            y: self.y,
            heading: self.heading[1].atan2(self.heading[0]),
        }
    }
}

/// The run's log for pictures.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Trajectory {
    /// The start pose.
    pub start: Pose,
    /// Poses every 192 ms.
    pub points: Vec<TrajectoryPoint>,
    /// Robot centre at each physical contact event.
    pub contacts: Vec<[f64; 2]>,
    /// Robot centre at each IR collision (Vmax ≥ 2400 rising edge).
    pub ir_collisions: Vec<[f64; 2]>,
}

/// The supervisor's state during a run.
#[derive(Debug, Clone, Default)]
pub(crate) struct Supervisor {
    pub(crate) status: SupervisorStatus,
    pub(crate) trajectory: Trajectory,
    /// The room the robot is in (last known).
    pub(crate) room: Option<usize>,
    touching: bool,
    vmax_high: bool,
    /// The finish line's bounding box with a 1 cm margin (a cheap test before the exact one).
    finish_box: Option<(V2, V2)>,
}

impl Supervisor {
    /// The start of run `run` in `world`: counters zeroed, the robot in `room`.
    pub(crate) fn new(world: &World, run: u32, room: Option<usize>, doors: usize) -> Supervisor {
        let finish_box = world.finish.as_ref().map(|f| {
            let (a, b) = (V2::from_arr(f.a), V2::from_arr(f.b));
            let m = V2::new(0.01, 0.01);
            (
                V2::new(a.x.min(b.x), a.y.min(b.y)) - m,
                V2::new(a.x.max(b.x), a.y.max(b.y)) + m,
            )
        });
        Supervisor {
            status: SupervisorStatus {
                run,
                doors_total: doors as u32,
                room,
                ..SupervisorStatus::default()
            },
            room,
            finish_box,
            ..Supervisor::default()
        }
    }

    /// Whether the robot touches something now (at `p`): counts a contact on a rising edge.
    pub(crate) fn contact(&mut self, touching: bool, p: V2) {
        if touching && !self.touching {
            self.status.contacts += 1;
            self.trajectory.contacts.push([p.x, p.y]);
        }
        self.touching = touching;
    }

    /// The robot is at `p`: the room it is in, if any (else the last one stays).
    pub(crate) fn enter_room(&mut self, world: &World, p: V2) {
        if let Some(k) = world.room_of(p) {
            self.room = Some(k);
        }
    }

    /// The robot moved from `prev` to `p`: did it cross the finish line?
    pub(crate) fn finish_line(&mut self, world: &World, prev: V2, p: V2) {
        if let (Some(f), Some((lo, hi))) = (&world.finish, self.finish_box)
            && !self.status.finished
            && p.x >= lo.x
            && p.x <= hi.x
            && p.y >= lo.y
            && p.y <= hi.y
            && segments_cross(prev, p, V2::from_arr(f.a), V2::from_arr(f.b))
        {
            self.status.finished = true;
        }
    }

    /// The gap to the target now: reached once it is within the target's reach.
    pub(crate) fn target(&mut self, world: &World, gap: Option<f64>) {
        if let (Some(t), Some(spec)) = (gap, &world.target)
            && t <= spec.reach
        {
            self.status.target_reached = true;
        }
    }

    /// The control tick's IR reading (at `p`): counts an IR collision on a rising edge of
    /// Vmax ≥ 2400.
    pub(crate) fn ir_sample(&mut self, prox: &[u16; 8], p: V2) {
        let vmax = prox.iter().copied().max().unwrap_or(0);
        let high = vmax >= 2400;
        if high && !self.vmax_high {
            self.status.collisions_ir += 1;
            self.trajectory.ir_collisions.push([p.x, p.y]);
        }
        self.vmax_high = high;
    }

    /// Log robot `r`'s pose, stamped with the clock `time_ns`.
    pub(crate) fn record(&mut self, time_ns: u64, r: &Robot) {
        self.trajectory.points.push(TrajectoryPoint {
            t: time_ns as f64 * 1e-9,
            x: r.p.x,
            y: r.p.y,
            heading: [r.h.x, r.h.y],
        });
    }
}
