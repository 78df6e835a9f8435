//! The simulator ([`Sim`]): the stepper on top of the crate's models. It owns one run's
//! scene, advances it in fixed 24 ms substeps on the chosen backend (kinematic arcs with
//! exact push-out, `kinematics.rs` and `contacts.rs`, or rapier,
//! [`crate::physics`]), runs the wanderers' controllers and samples the sensors every
//! 192 ms (paper §4.2), and keeps the supervisor's bookkeeping ([`crate::supervisor`]).
//! It implements [`Body`], the virtual robot's view of a simulated e-puck.
//!
//! The shared types live below it and are re-exported here for the paths the workspace
//! uses (`epuck_sim::sim::{BODY_RADIUS, Static, StaticKind, …}`).

use std::time::Duration;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::body::Body;
use crate::camera::Camera;
use crate::contacts::PEN_TOL;
use crate::controller::{Mission, WanderAvoid};
use crate::geom::{Geom, V2};
use crate::ir::{IrNoise, ray_dirs};
use crate::kinematics::ArcCache;
#[cfg(feature = "rapier")]
use crate::physics::Physics;
#[cfg(feature = "rapier")]
use crate::rapier_step::RapierScratch;
#[cfg(feature = "rapier")]
use crate::rapier_world::RapierWorld;
use crate::scene::{Robot, Scene, fixed_statics, heading_or_random};
use crate::world::{Rect, ShapeKind, World, object_dynamics};

pub use crate::config::{MAX_SPEED_LIMIT, SimConfig};
pub use crate::epuck::{
    AXLE, BODY_RADIUS, CONTACT_EPS, CONTROL_PERIOD, EPUCK_COLOUR, Pose, RAD_PER_STEP,
    RAD_PER_WEBOTS_UNIT, SUBSTEP, SUBSTEPS_PER_TICK, SpeedUnit, WHEEL_RADIUS, rgb565,
};
pub use crate::scene::{Static, StaticKind};
pub use crate::supervisor::{SupervisorStatus, Trajectory, TrajectoryPoint};

use crate::epuck::SUBSTEP_NS;
use crate::supervisor::Supervisor;

/// A wandering robot's controller.
#[derive(Debug, Clone)]
struct Wanderer {
    ctrl: WanderAvoid,
    follow: bool,
}

/// Stream ids for the seeded ChaCha8 generators (one per purpose and run).
const STREAM_PLACE: u64 = 1;
const STREAM_WANDER: u64 = 2;
const STREAM_NOISE: u64 = 4; // and 5 for reads between control ticks

/// The simulator of one world with one mission robot (robot 0), implementing [`Body`].
#[derive(Debug, Clone)]
pub struct Sim {
    world: World,
    cfg: SimConfig,
    seed: u64,
    run: u32,
    scene: Scene,
    doors: Vec<usize>,
    target: Option<usize>,
    wanderers: Vec<Wanderer>,
    wander_rng: ChaCha8Rng,
    noise: IrNoise,
    time_ns: u64,
    substeps: u64,
    ir_cache: Option<(u64, [u16; 8])>,
    ir_dirs: Vec<(V2, V2)>,
    camera: Camera,
    /// The arcs of the wheel speeds seen so far (all robots share one unit).
    arcs: ArcCache,
    sup: Supervisor,
    /// The rapier world of this run (rapier backend only).
    #[cfg(feature = "rapier")]
    rapier: Option<Box<RapierWorld>>,
    #[cfg(feature = "rapier")]
    rapier_scratch: RapierScratch,
    /// Substeps on rapier's solver and in free flight, over the simulator's life.
    rapier_counts: (u64, u64),
}

impl Sim {
    /// A simulator of `world` with the default [`SimConfig`], at run 0.
    pub fn new(world: &World, seed: u64) -> Sim {
        Sim::with_config(world, seed, SimConfig::default())
    }

    /// A simulator of `world` with `cfg`, at run 0. All randomness (placement, wanderers,
    /// IR noise) comes from ChaCha8 generators seeded with `seed`.
    pub fn with_config(world: &World, seed: u64, cfg: SimConfig) -> Sim {
        let rng = ChaCha8Rng::seed_from_u64(seed);
        let rays = usize::from(cfg.ir_rays.max(1));
        let mut sim = Sim {
            world: world.clone(),
            cfg,
            seed,
            run: 0,
            scene: Scene::default(),
            doors: Vec::new(),
            target: None,
            wanderers: Vec::new(),
            wander_rng: rng.clone(),
            noise: IrNoise::new(rng),
            time_ns: 0,
            substeps: 0,
            ir_cache: None,
            ir_dirs: ray_dirs(rays, cfg.ir_aperture_rad),
            camera: Camera::default(),
            arcs: ArcCache::default(),
            sup: Supervisor::default(),
            #[cfg(feature = "rapier")]
            rapier: None,
            #[cfg(feature = "rapier")]
            rapier_scratch: (Vec::new(), Vec::new(), Vec::new()),
            rapier_counts: (0, 0),
        };
        sim.reset_run(0);
        sim
    }

    fn rng_for(&self, run: u32, purpose: u64) -> ChaCha8Rng {
        let mut r = ChaCha8Rng::seed_from_u64(self.seed);
        r.set_stream(u64::from(run) << 8 | purpose);
        r
    }

    /// Start run `run`: the robot back at the start (or a new random start), the target,
    /// random obstacles and wanderers re-placed, doors open, time and counters zeroed, wheels
    /// stopped. The layout depends only on the seed and `run`. The step counters carry on.
    pub fn reset_run(&mut self, run: u32) {
        let steps = self.scene.robots.first().map(|r| r.steps_milli);
        self.run = run;
        self.time_ns = 0;
        self.substeps = 0;
        self.ir_cache = None;
        self.wander_rng = self.rng_for(run, STREAM_WANDER);
        self.noise = IrNoise::new(self.rng_for(run, STREAM_NOISE));
        let mut rng = self.rng_for(run, STREAM_PLACE);
        let physics = self.cfg.physics;
        let (statics, doors) = fixed_statics(&self.world, physics);
        self.scene.statics = statics;
        self.doors = doors;
        self.scene.robots.clear();
        self.target = None;
        let w = &self.world;
        let clearance = w.clearance;
        // The mission robot.
        let rs = w.robot.clone();
        let p = match (rs.at, rs.region) {
            (Some(p), _) => V2::from_arr(p),
            (None, Some(r)) => self.scene.free_spot(&mut rng, &r, BODY_RADIUS, clearance),
            (None, None) => V2::default(),
        };
        let heading = heading_or_random(rs.heading_deg, &mut rng);
        let mut robot = Robot::new(p, heading);
        if let Some(s) = steps {
            robot.steps_milli = s;
        }
        self.scene.robots.push(robot);
        // The target.
        if let Some(t) = self.world.target.clone() {
            let half = t.size / 2.0;
            let c = match (t.at, t.region) {
                (Some(p), _) => V2::from_arr(p),
                (None, Some(r)) => self.scene.free_spot(
                    &mut rng,
                    &r,
                    half * std::f64::consts::SQRT_2,
                    clearance * 4.0,
                ),
                (None, None) => V2::default(),
            };
            let g = match t.shape {
                ShapeKind::Box => Geom::Box {
                    c,
                    half: V2::new(half, half),
                    rot: V2::new(1.0, 0.0),
                },
                ShapeKind::Cylinder => Geom::Circle { c, r: half },
            };
            self.target = Some(self.scene.statics.len());
            let d = object_dynamics(
                t.movable,
                t.mass,
                t.density,
                t.friction,
                t.floor_friction,
                &g,
                t.height,
            );
            self.scene.statics.push(
                Static::new(g, t.colour, t.height, StaticKind::Target).with_dynamics(d, physics),
            );
        }
        // Random obstacles.
        for ro in self.world.random_obstacles.clone() {
            for _ in 0..ro.count {
                let size = if ro.size[0] < ro.size[1] {
                    rng.random_range(ro.size[0]..=ro.size[1])
                } else {
                    ro.size[0]
                };
                let half = size / 2.0;
                let bound = match ro.shape {
                    ShapeKind::Box => half * std::f64::consts::SQRT_2,
                    ShapeKind::Cylinder => half,
                };
                let angle = rng.random_range(0.0..std::f64::consts::FRAC_PI_2);
                let Some(c) =
                    self.scene
                        .try_free_spot(&mut rng, &ro.region, bound, clearance * 2.0)
                else {
                    continue;
                };
                let g = match ro.shape {
                    ShapeKind::Box => Geom::Box {
                        c,
                        half: V2::new(half, half),
                        rot: V2::from_angle(angle),
                    },
                    ShapeKind::Cylinder => Geom::Circle { c, r: half },
                };
                let d = object_dynamics(
                    ro.movable,
                    ro.mass,
                    ro.density,
                    ro.friction,
                    ro.floor_friction,
                    &g,
                    ro.height,
                );
                self.scene.statics.push(
                    Static::new(g, ro.colour, ro.height, StaticKind::Obstacle)
                        .with_dynamics(d, physics),
                );
            }
        }
        // Wanderers.
        self.wanderers.clear();
        let room = self.world.room_of(self.scene.robots[0].p);
        for ws in self.world.wanderers.clone() {
            let region = match (ws.at, ws.region) {
                (Some(p), _) => Some(Rect { min: p, max: p }),
                (None, Some(r)) => Some(r),
                (None, None) => room.map(|k| self.world.rooms[k].rect()),
            };
            let p = match (ws.at, region) {
                (Some(p), _) if self.scene.spot_is_free(V2::from_arr(p), BODY_RADIUS, 0.0) => {
                    Some(V2::from_arr(p))
                }
                (_, Some(r)) => {
                    self.scene
                        .try_free_spot(&mut rng, &r, BODY_RADIUS, clearance * 2.0)
                }
                _ => None,
            };
            let heading = heading_or_random(ws.heading_deg, &mut rng);
            if let Some(p) = p {
                self.scene.robots.push(Robot::new(p, heading));
                self.wanderers.push(Wanderer {
                    ctrl: WanderAvoid::new(ws.speed),
                    follow: ws.follow_robot,
                });
            }
        }
        self.scene.index_statics();
        #[cfg(feature = "rapier")]
        {
            self.rapier = (physics == Physics::Rapier)
                .then(|| Box::new(self.scene.build_rapier(self.world.dynamics)));
        }
        for i in 0..self.scene.robots.len() {
            self.scene.recompute_gap(i);
        }
        self.sup = Supervisor::new(&self.world, run, room, self.doors.len());
        self.sup.status.target_gap = self.target_gap();
        self.sup.status.pose = self.pose();
        self.sup.trajectory.start = self.pose();
        self.record_point();
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The current run's static shapes (walls, obstacles, markers, doors, target).
    pub fn statics(&self) -> &[Static] {
        &self.scene.statics
    }

    /// Poses of the other robots (wanderers).
    pub fn wanderer_poses(&self) -> Vec<Pose> {
        self.scene.robots[1..].iter().map(Robot::pose).collect()
    }

    /// The mission robot's pose.
    pub fn pose(&self) -> Pose {
        self.scene.robots[0].pose()
    }

    /// Move the mission robot (tests and tools). Returns `false` and does nothing if the
    /// body would overlap something solid.
    pub fn place_robot(&mut self, x: f64, y: f64, heading: f64) -> bool {
        let p = V2::new(x, y);
        let others_free = self.scene.robots[1..]
            .iter()
            .all(|q| (q.p - p).norm() >= 2.0 * BODY_RADIUS);
        let statics_free = self
            .scene
            .statics
            .iter()
            .filter(|s| s.solid && s.active)
            .all(|s| s.geom.signed_distance(p) >= BODY_RADIUS);
        if !(others_free && statics_free && p.is_finite() && heading.is_finite()) {
            return false;
        }
        let r = &mut self.scene.robots[0];
        r.p = p;
        r.h = V2::from_angle(heading);
        r.teleported();
        self.scene.recompute_gap(0);
        self.ir_cache = None;
        self.sup.room = self.world.room_of(p).or(self.sup.room);
        true
    }

    /// The supervisor's view now.
    pub fn supervisor(&self) -> SupervisorStatus {
        let mut s = self.sup.status;
        s.sim_time = Duration::from_nanos(self.time_ns);
        s.pose = self.pose();
        s.room = self.sup.room;
        s.target_gap = self.target_gap();
        s
    }

    /// Has the robot crossed the finish line this run? (cheap; also in [`Self::supervisor`])
    pub fn finished(&self) -> bool {
        self.sup.status.finished
    }

    /// Has the robot reached the target this run? (cheap; also in [`Self::supervisor`])
    pub fn target_reached(&self) -> bool {
        self.sup.status.target_reached
    }

    /// The current run's trajectory log.
    pub fn trajectory(&self) -> &Trajectory {
        &self.sup.trajectory
    }

    /// Is a door closed now?
    pub fn door_closed(&self, door: usize) -> bool {
        self.doors
            .get(door)
            .is_some_and(|&i| self.scene.statics[i].active)
    }

    /// How many substeps this simulator has run, over all its runs, on rapier's solver and
    /// in free flight (see [`crate::physics`]); `(0, 0)` on the kinematic backend.
    pub fn rapier_substeps(&self) -> (u64, u64) {
        self.rapier_counts
    }

    fn target_gap(&self) -> Option<f64> {
        self.target.map(|t| {
            self.scene.statics[t]
                .geom
                .signed_distance(self.scene.robots[0].p)
                - BODY_RADIUS
        })
    }

    fn record_point(&mut self) {
        if self.cfg.record_trajectory {
            self.sup.record(self.time_ns, &self.scene.robots[0]);
        }
    }

    fn set_wheels(&mut self, i: usize, left: i16, right: i16) {
        let lim = self.cfg.speed_limit.abs();
        let (l, r) = (left.clamp(-lim, lim), right.clamp(-lim, lim));
        let rb = &mut self.scene.robots[i];
        if rb.wheels == (l, r) {
            return;
        }
        rb.wheels = (l, r);
        rb.arc = self.arcs.get(l, r, self.cfg.speed_unit.rad_per_unit());
    }

    fn substep(&mut self) {
        self.substeps += 1;
        let prev = self.scene.robots[0].p;
        self.move_bodies();
        let p = self.scene.robots[0].p;
        // Physical contacts (ground truth).
        if self.scene.robots[0].gap == f64::NEG_INFINITY {
            self.scene.recompute_gap(0);
        }
        let touching = self.scene.robots[0].gap <= CONTACT_EPS
            || self.scene.robot_touches(0, CONTACT_EPS)
            || self.scene.mover_gap(p) <= CONTACT_EPS;
        self.sup.contact(touching, p);
        // Rooms and doors.
        self.sup.enter_room(&self.world, p);
        for d in 0..self.doors.len() {
            let si = self.doors[d];
            if self.scene.statics[si].active || Some(self.world.doors[d].to) != self.sup.room {
                continue;
            }
            if self.scene.statics[si].geom.signed_distance(p) > BODY_RADIUS + 0.005 {
                self.close_door(d);
            }
        }
        // Finish line and target.
        self.sup.finish_line(&self.world, prev, p);
        let gap = self.target_gap();
        self.sup.target(&self.world, gap);
        if self.substeps.is_multiple_of(SUBSTEPS_PER_TICK) {
            self.tick();
        }
    }

    /// The backend's part of a substep: where the bodies go (rapier's solver, or the exact
    /// kinematic arcs and push-out).
    fn move_bodies(&mut self) {
        #[cfg(feature = "rapier")]
        if let Some(rw) = &mut self.rapier {
            let stepped = self.scene.rapier_substep(
                rw,
                &mut self.rapier_scratch,
                self.world.dynamics.wheel_grip,
                self.cfg.rapier_free_flight,
            );
            if stepped {
                self.rapier_counts.0 += 1;
            } else {
                self.rapier_counts.1 += 1;
            }
            return;
        }
        for i in 0..self.scene.robots.len() {
            self.scene.move_robot(i);
        }
    }

    fn close_door(&mut self, d: usize) {
        let si = self.doors[d];
        self.scene.statics[si].active = true;
        #[cfg(feature = "rapier")]
        if let Some(rw) = &mut self.rapier {
            rw.enable(si);
        }
        self.sup.status.doors_passed += 1;
        for i in 0..self.scene.robots.len() {
            self.scene.recompute_gap(i);
        }
        // Nothing may be inside the door as it closes.
        let g = self.scene.statics[si].geom;
        for i in 1..self.scene.robots.len() {
            if g.signed_distance(self.scene.robots[i].p) < BODY_RADIUS + PEN_TOL {
                self.replace_wanderer(i);
            }
        }
    }

    /// Re-place wanderer robot `i` in the mission robot's room, away from the robot.
    fn replace_wanderer(&mut self, i: usize) {
        let region = match self.sup.room {
            Some(k) => self.world.rooms[k].rect(),
            None => self.world.bounds(),
        };
        let mut rng = std::mem::replace(&mut self.wander_rng, ChaCha8Rng::seed_from_u64(0));
        let old = self.scene.robots[i].p;
        // Keep it out of the way while searching.
        self.scene.robots[i].p = V2::new(f64::INFINITY, f64::INFINITY);
        let gap = self.world.clearance.max(0.1);
        let spot = self
            .scene
            .try_free_spot(&mut rng, &region, BODY_RADIUS, gap);
        let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.wander_rng = rng;
        match spot {
            Some(p) => {
                let r = &mut self.scene.robots[i];
                r.p = p;
                r.h = V2::from_angle(heading);
                r.teleported();
            }
            None => self.scene.robots[i].p = old,
        }
        self.scene.recompute_gap(i);
    }

    /// Every 192 ms of simulated time: the wanderers' control, the supervisor's room rule and
    /// IR collision count, the trajectory.
    fn tick(&mut self) {
        // The mission robot's IR as the robot would read it now (cached for `proximity`).
        let prox = self.proximity_now();
        self.sup.ir_sample(&prox, self.scene.robots[0].p);
        for k in 0..self.wanderers.len() {
            let i = k + 1;
            // Keep the dummy in the mission robot's room (paper §4.2).
            if self.wanderers[k].follow
                && self.sup.room.is_some()
                && self.world.room_of(self.scene.robots[i].p) != self.sup.room
            {
                self.replace_wanderer(i);
            }
            let prox = self.ir(i, false);
            let mut ctrl = self.wanderers[k].ctrl.clone();
            let (l, r) = ctrl.step(&prox, None, &mut self.wander_rng);
            self.wanderers[k].ctrl = ctrl;
            self.set_wheels(i, l, r);
        }
        self.record_point();
    }

    fn proximity_now(&mut self) -> [u16; 8] {
        if let Some((t, v)) = self.ir_cache
            && t == self.substeps
        {
            return v;
        }
        let v = self.ir(0, self.cfg.ir_noise);
        self.ir_cache = Some((self.substeps, v));
        v
    }

    /// IR readings of robot `i`, with the table's noise if `noise`.
    fn ir(&mut self, i: usize, noise: bool) -> [u16; 8] {
        self.scene.refresh_nbr(i);
        let zs = if noise {
            self.noise.draw(self.substeps)
        } else {
            [0.0; 8]
        };
        let rays = usize::from(self.cfg.ir_rays.max(1));
        self.scene
            .ir(i, self.cfg.ir_table, &self.ir_dirs, rays, &zs)
    }
}

impl Mission for Sim {
    fn finished(&self) -> bool {
        self.sup.status.finished
    }

    fn target_reached(&self) -> bool {
        self.sup.status.target_reached
    }
}

impl Body for Sim {
    fn set_wheel_speeds(&mut self, left: i16, right: i16) {
        self.set_wheels(0, left, right);
    }

    fn advance(&mut self, dt: Duration) {
        let dt = u64::try_from(dt.as_nanos()).unwrap_or(u64::MAX);
        self.time_ns = self.time_ns.saturating_add(dt);
        let target = self.time_ns / SUBSTEP_NS;
        while self.substeps < target {
            self.substep();
        }
    }

    fn sim_time(&self) -> Duration {
        Duration::from_nanos(self.time_ns)
    }

    fn proximity(&mut self) -> [u16; 8] {
        self.proximity_now()
    }

    fn ambient(&mut self) -> [u16; 8] {
        [self.world.ambient; 8]
    }

    fn camera(&mut self, width: u16, height: u16, fov_rad: f32) -> Vec<u16> {
        let mut img = Vec::new();
        self.camera_into(width, height, fov_rad, &mut img);
        img
    }

    fn camera_into(&mut self, width: u16, height: u16, fov_rad: f32, out: &mut Vec<u16>) {
        let floor = rgb565(self.world.floor_colour);
        let sky = rgb565(self.world.sky_colour);
        let view = (width, height, fov_rad);
        self.camera
            .image(&self.scene, &self.cfg, floor, sky, view, out);
    }

    fn steps(&self) -> [i32; 2] {
        let s = self.scene.robots[0].steps_milli;
        [s[0].div_euclid(1000) as i32, s[1].div_euclid(1000) as i32]
    }

    fn set_steps(&mut self, left: i32, right: i32) {
        self.scene.robots[0].steps_milli = [i64::from(left) * 1000, i64::from(right) * 1000];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb565_packs_like_the_robot() {
        assert_eq!(rgb565([0, 0, 255]), 0x001F);
        assert_eq!(rgb565([255, 0, 0]), 0xF800);
        assert_eq!(rgb565([0, 255, 0]), 0x07E0);
        assert_eq!(SUBSTEP * SUBSTEPS_PER_TICK as u32, CONTROL_PERIOD);
    }

    /// `camera_into` clears a used buffer and fills it with exactly `camera`'s image.
    #[test]
    fn camera_into_reuses_a_buffer() {
        let world = World::builtin("world2").expect("a built-in world");
        let mut a = Sim::new(&world, 3);
        let mut b = Sim::new(&world, 3);
        let mut buf = vec![7u16; 100];
        for (w, h, fov) in [(15, 3, 0.3), (4, 2, 1.2), (0, 3, 0.3), (15, 3, 0.3)] {
            b.camera_into(w, h, fov, &mut buf);
            assert_eq!(buf, a.camera(w, h, fov));
            a.advance(CONTROL_PERIOD);
            b.advance(CONTROL_PERIOD);
        }
    }
}
