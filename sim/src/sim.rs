//! The simulator: e-puck kinematics, exact push-out contacts, IR, camera and the supervisor.

use std::time::Duration;

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::body::Body;
use crate::controller::WanderAvoid;
use crate::geom::{Geom, V2, segments_cross};
use crate::ir::{IR_POSES, IrTable, gaussian, reading};
use crate::physics::{BodyState, G, Physics, RapierWorld, ShapeSpec};
use crate::world::{ObjectDynamics, Rect, ShapeKind, World, box_geom, object_dynamics};

/// The e-puck's body radius (m), Webots' bounding cylinder (docs/protocols.md §4.1).
pub const BODY_RADIUS: f64 = 0.037;
/// Wheel radius (m).
pub const WHEEL_RADIUS: f64 = 0.0205;
/// Wheel separation (m).
pub const AXLE: f64 = 0.053;
/// The fixed physics substep: 24 ms, so one 192 ms control period is exactly 8 substeps.
pub const SUBSTEP: Duration = Duration::from_millis(SUBSTEP_MS as u64);
const SUBSTEP_MS: i64 = 24;
/// The paper's control period (§4.2): 192 ms.
pub const CONTROL_PERIOD: Duration = Duration::from_millis(192);
const SUBSTEP_NS: u64 = SUBSTEP_MS as u64 * 1_000_000;
const SUBSTEP_S: f64 = SUBSTEP_MS as f64 / 1000.0;
/// Substeps per control period.
pub const SUBSTEPS_PER_TICK: u64 = 8;
/// Rad/s per speed unit for real e-puck steps/s: 2π / 1000.
pub const RAD_PER_STEP: f64 = std::f64::consts::TAU / 1000.0;
/// Rad/s per speed unit in the paper's Webots setup (§3): 0.00683.
pub const RAD_PER_WEBOTS_UNIT: f64 = 0.00683;
/// A gap at or below this (m) counts as physical contact.
pub const CONTACT_EPS: f64 = 1e-4;
/// Penetration tolerance of the push-out (m).
const PEN_TOL: f64 = 1e-9;
/// How far a robot may move before its neighbour list is rebuilt (m).
const NBR_MARGIN: f64 = 0.1;
/// Radius around the robot centre that the IR and contacts can reach (m).
const NBR_REACH: f64 = 0.11;
/// Longest wall piece (m).
const WALL_PIECE: f64 = 0.5;
/// E-puck colour for the camera.
pub const EPUCK_COLOUR: [u8; 3] = [60, 130, 70];

/// Speed unit of [`Body::set_wheel_speeds`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpeedUnit {
    /// Real e-puck steps/s: 1000 steps per wheel turn (6.283 rad/s at 1000).
    #[default]
    Steps,
    /// The paper's Webots unit (§3): 0.00683 rad/s (6.83 rad/s at 1000).
    Webots,
}

impl SpeedUnit {
    /// Wheel angular speed (rad/s) per unit.
    pub fn rad_per_unit(self) -> f64 {
        match self {
            SpeedUnit::Steps => RAD_PER_STEP,
            SpeedUnit::Webots => RAD_PER_WEBOTS_UNIT,
        }
    }
}

fn d_limit() -> i16 {
    1000
}
fn d_rays() -> u8 {
    1
}
fn d_aperture() -> f64 {
    0.1
}
fn d_true() -> bool {
    true
}
fn d_cam_x() -> f64 {
    0.03
}
fn d_cam_h() -> f64 {
    0.028
}
fn d_cam_range() -> f64 {
    10.0
}

/// Knobs of the simulated robot (serde, every field defaulted).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// Wheel-speed clamp in units: 1000 (e-puck1) or 1100 (e-puck2).
    #[serde(default = "d_limit")]
    pub speed_limit: i16,
    /// The unit of wheel speeds.
    #[serde(default)]
    pub speed_unit: SpeedUnit,
    /// IR lookup table (default: the older calibration, docs/algorithm.md Appendix A).
    #[serde(default)]
    pub ir_table: IrTable,
    /// Add the table's Gaussian noise.
    #[serde(default = "d_true")]
    pub ir_noise: bool,
    /// Rays per IR sensor; more than one spreads them over `ir_aperture_rad` and averages.
    #[serde(default = "d_rays")]
    pub ir_rays: u8,
    /// IR aperture (rad), Webots: 0.1.
    #[serde(default = "d_aperture")]
    pub ir_aperture_rad: f64,
    /// Camera position ahead of the centre (m).
    #[serde(default = "d_cam_x")]
    pub camera_x: f64,
    /// Camera height (m).
    #[serde(default = "d_cam_h")]
    pub camera_height: f64,
    /// Camera range (m).
    #[serde(default = "d_cam_range")]
    pub camera_range: f64,
    /// Record the trajectory (one pose per 192 ms) for rendering.
    #[serde(default = "d_true")]
    pub record_trajectory: bool,
    /// The physics backend (`"kinematic"` or `"rapier"`; see [`crate::physics`]).
    #[serde(default, skip_serializing_if = "Physics::is_kinematic")]
    pub physics: Physics,
    /// rapier backend: skip the solver in substeps where nothing can touch (exact; `false`
    /// steps rapier every substep, the reference for `bench sim`).
    #[serde(default = "d_true", skip_serializing_if = "is_true")]
    pub rapier_free_flight: bool,
}

fn is_true(b: &bool) -> bool {
    *b
}

/// The largest `speed_limit` accepted: the e-puck2's 1100 steps/s (the e-puck1's is 1000).
/// The exact push-out is tested up to this speed (3.4 mm per substep).
pub const MAX_SPEED_LIMIT: i16 = 1100;

impl SimConfig {
    /// The e-puck2 setup: speed limit 1100 steps/s.
    pub fn epuck2() -> SimConfig {
        SimConfig {
            speed_limit: 1100,
            ..SimConfig::default()
        }
    }

    /// Range checks of the numeric knobs, for a configuration read from a file: one line
    /// naming the key as `sim.key = value` and its allowed interval, in the words of the
    /// daemon's core checks (`sim.camera_range = -1 is outside its allowed interval (0, ∞)`,
    /// `sim.camera_height = NaN must be a finite number`). A caller that reads the table
    /// under another name prefixes the message (`eval.sim.…`). The allowed values:
    ///
    /// * `speed_limit` in [1, [`MAX_SPEED_LIMIT`]] (1000 e-puck1, 1100 e-puck2);
    /// * `ir_rays` in [1, 255];
    /// * `ir_aperture_rad` in [0, π] (a spread of the rays, unused with one ray);
    /// * `camera_x` in [0, [`BODY_RADIUS`]] (ahead of the centre, inside the body);
    /// * `camera_height` and `camera_range` in (0, ∞).
    ///
    /// Every float must be finite. The enums and booleans need no check.
    pub fn validate(&self) -> Result<(), String> {
        let limit = self.speed_limit;
        if !(1..=MAX_SPEED_LIMIT).contains(&limit) {
            return Err(format!(
                "sim.speed_limit = {limit} is outside its allowed interval [1, {MAX_SPEED_LIMIT}]"
            ));
        }
        if self.ir_rays == 0 {
            return Err(format!(
                "sim.ir_rays = {} is outside its allowed interval [1, 255]",
                self.ir_rays
            ));
        }
        let pi = std::f64::consts::PI;
        let body = BODY_RADIUS.to_string();
        let floats: [(&str, f64, f64, bool, f64, &str); 4] = [
            ("ir_aperture_rad", self.ir_aperture_rad, 0.0, true, pi, "π]"),
            (
                "camera_x",
                self.camera_x,
                0.0,
                true,
                BODY_RADIUS,
                &format!("{body}]"),
            ),
            (
                "camera_height",
                self.camera_height,
                0.0,
                false,
                f64::INFINITY,
                "∞)",
            ),
            (
                "camera_range",
                self.camera_range,
                0.0,
                false,
                f64::INFINITY,
                "∞)",
            ),
        ];
        for (key, v, lo, lo_closed, hi, hi_text) in floats {
            if !v.is_finite() {
                return Err(format!("sim.{key} = {v} must be a finite number"));
            }
            let above_lo = if lo_closed { v >= lo } else { v > lo };
            if !(above_lo && v <= hi) {
                let open = if lo_closed { '[' } else { '(' };
                return Err(format!(
                    "sim.{key} = {v} is outside its allowed interval {open}{lo}, {hi_text}"
                ));
            }
        }
        Ok(())
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            speed_limit: d_limit(),
            speed_unit: SpeedUnit::Steps,
            ir_table: IrTable::Old,
            ir_noise: true,
            ir_rays: 1,
            ir_aperture_rad: d_aperture(),
            camera_x: d_cam_x(),
            camera_height: d_cam_h(),
            camera_range: d_cam_range(),
            record_trajectory: true,
            physics: Physics::Kinematic,
            rapier_free_flight: true,
        }
    }
}

/// A robot pose.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Pose {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading (rad, counter-clockwise from east).
    pub heading: f64,
}

/// What the supervisor knows now (paper §4.2, §6.4).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SupervisorStatus {
    /// Run index (see [`Sim::reset_run`]).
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

/// What a static shape is, for pictures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StaticKind {
    /// A wall.
    Wall,
    /// An obstacle (box or cylinder).
    Obstacle,
    /// A marker (paint).
    Marker,
    /// A door.
    Door,
    /// The target.
    Target,
}

/// A static (per-run) shape.
#[derive(Debug, Clone, Copy)]
pub struct Static {
    /// Geometry.
    pub geom: Geom,
    /// Colour.
    pub colour: [u8; 3],
    /// Height (m).
    pub height: f64,
    /// Blocks robots and IR.
    pub solid: bool,
    /// Seen by the camera.
    pub visible: bool,
    /// Present now (open doors are not).
    pub active: bool,
    /// What it is.
    pub kind: StaticKind,
    /// Moved by the physics this run (a movable object on the rapier backend).
    pub moving: bool,
    dynamics: Option<ObjectDynamics>,
    colour565: u16,
    bc: V2,
    br: f64,
}

impl Static {
    fn new(geom: Geom, colour: [u8; 3], height: f64, kind: StaticKind) -> Static {
        let (bc, br) = geom.bound();
        let solid = kind != StaticKind::Marker;
        Static {
            geom,
            colour,
            height,
            solid,
            visible: true,
            active: kind != StaticKind::Door,
            kind,
            moving: false,
            dynamics: None,
            colour565: rgb565(colour),
            bc,
            br,
        }
    }

    fn with_dynamics(mut self, d: ObjectDynamics, physics: Physics) -> Static {
        self.moving = d.movable && physics == Physics::Rapier;
        self.dynamics = Some(d);
        self
    }

    /// Move a movable object (rapier backend).
    fn set_pose(&mut self, c: V2, rot: V2) {
        self.geom = match self.geom {
            Geom::Circle { r, .. } => Geom::Circle { c, r },
            Geom::Box { half, .. } => Geom::Box { c, half, rot },
            g @ Geom::Segment { .. } => g,
        };
        self.bc = c;
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Arc {
    dx: f64,
    dy: f64,
    dth: f64,
    rot: V2,
    chord: f64,
    moving: bool,
}

#[derive(Debug, Clone)]
struct Robot {
    p: V2,
    h: V2,
    wheels: (i16, i16),
    arc: Arc,
    steps_milli: [i64; 2],
    nbr_centre: V2,
    nbr: Vec<u32>,
    /// A lower bound on the gap (m) between the body and every active solid static shape,
    /// capped at [`GAP_CAP`]; kept up to date by subtracting each substep's displacement.
    gap: f64,
    /// Velocity (m/s; rapier backend).
    vel: V2,
    /// Angular velocity (rad/s; rapier backend).
    angvel: f64,
}

/// The cap on [`Robot::gap`]: shapes beyond the neighbour list are at least this far.
const GAP_CAP: f64 = NBR_REACH - BODY_RADIUS;
/// How far beyond the body surface an IR ray can reach (sensor radius ≤ 0.034 + 0.07 range).
const IR_REACH: f64 = 0.034 + 0.07 - BODY_RADIUS;

impl Robot {
    fn new(p: V2, heading: f64) -> Robot {
        Robot {
            p,
            h: V2::from_angle(heading),
            wheels: (0, 0),
            arc: Arc {
                rot: V2::new(1.0, 0.0),
                ..Arc::default()
            },
            steps_milli: [0; 2],
            nbr_centre: V2::new(f64::INFINITY, f64::INFINITY),
            nbr: Vec::new(),
            gap: f64::NEG_INFINITY,
            vel: V2::default(),
            angvel: 0.0,
        }
    }
}

#[derive(Debug, Clone)]
struct Wanderer {
    ctrl: WanderAvoid,
    follow: bool,
}

/// Reused buffers of the rapier substep: body states, moved objects, grip flags.
type RapierScratch = (Vec<BodyState>, Vec<(usize, V2, V2)>, Vec<bool>);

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
    statics: Vec<Static>,
    doors: Vec<usize>,
    target: Option<usize>,
    robots: Vec<Robot>,
    wanderers: Vec<Wanderer>,
    wander_rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    noise_stream: u64,
    finish_box: Option<(V2, V2)>,
    time_ns: u64,
    substeps: u64,
    ir_cache: Option<(u64, [u16; 8])>,
    ir_dirs: Vec<(V2, V2)>,
    cam_cache: (u16, u32, Vec<V2>),
    cam_rows: (u16, u16, u32, Vec<(f64, f64)>),
    cand: Vec<(f64, u32)>,
    room: Option<usize>,
    touching: bool,
    vmax_high: bool,
    status: SupervisorStatus,
    trajectory: Trajectory,
    /// The rapier world of this run (rapier backend only).
    rapier: Option<Box<RapierWorld>>,
    /// Indices of the statics that move this run.
    movers: Vec<usize>,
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
        let mut ir_dirs = Vec::with_capacity(8 * rays);
        for pose in IR_POSES {
            for k in 0..rays {
                let off = if rays == 1 {
                    0.0
                } else {
                    cfg.ir_aperture_rad * ((k as f64 + 0.5) / rays as f64 - 0.5)
                };
                ir_dirs.push((
                    V2::new(pose.x, pose.y),
                    V2::from_angle(pose.yaw_deg.to_radians() + off),
                ));
            }
        }
        let mut sim = Sim {
            world: world.clone(),
            cfg,
            seed,
            run: 0,
            statics: Vec::new(),
            doors: Vec::new(),
            target: None,
            robots: Vec::new(),
            wanderers: Vec::new(),
            wander_rng: rng.clone(),
            noise_rng: rng,
            noise_stream: 0,
            finish_box: None,
            time_ns: 0,
            substeps: 0,
            ir_cache: None,
            ir_dirs,
            cam_cache: (0, 0, Vec::new()),
            cam_rows: (0, 0, 0, Vec::new()),
            cand: Vec::new(),
            room: None,
            touching: false,
            vmax_high: false,
            status: SupervisorStatus::default(),
            trajectory: Trajectory::default(),
            rapier: None,
            movers: Vec::new(),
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
        let steps = self.robots.first().map(|r| r.steps_milli);
        self.run = run;
        self.time_ns = 0;
        self.substeps = 0;
        self.ir_cache = None;
        self.touching = false;
        self.vmax_high = false;
        self.wander_rng = self.rng_for(run, STREAM_WANDER);
        self.noise_rng = self.rng_for(run, STREAM_NOISE);
        self.noise_stream = self.noise_rng.get_stream();
        self.finish_box = self.world.finish.as_ref().map(|f| {
            let (a, b) = (V2::from_arr(f.a), V2::from_arr(f.b));
            let m = V2::new(0.01, 0.01);
            (
                V2::new(a.x.min(b.x), a.y.min(b.y)) - m,
                V2::new(a.x.max(b.x), a.y.max(b.y)) + m,
            )
        });
        let mut rng = self.rng_for(run, STREAM_PLACE);
        let w = &self.world;
        let mut statics = Vec::new();
        for s in &w.walls {
            // Long walls are cut into pieces of at most WALL_PIECE so that the camera's and
            // the neighbour lists' culling stays tight. Contacts are unchanged.
            let (a, b) = (V2::from_arr(s.a), V2::from_arr(s.b));
            let n = ((b - a).norm() / WALL_PIECE).ceil().max(1.0) as usize;
            for k in 0..n {
                let g = Geom::Segment {
                    a: a + (b - a) * (k as f64 / n as f64),
                    b: if k + 1 == n {
                        b
                    } else {
                        a + (b - a) * ((k + 1) as f64 / n as f64)
                    },
                };
                statics.push(Static::new(g, s.colour, s.height, StaticKind::Wall));
            }
        }
        let physics = self.cfg.physics;
        for b in &w.boxes {
            let g = box_geom(b);
            let d = object_dynamics(
                b.movable,
                b.mass,
                b.density,
                b.friction,
                b.floor_friction,
                &g,
                b.height,
            );
            statics.push(
                Static::new(g, b.colour, b.height, StaticKind::Obstacle).with_dynamics(d, physics),
            );
        }
        for c in &w.cylinders {
            let g = Geom::Circle {
                c: V2::from_arr(c.center),
                r: c.radius,
            };
            let d = object_dynamics(
                c.movable,
                c.mass,
                c.density,
                c.friction,
                c.floor_friction,
                &g,
                c.height,
            );
            statics.push(
                Static::new(g, c.colour, c.height, StaticKind::Obstacle).with_dynamics(d, physics),
            );
        }
        for m in &w.markers {
            let g = Geom::Segment {
                a: V2::from_arr(m.a),
                b: V2::from_arr(m.b),
            };
            statics.push(Static::new(g, m.colour, m.height, StaticKind::Marker));
        }
        self.doors.clear();
        for d in &w.doors {
            self.doors.push(statics.len());
            let g = Geom::Segment {
                a: V2::from_arr(d.a),
                b: V2::from_arr(d.b),
            };
            statics.push(Static::new(
                g,
                d.colour,
                default_door_height(w),
                StaticKind::Door,
            ));
        }
        self.statics = statics;
        self.robots.clear();
        self.target = None;
        let clearance = w.clearance;
        // The mission robot.
        let rs = w.robot.clone();
        let p = match (rs.at, rs.region) {
            (Some(p), _) => V2::from_arr(p),
            (None, Some(r)) => self.free_spot(&mut rng, &r, BODY_RADIUS, clearance),
            (None, None) => V2::default(),
        };
        let heading = heading_or_random(rs.heading_deg, &mut rng);
        let mut robot = Robot::new(p, heading);
        if let Some(s) = steps {
            robot.steps_milli = s;
        }
        self.robots.push(robot);
        // The target.
        if let Some(t) = self.world.target.clone() {
            let half = t.size / 2.0;
            let c = match (t.at, t.region) {
                (Some(p), _) => V2::from_arr(p),
                (None, Some(r)) => self.free_spot(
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
            self.target = Some(self.statics.len());
            let d = object_dynamics(
                t.movable,
                t.mass,
                t.density,
                t.friction,
                t.floor_friction,
                &g,
                t.height,
            );
            self.statics.push(
                Static::new(g, t.colour, t.height, StaticKind::Target)
                    .with_dynamics(d, self.cfg.physics),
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
                let Some(c) = self.try_free_spot(&mut rng, &ro.region, bound, clearance * 2.0)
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
                self.statics.push(
                    Static::new(g, ro.colour, ro.height, StaticKind::Obstacle)
                        .with_dynamics(d, self.cfg.physics),
                );
            }
        }
        // Wanderers.
        self.wanderers.clear();
        self.room = self.world.room_of(self.robots[0].p);
        for ws in self.world.wanderers.clone() {
            let region = match (ws.at, ws.region) {
                (Some(p), _) => Some(Rect { min: p, max: p }),
                (None, Some(r)) => Some(r),
                (None, None) => self.room.map(|k| self.world.rooms[k].rect()),
            };
            let p = match (ws.at, region) {
                (Some(p), _) if self.spot_is_free(V2::from_arr(p), BODY_RADIUS, 0.0) => {
                    Some(V2::from_arr(p))
                }
                (_, Some(r)) => self.try_free_spot(&mut rng, &r, BODY_RADIUS, clearance * 2.0),
                _ => None,
            };
            let heading = heading_or_random(ws.heading_deg, &mut rng);
            if let Some(p) = p {
                self.robots.push(Robot::new(p, heading));
                self.wanderers.push(Wanderer {
                    ctrl: WanderAvoid::new(ws.speed),
                    follow: ws.follow_robot,
                });
            }
        }
        self.movers = (0..self.statics.len())
            .filter(|&k| self.statics[k].moving)
            .collect();
        self.rapier = (self.cfg.physics == Physics::Rapier).then(|| Box::new(self.build_rapier()));
        for i in 0..self.robots.len() {
            self.recompute_gap(i);
        }
        let target_gap = self.target_gap();
        self.status = SupervisorStatus {
            run,
            doors_total: self.doors.len() as u32,
            target_gap,
            pose: self.pose(),
            room: self.room,
            ..SupervisorStatus::default()
        };
        self.trajectory = Trajectory {
            start: self.pose(),
            ..Trajectory::default()
        };
        self.record_point();
    }

    /// Is a disc of radius `r` at `p` clear of everything solid by `gap`?
    fn spot_is_free(&self, p: V2, r: f64, gap: f64) -> bool {
        self.statics
            .iter()
            .filter(|s| s.solid)
            .all(|s| s.geom.signed_distance(p) >= r + gap)
            && self
                .robots
                .iter()
                .all(|q| (q.p - p).norm() >= r + BODY_RADIUS + gap)
    }

    fn try_free_spot(&self, rng: &mut ChaCha8Rng, region: &Rect, r: f64, gap: f64) -> Option<V2> {
        let sample = |rng: &mut ChaCha8Rng, lo: f64, hi: f64| {
            if lo < hi {
                rng.random_range(lo..hi)
            } else {
                (lo + hi) / 2.0
            }
        };
        for attempt in 0..2000 {
            let g = if attempt < 1000 { gap } else { 0.0 };
            let x = sample(rng, region.min[0] + r, region.max[0] - r);
            let y = sample(rng, region.min[1] + r, region.max[1] - r);
            let p = V2::new(x, y);
            if self.spot_is_free(p, r, g) {
                return Some(p);
            }
        }
        None
    }

    fn free_spot(&self, rng: &mut ChaCha8Rng, region: &Rect, r: f64, gap: f64) -> V2 {
        self.try_free_spot(rng, region, r, gap).unwrap_or(V2::new(
            (region.min[0] + region.max[0]) / 2.0,
            (region.min[1] + region.max[1]) / 2.0,
        ))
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
        &self.statics
    }

    /// Poses of the other robots (wanderers).
    pub fn wanderer_poses(&self) -> Vec<Pose> {
        self.robots[1..].iter().map(robot_pose).collect()
    }

    /// The mission robot's pose.
    pub fn pose(&self) -> Pose {
        robot_pose(&self.robots[0])
    }

    /// Move the mission robot (tests and tools). Returns `false` and does nothing if the
    /// body would overlap something solid.
    pub fn place_robot(&mut self, x: f64, y: f64, heading: f64) -> bool {
        let p = V2::new(x, y);
        let others_free = self.robots[1..]
            .iter()
            .all(|q| (q.p - p).norm() >= 2.0 * BODY_RADIUS);
        let statics_free = self
            .statics
            .iter()
            .filter(|s| s.solid && s.active)
            .all(|s| s.geom.signed_distance(p) >= BODY_RADIUS);
        if !(others_free && statics_free && p.is_finite() && heading.is_finite()) {
            return false;
        }
        let r = &mut self.robots[0];
        r.p = p;
        r.h = V2::from_angle(heading);
        r.nbr_centre = V2::new(f64::INFINITY, f64::INFINITY);
        r.vel = V2::default();
        r.angvel = 0.0;
        self.recompute_gap(0);
        self.ir_cache = None;
        self.room = self.world.room_of(p).or(self.room);
        true
    }

    /// The supervisor's view now.
    pub fn supervisor(&self) -> SupervisorStatus {
        let mut s = self.status;
        s.sim_time = Duration::from_nanos(self.time_ns);
        s.pose = self.pose();
        s.room = self.room;
        s.target_gap = self.target_gap();
        s
    }

    /// Has the robot crossed the finish line this run? (cheap; also in [`Self::supervisor`])
    pub fn finished(&self) -> bool {
        self.status.finished
    }

    /// Has the robot reached the target this run? (cheap; also in [`Self::supervisor`])
    pub fn target_reached(&self) -> bool {
        self.status.target_reached
    }

    /// The current run's trajectory log.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// Is a door closed now?
    pub fn door_closed(&self, door: usize) -> bool {
        self.doors
            .get(door)
            .is_some_and(|&i| self.statics[i].active)
    }

    fn target_gap(&self) -> Option<f64> {
        self.target
            .map(|t| self.statics[t].geom.signed_distance(self.robots[0].p) - BODY_RADIUS)
    }

    fn record_point(&mut self) {
        if self.cfg.record_trajectory {
            let r = &self.robots[0];
            self.trajectory.points.push(TrajectoryPoint {
                t: self.time_ns as f64 * 1e-9,
                x: r.p.x,
                y: r.p.y,
                heading: [r.h.x, r.h.y],
            });
        }
    }

    fn set_wheels(&mut self, i: usize, left: i16, right: i16) {
        let lim = self.cfg.speed_limit.abs();
        let (l, r) = (left.clamp(-lim, lim), right.clamp(-lim, lim));
        let rb = &mut self.robots[i];
        if rb.wheels == (l, r) {
            return;
        }
        rb.wheels = (l, r);
        let k = self.cfg.speed_unit.rad_per_unit() * WHEEL_RADIUS;
        let (vl, vr) = (f64::from(l) * k, f64::from(r) * k);
        let v = (vl + vr) / 2.0;
        let w = (vr - vl) / AXLE;
        let dth = w * SUBSTEP_S;
        let (s, c) = dth.sin_cos();
        let (dx, dy) = if w == 0.0 {
            (v * SUBSTEP_S, 0.0)
        } else {
            (v / w * s, v / w * (1.0 - c))
        };
        rb.arc = Arc {
            dx,
            dy,
            dth,
            rot: V2::new(c, s),
            chord: dx.hypot(dy),
            moving: l != 0 || r != 0,
        };
    }

    #[inline]
    fn refresh_nbr(&mut self, i: usize) {
        let c = self.robots[i].p;
        if (c - self.robots[i].nbr_centre).norm2() > NBR_MARGIN * NBR_MARGIN {
            self.rebuild_nbr(i);
        }
    }

    #[cold]
    fn rebuild_nbr(&mut self, i: usize) {
        let c = self.robots[i].p;
        let reach = NBR_REACH + NBR_MARGIN;
        let mut list = std::mem::take(&mut self.robots[i].nbr);
        list.clear();
        for (k, s) in self.statics.iter().enumerate() {
            if s.solid
                && !s.moving
                && (s.bc - c).norm() - s.br <= reach
                && s.geom.signed_distance(c) <= reach
            {
                list.push(k as u32);
            }
        }
        let r = &mut self.robots[i];
        r.nbr = list;
        r.nbr_centre = c;
    }

    /// Resolve robot `i` at `p` against solid statics and other robots; `None` if it cannot
    /// be made free of penetration.
    fn resolve(&self, i: usize, mut p: V2, prev: V2, statics: bool) -> Option<V2> {
        let r = BODY_RADIUS;
        let nbr: &[u32] = if statics { &self.robots[i].nbr } else { &[] };
        for _ in 0..8 {
            let mut pushed = false;
            for &k in nbr {
                let s = &self.statics[k as usize];
                if !s.active {
                    continue;
                }
                let (q, inside) = s.geom.closest(p);
                let d = p - q;
                let dist = d.norm();
                if inside {
                    if dist == 0.0 {
                        return None;
                    }
                    p = q + (q - p) * (r / dist);
                    pushed = true;
                } else if dist < r - PEN_TOL {
                    let n = if dist > 0.0 {
                        d * (1.0 / dist)
                    } else {
                        let e = prev - q;
                        let n = e.norm();
                        if n == 0.0 {
                            return None;
                        }
                        e * (1.0 / n)
                    };
                    p = q + n * r;
                    pushed = true;
                }
            }
            for (j, o) in self.robots.iter().enumerate() {
                if j == i {
                    continue;
                }
                let d = p - o.p;
                let dist = d.norm();
                if dist < 2.0 * r - PEN_TOL {
                    if dist == 0.0 {
                        return None;
                    }
                    p = o.p + d * (2.0 * r / dist);
                    pushed = true;
                }
            }
            if !pushed {
                return Some(p);
            }
        }
        None
    }

    /// Recompute robot `i`'s exact gap to the solid statics (capped at [`GAP_CAP`]).
    fn recompute_gap(&mut self, i: usize) {
        self.refresh_nbr(i);
        let p = self.robots[i].p;
        let mut best = GAP_CAP;
        for &k in &self.robots[i].nbr {
            let s = &self.statics[k as usize];
            if s.active {
                best = best.min(s.geom.signed_distance(p) - BODY_RADIUS);
            }
        }
        self.robots[i].gap = best;
    }

    /// Gap between robot `i` and the nearest other robot.
    fn robot_gap(&self, i: usize) -> f64 {
        let p = self.robots[i].p;
        let mut best = f64::INFINITY;
        for (j, o) in self.robots.iter().enumerate() {
            if j != i {
                best = best.min((o.p - p).norm() - 2.0 * BODY_RADIUS);
            }
        }
        best
    }

    fn move_robot(&mut self, i: usize) {
        let rb = &mut self.robots[i];
        let (l, r) = rb.wheels;
        rb.steps_milli[0] += i64::from(l) * SUBSTEP_MS;
        rb.steps_milli[1] += i64::from(r) * SUBSTEP_MS;
        if !rb.arc.moving {
            return;
        }
        let prev = rb.p;
        let h = rb.h;
        let np = prev + h * rb.arc.dx + h.perp() * rb.arc.dy;
        let nh = h.rot(rb.arc.rot);
        rb.h = nh * (1.5 - 0.5 * nh.norm2());
        rb.p = np;
        // Far from every static shape, only other robots can be in the way; the gap bound
        // says when the exact push-out against statics is needed (same result either way).
        let far = rb.gap > rb.arc.chord + 2.0 * CONTACT_EPS;
        if far {
            let chord = self.robots[i].arc.chord;
            let (p, moved) = if self.robots.len() == 1 {
                (np, chord)
            } else {
                let p = self.resolve(i, np, prev, false).unwrap_or(prev);
                (p, if p == np { chord } else { (p - prev).norm() })
            };
            let moved = moved * (1.0 + 1e-9) + 1e-12;
            if moved + CONTACT_EPS < self.robots[i].gap {
                let rb = &mut self.robots[i];
                rb.p = p;
                rb.gap -= moved;
                return;
            }
        }
        self.refresh_nbr(i);
        let p = self.resolve(i, np, prev, true).unwrap_or(prev);
        self.robots[i].p = p;
        self.recompute_gap(i);
    }

    /// Gap between a body at `p` and the nearest movable object (rapier backend).
    fn mover_gap(&self, p: V2) -> f64 {
        self.movers
            .iter()
            .map(|&k| self.statics[k].geom.signed_distance(p) - BODY_RADIUS)
            .fold(f64::INFINITY, f64::min)
    }

    /// The rapier world of the current run (robots, statics, doors, movable objects).
    fn build_rapier(&self) -> RapierWorld {
        let dynamics = self.world.dynamics;
        let shapes: Vec<ShapeSpec> = self
            .statics
            .iter()
            .map(|s| ShapeSpec {
                geom: s.geom,
                friction: s.dynamics.map_or(dynamics.wall_friction, |d| d.friction),
                movable: s
                    .dynamics
                    .filter(|_| s.moving)
                    .map(|d| (d.mass, d.floor_friction)),
                door: s.kind == StaticKind::Door,
                solid: s.solid,
            })
            .collect();
        let robots: Vec<BodyState> = self
            .robots
            .iter()
            .map(|r| BodyState {
                p: r.p,
                h: r.h,
                v: r.vel,
                w: r.angvel,
            })
            .collect();
        RapierWorld::new(
            &shapes,
            &robots,
            BODY_RADIUS,
            dynamics.robot_mass,
            dynamics.robot_friction,
            SUBSTEP_S,
        )
    }

    /// How many substeps this simulator has run, over all its runs, on rapier's solver and
    /// in free flight (see [`crate::physics`]); `(0, 0)` on the kinematic backend.
    pub fn rapier_substeps(&self) -> (u64, u64) {
        self.rapier_counts
    }

    /// One substep on the rapier backend (see [`crate::physics`]): the wheels' traction,
    /// then either free flight (nothing can touch) or one rapier step.
    fn rapier_substep(&mut self) {
        let Some(mut rw) = self.rapier.take() else {
            return;
        };
        let dt = SUBSTEP_S;
        let grip = self.world.dynamics.wheel_grip * G * dt;
        let ang_grip = grip * AXLE / (BODY_RADIUS * BODY_RADIUS);
        let skin = 1e-3;
        let at_rest = rw.floor_friction(dt);
        let mut free = at_rest && self.cfg.rapier_free_flight;
        let (mut states, mut moved, mut exact) = std::mem::take(&mut self.rapier_scratch);
        exact.clear();
        let n = self.robots.len();
        for i in 0..n {
            let rb = &mut self.robots[i];
            let (l, r) = rb.wheels;
            rb.steps_milli[0] += i64::from(l) * SUBSTEP_MS;
            rb.steps_milli[1] += i64::from(r) * SUBSTEP_MS;
            // The velocity that lands on the exact arc, reached within the tyres' grip.
            let (vd, wd) = if rb.arc.moving {
                (
                    (rb.h * rb.arc.dx + rb.h.perp() * rb.arc.dy) * (1.0 / dt),
                    rb.arc.dth / dt,
                )
            } else {
                (V2::default(), 0.0)
            };
            let dv = vd - rb.vel;
            let dvn = dv.norm();
            let dw = wd - rb.angvel;
            let ok = dvn <= grip && dw.abs() <= ang_grip;
            rb.vel = if dvn <= grip {
                vd
            } else {
                rb.vel + dv * (grip / dvn)
            };
            rb.angvel = if dw.abs() <= ang_grip {
                wd
            } else {
                rb.angvel + ang_grip * dw.signum()
            };
            exact.push(ok);
        }
        // Can anything touch in this substep?
        if free {
            for i in 0..n {
                let travel = self.robots[i].vel.norm() * dt;
                if self.robots[i].gap <= travel + skin {
                    self.recompute_gap(i);
                }
                let p = self.robots[i].p;
                if self.robots[i].gap <= travel + skin || self.mover_gap(p) <= travel + skin {
                    free = false;
                    break;
                }
                for j in i + 1..n {
                    let q = &self.robots[j];
                    let reach = travel + q.vel.norm() * dt + skin;
                    if (q.p - p).norm() - 2.0 * BODY_RADIUS <= reach {
                        free = false;
                    }
                }
                if !free {
                    break;
                }
            }
        }
        if free {
            self.rapier_counts.1 += 1;
            for (i, &ok) in exact.iter().enumerate() {
                let rb = &mut self.robots[i];
                let (p0, h) = (rb.p, rb.h);
                if ok && rb.arc.moving {
                    rb.p = p0 + h * rb.arc.dx + h.perp() * rb.arc.dy;
                    let nh = h.rot(rb.arc.rot);
                    rb.h = nh * (1.5 - 0.5 * nh.norm2());
                } else if rb.vel != V2::default() || rb.angvel != 0.0 {
                    rb.p = p0 + rb.vel * dt;
                    rb.h = h.rot(V2::from_angle(rb.angvel * dt));
                }
                let moved = (rb.p - p0).norm() * (1.0 + 1e-9) + 1e-12;
                rb.gap -= moved;
            }
        } else {
            self.rapier_counts.0 += 1;
            states.clear();
            states.extend(self.robots.iter().map(|r| BodyState {
                p: r.p,
                h: r.h,
                v: r.vel,
                w: r.angvel,
            }));
            rw.step(&mut states, &mut moved);
            for (r, s) in self.robots.iter_mut().zip(&states) {
                r.p = s.p;
                r.h = s.h;
                r.vel = s.v;
                r.angvel = s.w;
            }
            for &(k, c, rot) in &moved {
                self.statics[k].set_pose(c, rot);
            }
            for i in 0..n {
                self.recompute_gap(i);
            }
        }
        self.rapier_scratch = (states, moved, exact);
        self.rapier = Some(rw);
    }

    fn substep(&mut self) {
        self.substeps += 1;
        let prev = self.robots[0].p;
        if self.rapier.is_some() {
            self.rapier_substep();
        } else {
            for i in 0..self.robots.len() {
                self.move_robot(i);
            }
        }
        let p = self.robots[0].p;
        // Physical contacts (ground truth).
        if self.robots[0].gap == f64::NEG_INFINITY {
            self.recompute_gap(0);
        }
        let touching = self.robots[0].gap <= CONTACT_EPS
            || self.robot_gap(0) <= CONTACT_EPS
            || self.mover_gap(p) <= CONTACT_EPS;
        if touching && !self.touching {
            self.status.contacts += 1;
            self.trajectory.contacts.push([p.x, p.y]);
        }
        self.touching = touching;
        // Rooms and doors.
        if let Some(k) = self.world.room_of(p) {
            self.room = Some(k);
        }
        for d in 0..self.doors.len() {
            let si = self.doors[d];
            if self.statics[si].active || Some(self.world.doors[d].to) != self.room {
                continue;
            }
            if self.statics[si].geom.signed_distance(p) > BODY_RADIUS + 0.005 {
                self.close_door(d);
            }
        }
        // Finish line.
        if let (Some(f), Some((lo, hi))) = (&self.world.finish, self.finish_box)
            && !self.status.finished
            && p.x >= lo.x
            && p.x <= hi.x
            && p.y >= lo.y
            && p.y <= hi.y
            && segments_cross(prev, p, V2::from_arr(f.a), V2::from_arr(f.b))
        {
            self.status.finished = true;
        }
        // Target.
        if let (Some(t), Some(spec)) = (self.target_gap(), &self.world.target)
            && t <= spec.reach
        {
            self.status.target_reached = true;
        }
        if self.substeps.is_multiple_of(SUBSTEPS_PER_TICK) {
            self.tick();
        }
    }

    fn close_door(&mut self, d: usize) {
        let si = self.doors[d];
        self.statics[si].active = true;
        if let Some(rw) = &mut self.rapier {
            rw.enable(si);
        }
        self.status.doors_passed += 1;
        for i in 0..self.robots.len() {
            self.recompute_gap(i);
        }
        // Nothing may be inside the door as it closes.
        let g = self.statics[si].geom;
        for i in 1..self.robots.len() {
            if g.signed_distance(self.robots[i].p) < BODY_RADIUS + PEN_TOL {
                self.replace_wanderer(i);
            }
        }
    }

    /// Re-place wanderer robot `i` in the mission robot's room, away from the robot.
    fn replace_wanderer(&mut self, i: usize) {
        let region = match self.room {
            Some(k) => self.world.rooms[k].rect(),
            None => self.world.bounds(),
        };
        let mut rng = std::mem::replace(&mut self.wander_rng, ChaCha8Rng::seed_from_u64(0));
        let old = self.robots[i].p;
        // Keep it out of the way while searching.
        self.robots[i].p = V2::new(f64::INFINITY, f64::INFINITY);
        let gap = self.world.clearance.max(0.1);
        let spot = self.try_free_spot(&mut rng, &region, BODY_RADIUS, gap);
        let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.wander_rng = rng;
        match spot {
            Some(p) => {
                let r = &mut self.robots[i];
                r.p = p;
                r.h = V2::from_angle(heading);
                r.nbr_centre = V2::new(f64::INFINITY, f64::INFINITY);
                r.vel = V2::default();
                r.angvel = 0.0;
            }
            None => self.robots[i].p = old,
        }
        self.recompute_gap(i);
    }

    /// Every 192 ms of simulated time: the wanderers' control, the supervisor's room rule and
    /// IR collision count, the trajectory.
    fn tick(&mut self) {
        // The mission robot's IR as the robot would read it now (cached for `proximity`).
        let prox = self.proximity_now();
        let vmax = prox.iter().copied().max().unwrap_or(0);
        let high = vmax >= 2400;
        if high && !self.vmax_high {
            self.status.collisions_ir += 1;
            let p = self.robots[0].p;
            self.trajectory.ir_collisions.push([p.x, p.y]);
        }
        self.vmax_high = high;
        for k in 0..self.wanderers.len() {
            let i = k + 1;
            // Keep the dummy in the mission robot's room (paper §4.2).
            if self.wanderers[k].follow
                && self.room.is_some()
                && self.world.room_of(self.robots[i].p) != self.room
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

    /// IR readings of robot `i`.
    fn ir(&mut self, i: usize, noise: bool) -> [u16; 8] {
        self.refresh_nbr(i);
        let table = self.cfg.ir_table;
        let range = table.range();
        let rb = &self.robots[i];
        let (p, h) = (rb.p, rb.h);
        let rays = usize::from(self.cfg.ir_rays.max(1));
        let mut out = [0u16; 8];
        let mut zs = [0.0f64; 8];
        if noise {
            // Noise is addressed by time, not by how often the sensors are read: 8 words per
            // reading, at the control tick's slot (sequential ticks never seek) or, for reads
            // between ticks, in a separate stream at the substep's slot.
            let rng = &mut self.noise_rng;
            let (stream, pos) = if self.substeps.is_multiple_of(SUBSTEPS_PER_TICK) {
                (
                    self.noise_stream,
                    u128::from(self.substeps / SUBSTEPS_PER_TICK) * 8,
                )
            } else {
                (self.noise_stream + 1, u128::from(self.substeps) * 8)
            };
            if rng.get_stream() != stream {
                rng.set_stream(stream);
            }
            if rng.get_word_pos() != pos {
                rng.set_word_pos(pos);
            }
            for z in &mut zs {
                *z = gaussian(rng.next_u32());
            }
        }
        let rb = &self.robots[i];
        let nbr: &[u32] = if rb.gap > IR_REACH { &[] } else { &rb.nbr };
        let robots_near = self
            .robots
            .iter()
            .enumerate()
            .any(|(j, q)| j != i && (q.p - p).norm2() < (IR_REACH + 2.0 * BODY_RADIUS).powi(2));
        let movers_near = self.movers.iter().any(|&k| {
            self.statics[k].geom.signed_distance(p) < IR_REACH + BODY_RADIUS + CONTACT_EPS
        });
        if nbr.is_empty() && !robots_near && !movers_near {
            // Nothing within reach: every sensor reads the table's last row.
            let (v, n) = table.lookup(range);
            for (s, z) in zs.iter().enumerate() {
                out[s] = reading(v, n, if noise { *z } else { 0.0 });
            }
            return out;
        }
        for (s, z) in zs.iter().enumerate() {
            let mut value = 0.0;
            let mut rel = 0.0;
            for k in 0..rays {
                let (pos, dir) = self.ir_dirs[s * rays + k];
                let o = p + pos.rot(h);
                let u = dir.rot(h);
                let mut best = range;
                for &k in nbr {
                    let st = &self.statics[k as usize];
                    if st.active
                        && let Some(t) = st.geom.ray(o, u, best)
                    {
                        best = t;
                    }
                }
                for &k in &self.movers {
                    if let Some(t) = self.statics[k].geom.ray(o, u, best) {
                        best = t;
                    }
                }
                for (j, q) in self.robots.iter().enumerate() {
                    if j != i
                        && let Some(t) = crate::geom::ray_circle(o, u, q.p, BODY_RADIUS)
                    {
                        best = best.min(t);
                    }
                }
                let (v, n) = table.lookup(best);
                value += v;
                rel += n;
            }
            let inv = 1.0 / rays as f64;
            out[s] = reading(value * inv, rel * inv, if noise { *z } else { 0.0 });
        }
        out
    }

    fn camera_dirs(&mut self, width: u16, fov: f32) -> Vec<V2> {
        let key = (width, fov.to_bits());
        if (self.cam_cache.0, self.cam_cache.1) != key {
            let t = (f64::from(fov) / 2.0).tan();
            let dirs = (0..width)
                .map(|i| {
                    // Column 0 is the left edge: positive angles (counter-clockwise).
                    let ndc = 1.0 - (2.0 * f64::from(i) + 1.0) / f64::from(width);
                    V2::from_angle((ndc * t).atan())
                })
                .collect();
            self.cam_cache = (width, fov.to_bits(), dirs);
        }
        std::mem::take(&mut self.cam_cache.2)
    }

    fn camera_image(&mut self, width: u16, height: u16, fov: f32) -> Vec<u16> {
        let n = usize::from(width) * usize::from(height);
        if n == 0 {
            return Vec::new();
        }
        let dirs = self.camera_dirs(width, fov);
        let rb = &self.robots[0];
        let (p, h) = (rb.p, rb.h);
        let o = p + h * self.cfg.camera_x;
        let half = f64::from(fov) / 2.0;
        // Cull to the view wedge (conservative, with each shape's bounding circle).
        let mut cand = std::mem::take(&mut self.cand);
        cand.clear();
        let wedge = half < 1.5;
        let nl = V2::from_angle(half).rot(h).perp(); // inward normal of the left edge is -perp
        let nr = V2::from_angle(-half).rot(h).perp();
        for (k, s) in self.statics.iter().enumerate() {
            if !(s.visible && s.active) {
                continue;
            }
            let rel = s.bc - o;
            if wedge && (rel.dot(h) < -s.br || rel.dot(nl) > s.br || rel.dot(nr) < -s.br) {
                continue;
            }
            cand.push((s.geom.signed_distance(o).max(0.0), k as u32));
        }
        // Nearest first, so each column stops at the first shape that cannot beat its hit.
        cand.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let range = self.cfg.camera_range;
        let rkey = (width, height, fov.to_bits());
        if (self.cam_rows.0, self.cam_rows.1, self.cam_rows.2) != rkey {
            // Elevation slope of each row's centre (pinhole, square pixels).
            let tanv = half.tan() * f64::from(height) / f64::from(width);
            let cam_h = self.cfg.camera_height;
            let slopes = (0..height)
                .map(|r| {
                    let slope = (1.0 - (2.0 * f64::from(r) + 1.0) / f64::from(height)) * tanv;
                    // Forward distance at which this row meets the floor.
                    let floor_at = if slope < 0.0 {
                        cam_h / -slope
                    } else {
                        f64::INFINITY
                    };
                    (slope, floor_at)
                })
                .collect();
            self.cam_rows = (width, height, fov.to_bits(), slopes);
        }
        let slopes = std::mem::take(&mut self.cam_rows.3);
        let cam_h = self.cfg.camera_height;
        let floor = rgb565(self.world.floor_colour);
        let sky = rgb565(self.world.sky_colour);
        let mut img = vec![0u16; n];
        for (c, d) in dirs.iter().enumerate() {
            let u = d.rot(h);
            let mut best = range;
            let mut hit: Option<(u16, f64)> = None;
            for &(dmin, k) in &cand {
                if dmin >= best {
                    break;
                }
                let s = &self.statics[k as usize];
                if let Some(t) = s.geom.ray(o, u, best) {
                    best = t;
                    hit = Some((s.colour565, s.height));
                }
            }
            for q in &self.robots[1..] {
                if let Some(t) = crate::geom::ray_circle(o, u, q.p, BODY_RADIUS)
                    && t < best
                {
                    best = t;
                    hit = Some((rgb565(EPUCK_COLOUR), 0.05));
                }
            }
            let fwd = best * d.x;
            for (row, &(slope, floor_at)) in slopes.iter().enumerate() {
                let px = if floor_at < fwd {
                    floor
                } else {
                    match hit {
                        Some((col, ht)) if cam_h + fwd * slope <= ht => col,
                        _ if slope < 0.0 => floor,
                        _ => sky,
                    }
                };
                img[row * usize::from(width) + c] = px;
            }
        }
        self.cand = cand;
        self.cam_cache.2 = dirs;
        self.cam_rows.3 = slopes;
        img
    }
}

fn default_door_height(w: &World) -> f64 {
    w.walls.first().map_or(0.1, |s| s.height)
}

fn heading_or_random(deg: Option<f64>, rng: &mut ChaCha8Rng) -> f64 {
    match deg {
        Some(d) => d.to_radians(),
        None => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    }
}

fn robot_pose(r: &Robot) -> Pose {
    Pose {
        x: r.p.x,
        y: r.p.y,
        heading: r.h.angle(),
    }
}

/// `[r, g, b]` → RGB565 (`RRRRRGGGGGGBBBBB`).
pub const fn rgb565(c: [u8; 3]) -> u16 {
    ((c[0] as u16 >> 3) << 11) | ((c[1] as u16 >> 2) << 5) | (c[2] as u16 >> 3)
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
        self.camera_image(width, height, fov_rad)
    }

    fn steps(&self) -> [i32; 2] {
        let s = self.robots[0].steps_milli;
        [s[0].div_euclid(1000) as i32, s[1].div_euclid(1000) as i32]
    }

    fn set_steps(&mut self, left: i32, right: i32) {
        self.robots[0].steps_milli = [i64::from(left) * 1000, i64::from(right) * 1000];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_config_from_toml() {
        let c: SimConfig = toml::from_str("").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c, SimConfig::default());
        let c: SimConfig =
            toml::from_str("speed_limit = 1100\nir_table = \"new\"\nspeed_unit = \"webots\"")
                .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.speed_limit, 1100);
        assert_eq!(c.ir_table, IrTable::New);
        assert_eq!(c.speed_unit.rad_per_unit(), RAD_PER_WEBOTS_UNIT);
        let e = toml::from_str::<SimConfig>("ir_tabel = \"new\"").err();
        assert!(e.is_some_and(|e| e.to_string().contains("ir_tabel")));
        assert_eq!(SimConfig::epuck2().speed_limit, 1100);
    }

    /// The defaults, the e-puck2 setup and the configurations the tools build pass, and
    /// each passes in every built-in world (a validated configuration runs without a panic).
    #[test]
    fn sim_config_defaults_validate() {
        let mut ok = vec![SimConfig::default(), SimConfig::epuck2()];
        for physics in [Physics::Kinematic, Physics::Rapier] {
            ok.push(SimConfig {
                physics,
                record_trajectory: false,
                speed_unit: SpeedUnit::Webots,
                ir_table: IrTable::New,
                ..SimConfig::epuck2()
            });
        }
        // the edges of each interval are allowed
        ok.push(SimConfig {
            speed_limit: 1,
            ir_rays: 255,
            ir_aperture_rad: std::f64::consts::PI,
            camera_x: BODY_RADIUS,
            ..SimConfig::default()
        });
        ok.push(SimConfig {
            ir_rays: 5,
            ir_aperture_rad: 0.0,
            camera_x: 0.0,
            camera_height: 1e-6,
            camera_range: 1e-6,
            ..SimConfig::default()
        });
        for c in &ok {
            c.validate().unwrap_or_else(|e| panic!("{c:?}: {e}"));
        }
        let parsed: SimConfig = toml::from_str("").unwrap_or_else(|e| panic!("{e}"));
        parsed.validate().unwrap();
        for name in crate::BUILTIN_NAMES {
            let w = World::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            for c in &ok[..4] {
                let mut sim = Sim::with_config(&w, 1, *c);
                use crate::Body;
                sim.set_wheel_speeds(1100, 900);
                sim.advance(CONTROL_PERIOD);
                assert_eq!(sim.camera(15, 3, 0.3).len(), 45);
                let _ = sim.proximity();
            }
        }
    }

    /// One bad value per key: one line naming `sim.key = value` and the allowed interval.
    #[test]
    fn sim_config_validation_names_key_and_interval() {
        type Edit = fn(&mut SimConfig);
        let cases: [(Edit, &str); 14] = [
            (
                |c| c.speed_limit = 0,
                "sim.speed_limit = 0 is outside its allowed interval [1, 1100]",
            ),
            (
                |c| c.speed_limit = -1000,
                "sim.speed_limit = -1000 is outside its allowed interval [1, 1100]",
            ),
            (
                |c| c.speed_limit = i16::MIN,
                "sim.speed_limit = -32768 is outside its allowed interval [1, 1100]",
            ),
            (
                |c| c.speed_limit = 1101,
                "sim.speed_limit = 1101 is outside its allowed interval [1, 1100]",
            ),
            (
                |c| c.ir_rays = 0,
                "sim.ir_rays = 0 is outside its allowed interval [1, 255]",
            ),
            (
                |c| c.ir_aperture_rad = -0.1,
                "sim.ir_aperture_rad = -0.1 is outside its allowed interval [0, π]",
            ),
            (
                |c| c.ir_aperture_rad = 4.0,
                "sim.ir_aperture_rad = 4 is outside its allowed interval [0, π]",
            ),
            (
                |c| c.ir_aperture_rad = f64::NAN,
                "sim.ir_aperture_rad = NaN must be a finite number",
            ),
            (
                |c| c.camera_x = -0.01,
                "sim.camera_x = -0.01 is outside its allowed interval [0, 0.037]",
            ),
            (
                |c| c.camera_x = 0.5,
                "sim.camera_x = 0.5 is outside its allowed interval [0, 0.037]",
            ),
            (
                |c| c.camera_height = 0.0,
                "sim.camera_height = 0 is outside its allowed interval (0, ∞)",
            ),
            (
                |c| c.camera_height = f64::INFINITY,
                "sim.camera_height = inf must be a finite number",
            ),
            (
                |c| c.camera_range = -1.0,
                "sim.camera_range = -1 is outside its allowed interval (0, ∞)",
            ),
            (
                |c| c.camera_range = f64::NEG_INFINITY,
                "sim.camera_range = -inf must be a finite number",
            ),
        ];
        for (edit, want) in cases {
            let mut c = SimConfig::default();
            edit(&mut c);
            assert_eq!(c.validate().unwrap_err(), want);
        }
        // and from TOML, as the daemon reads it
        let c: SimConfig = toml::from_str("camera_range = -1.0").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            c.validate().unwrap_err(),
            "sim.camera_range = -1 is outside its allowed interval (0, ∞)"
        );
    }

    #[test]
    fn rgb565_packs_like_the_robot() {
        assert_eq!(rgb565([0, 0, 255]), 0x001F);
        assert_eq!(rgb565([255, 0, 0]), 0xF800);
        assert_eq!(rgb565([0, 255, 0]), 0x07E0);
        assert_eq!(SUBSTEP * SUBSTEPS_PER_TICK as u32, CONTROL_PERIOD);
    }
}
