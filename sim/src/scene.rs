//! The run's scene: the static (per-run) shapes built from the world — walls cut into short
//! pieces, boxes, cylinders, markers, doors, the target, the random obstacles — and the
//! robots' bodies, with the free-spot search that places them. Contacts (`contacts.rs`),
//! the sensors and the stepper all work on this one structure.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::epuck::{BODY_RADIUS, Pose, SUBSTEP_MS, rgb565};
use crate::geom::{Geom, V2};
use crate::kinematics::Arc;
use crate::physics::Physics;
use crate::world::{ObjectDynamics, Rect, World, box_geom, object_dynamics};

/// Longest wall piece (m).
const WALL_PIECE: f64 = 0.5;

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
    /// Mass and friction (rapier backend).
    pub(crate) dynamics: Option<ObjectDynamics>,
    /// `colour` in the camera's RGB565.
    pub(crate) colour565: u16,
    /// Bounding circle: centre and radius.
    pub(crate) bc: V2,
    pub(crate) br: f64,
}

impl Static {
    /// A shape of `kind`: solid unless a marker, active unless a door.
    pub(crate) fn new(geom: Geom, colour: [u8; 3], height: f64, kind: StaticKind) -> Static {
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

    /// With the world's dynamics; moving if movable on the rapier backend.
    pub(crate) fn with_dynamics(mut self, d: ObjectDynamics, physics: Physics) -> Static {
        self.moving = d.movable && physics != Physics::Kinematic;
        self.dynamics = Some(d);
        self
    }

    /// Move a movable object (rapier backend).
    #[cfg(feature = "rapier")]
    pub(crate) fn set_pose(&mut self, c: V2, rot: V2) {
        self.geom = match self.geom {
            Geom::Circle { r, .. } => Geom::Circle { c, r },
            Geom::Box { half, .. } => Geom::Box { c, half, rot },
            g @ Geom::Segment { .. } => g,
        };
        self.bc = c;
    }
}

/// One robot's body: pose, wheels, odometry, its neighbour list and gap bound (contacts), and
/// its velocity on the rapier backend.
#[derive(Debug, Clone)]
pub(crate) struct Robot {
    pub(crate) p: V2,
    pub(crate) h: V2,
    pub(crate) wheels: (i16, i16),
    pub(crate) arc: Arc,
    pub(crate) steps_milli: [i64; 2],
    pub(crate) nbr_centre: V2,
    pub(crate) nbr: Vec<u32>,
    /// A lower bound on the gap (m) between the body and every active solid static shape,
    /// capped at the contacts' `GAP_CAP`; kept up to date by subtracting each
    /// substep's displacement.
    pub(crate) gap: f64,
    /// Velocity (m/s; rapier backend).
    pub(crate) vel: V2,
    /// Angular velocity (rad/s; rapier backend).
    pub(crate) angvel: f64,
}

impl Robot {
    pub(crate) fn new(p: V2, heading: f64) -> Robot {
        Robot {
            p,
            h: V2::from_angle(heading),
            wheels: (0, 0),
            arc: Arc::STILL,
            steps_milli: [0; 2],
            nbr_centre: V2::new(f64::INFINITY, f64::INFINITY),
            nbr: Vec::new(),
            gap: f64::NEG_INFINITY,
            vel: V2::default(),
            angvel: 0.0,
        }
    }

    /// The pose (heading in radians).
    pub(crate) fn pose(&self) -> Pose {
        Pose {
            x: self.p.x,
            y: self.p.y,
            heading: self.h.angle(),
        }
    }

    /// Odometry: one substep of the wheels' steps (counted in milli-steps).
    #[inline]
    pub(crate) fn count_steps(&mut self) {
        let (l, r) = self.wheels;
        self.steps_milli[0] += i64::from(l) * SUBSTEP_MS;
        self.steps_milli[1] += i64::from(r) * SUBSTEP_MS;
    }

    /// Forget the neighbour list and the velocity after a jump to a new place.
    pub(crate) fn teleported(&mut self) {
        self.nbr_centre = V2::new(f64::INFINITY, f64::INFINITY);
        self.vel = V2::default();
        self.angvel = 0.0;
    }
}

/// The statics and robots of the current run (robot 0 is the mission robot).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scene {
    pub(crate) statics: Vec<Static>,
    pub(crate) robots: Vec<Robot>,
    /// Indices of the statics that move this run (rapier backend).
    pub(crate) movers: Vec<usize>,
    /// The bounding circles of the visible statics that do not move, packed for the camera's
    /// wedge test (built by [`Scene::index_statics`]; whether each is active is read from
    /// the static).
    pub(crate) view: ViewBounds,
}

/// The bounding circles of the visible, unmoving statics (see [`Scene::view`]) as columns,
/// so that the camera's wedge test runs over plain arrays of numbers.
#[derive(Debug, Clone, Default)]
pub(crate) struct ViewBounds {
    /// Centre x of each.
    pub(crate) x: Vec<f64>,
    /// Centre y of each.
    pub(crate) y: Vec<f64>,
    /// Radius of each.
    pub(crate) r: Vec<f64>,
    /// The static's index.
    pub(crate) k: Vec<u32>,
}

/// The world's fixed shapes for one run (walls in pieces, boxes, cylinders, markers, doors):
/// the statics and the indices of the doors among them.
pub(crate) fn fixed_statics(w: &World, physics: Physics) -> (Vec<Static>, Vec<usize>) {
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
    let mut doors = Vec::new();
    for d in &w.doors {
        doors.push(statics.len());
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
    (statics, doors)
}

/// Doors are as tall as the first wall (0.1 m without walls).
fn default_door_height(w: &World) -> f64 {
    w.walls.first().map_or(0.1, |s| s.height)
}

/// `deg` in radians, or a uniformly random heading.
pub(crate) fn heading_or_random(deg: Option<f64>, rng: &mut ChaCha8Rng) -> f64 {
    match deg {
        Some(d) => d.to_radians(),
        None => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    }
}

impl Scene {
    /// Index the run's statics once they are all placed: the movers and the camera's view
    /// bounds. Call again whenever statics are added or removed.
    pub(crate) fn index_statics(&mut self) {
        self.movers = (0..self.statics.len())
            .filter(|&k| self.statics[k].moving)
            .collect();
        let view = &mut self.view;
        view.x.clear();
        view.y.clear();
        view.r.clear();
        view.k.clear();
        for (k, s) in self.statics.iter().enumerate() {
            if s.visible && !s.moving {
                view.x.push(s.bc.x);
                view.y.push(s.bc.y);
                view.r.push(s.br);
                view.k.push(k as u32);
            }
        }
    }

    /// Is a disc of radius `r` at `p` clear of everything solid by `gap`?
    pub(crate) fn spot_is_free(&self, p: V2, r: f64, gap: f64) -> bool {
        self.statics
            .iter()
            .filter(|s| s.solid)
            .all(|s| s.geom.signed_distance(p) >= r + gap)
            && self
                .robots
                .iter()
                .all(|q| (q.p - p).norm() >= r + BODY_RADIUS + gap)
    }

    /// A random spot in `region` for a disc of radius `r`, clear by `gap` (then by 0) if
    /// one is found in 2000 tries.
    pub(crate) fn try_free_spot(
        &self,
        rng: &mut ChaCha8Rng,
        region: &Rect,
        r: f64,
        gap: f64,
    ) -> Option<V2> {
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

    /// [`Self::try_free_spot`], or the region's centre.
    pub(crate) fn free_spot(&self, rng: &mut ChaCha8Rng, region: &Rect, r: f64, gap: f64) -> V2 {
        self.try_free_spot(rng, region, r, gap).unwrap_or(V2::new(
            (region.min[0] + region.max[0]) / 2.0,
            (region.min[1] + region.max[1]) / 2.0,
        ))
    }
}
