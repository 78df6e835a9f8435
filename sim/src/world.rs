//! Worlds as TOML data files: the schema, loading, validation and the five built-in worlds.
//!
//! # Schema
//!
//! Coordinates are metres, x east, y north; angles are degrees counter-clockwise from east;
//! colours are `[r, g, b]` bytes. Every table rejects unknown fields. All top-level keys
//! are optional except `name`; a world needs at least one solid object.
//!
//! ```toml
//! name = "my-world"                     # required
//! description = "free text"
//! ambient = 3800                        # ambient-light reading (0 bright .. 4095 dark)
//! floor_colour = [120, 120, 120]        # what the camera sees below the horizon
//! sky_colour = [235, 235, 235]          # above objects / nothing hit
//! clearance = 0.05                      # min free gap (m) between randomly placed things
//!
//! [robot]                               # the mission robot's start: `at` or `region`
//! at = [0.2, 0.5]                       #   fixed start
//! region = { min = [0, 0], max = [1, 1] } # or uniform in a rectangle, new every run
//! heading_deg = 0.0                     # omitted: uniform random, new every run
//!
//! [[rooms]]                             # axis-aligned rooms (doors and wanderers use them)
//! name = "room 1"
//! min = [0, 0]
//! max = [1, 1]
//!
//! [[walls]]                             # zero-thickness wall segments
//! a = [0, 0]
//! b = [3, 0]
//! colour = [220, 220, 220]              # default light grey
//! height = 0.1                          # m, default 0.1
//!
//! [[boxes]]                             # rectangular obstacles
//! center = [0.5, 0.5]
//! size = [0.1, 0.2]                     # full width (along its own x) and depth
//! angle_deg = 0.0
//! colour = [150, 90, 40]                # default brown
//! height = 0.1
//!
//! [[cylinders]]                         # pillars and round obstacles
//! center = [0.5, 0.5]
//! radius = 0.05
//! colour = [150, 90, 40]
//! height = 0.1
//!
//! [[markers]]                           # paint on a wall: seen by the camera only
//! a = [1.0, 0.1]
//! b = [1.0, 0.15]
//! colour = [0, 0, 255]                  # default blue
//! height = 0.1
//!
//! [[doors]]                             # open at the start of a run; closes (becomes a
//! a = [1, 0.4]                          # wall) once the robot has passed from room `from`
//! b = [1, 0.55]                         # into room `to` and is clear of the doorway
//! from = 0
//! to = 1
//!
//! [finish]                              # finish line (floor paint): crossing it = finished
//! a = [2.8, 0]
//! b = [2.8, 1]
//!
//! [target]                              # the blue target block / ball: `at` or `region`
//! shape = "box"                         # "box" or "cylinder"
//! size = 0.06                           # side or diameter (m)
//! colour = [0, 0, 255]
//! height = 0.06
//! region = { min = [0.1, 1.0], max = [1.4, 1.4] }
//! reach = 0.03                          # reached when the robot's body is this close
//!
//! [[random_obstacles]]                  # `count` obstacles re-placed every run
//! count = 3
//! shape = "cylinder"                    # or "box" (random angle)
//! size = [0.05, 0.12]                   # [min, max] side or diameter
//! region = { min = [0.1, 0.1], max = [1.1, 1.1] }
//! colour = [150, 90, 40]
//! height = 0.1
//!
//! [[wanderers]]                         # dummy e-pucks running a wander/avoid controller
//! region = { min = [0, 0], max = [1, 1] } # or `at = [x, y]` (+ optional heading_deg)
//! follow_robot = true                   # kept in the mission robot's room (paper §4.2)
//! speed = 300                           # cruise speed, steps/s
//!
//! [dynamics]                            # rapier backend only (docs/physics.md); defaults:
//! robot_mass = 0.16                     # kg per e-puck (mission robot and wanderers)
//! wheel_grip = 0.8                      # tyre friction: Δv ≤ grip·g·dt, beyond it wheels slip
//! robot_friction = 0.3                  # contact friction of the e-puck's body
//! wall_friction = 0.3                   # contact friction of walls and doors
//! ```
//!
//! Boxes, cylinders, the target and random obstacles also take these keys, used only by the
//! rapier backend (the kinematic backend keeps every object fixed), so every world runs
//! unchanged on both:
//!
//! ```toml
//! movable = false                       # true: a dynamic body the robots push (pen's ball)
//! mass = 0.03                           # kg; absent: density × area × height
//! density = 400.0                       # kg/m³
//! friction = 0.4                        # contact friction against robots / objects
//! floor_friction = 0.3                  # Coulomb floor friction: decelerates at μ·g
//! ```
//!
//! The paper gives none of the sizes (they are only in its Figs 2–6); the built-in worlds
//! take the \[PROPOSED\] parametric layouts of docs/algorithm.md §8.2 (1 m rooms, 0.15 m doors,
//! 0.05 m markers, a 1.5 m STL arena with four pillars and a 0.06 m block, the 1.26 m pen).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::geom::{Geom, V2};

/// Light grey walls.
pub const WALL_COLOUR: [u8; 3] = [220, 220, 220];
/// Brown obstacles.
pub const OBSTACLE_COLOUR: [u8; 3] = [150, 90, 40];
/// Pure blue markers / targets (what the blob finder looks for).
pub const BLUE: [u8; 3] = [0, 0, 255];

fn default_ambient() -> u16 {
    3800
}
fn default_floor() -> [u8; 3] {
    [120, 120, 120]
}
fn default_sky() -> [u8; 3] {
    [235, 235, 235]
}
fn default_clearance() -> f64 {
    0.05
}
fn default_wall_colour() -> [u8; 3] {
    WALL_COLOUR
}
fn default_obstacle_colour() -> [u8; 3] {
    OBSTACLE_COLOUR
}
fn default_blue() -> [u8; 3] {
    BLUE
}
fn default_height() -> f64 {
    0.1
}
fn default_target_size() -> f64 {
    0.06
}
fn default_target_height() -> f64 {
    0.06
}
fn default_reach() -> f64 {
    0.03
}
fn default_true() -> bool {
    true
}
fn default_wander_speed() -> i16 {
    300
}
fn default_density() -> f64 {
    400.0
}
fn default_friction() -> f64 {
    0.4
}
fn default_floor_friction() -> f64 {
    0.3
}
fn default_robot_mass() -> f64 {
    0.16
}
fn default_wheel_grip() -> f64 {
    0.8
}
fn default_robot_friction() -> f64 {
    0.3
}
fn default_wall_friction() -> f64 {
    0.3
}

/// What a movable object needs from its spec: mass (kg), contact friction, floor friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectDynamics {
    /// Mass (kg).
    pub mass: f64,
    /// Contact friction coefficient.
    pub friction: f64,
    /// Floor (Coulomb) friction coefficient.
    pub floor_friction: f64,
    /// Pushed by robots on the rapier backend.
    pub movable: bool,
}

/// The robots' and walls' dynamics (`[dynamics]`, rapier backend only; every field defaulted).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsSpec {
    /// Mass of an e-puck (kg).
    #[serde(default = "default_robot_mass")]
    pub robot_mass: f64,
    /// Tyre–floor friction coefficient: the most the wheels can change the body's velocity
    /// is `wheel_grip · g` per second; beyond that they slip.
    #[serde(default = "default_wheel_grip")]
    pub wheel_grip: f64,
    /// Contact friction coefficient of the e-puck's body.
    #[serde(default = "default_robot_friction")]
    pub robot_friction: f64,
    /// Contact friction coefficient of walls and doors.
    #[serde(default = "default_wall_friction")]
    pub wall_friction: f64,
}

impl Default for DynamicsSpec {
    fn default() -> Self {
        DynamicsSpec {
            robot_mass: default_robot_mass(),
            wheel_grip: default_wheel_grip(),
            robot_friction: default_robot_friction(),
            wall_friction: default_wall_friction(),
        }
    }
}

/// An axis-aligned rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rect {
    /// South-west corner.
    pub min: [f64; 2],
    /// North-east corner.
    pub max: [f64; 2],
}

impl Rect {
    /// Is `p` inside (closed)?
    pub fn contains(&self, p: V2) -> bool {
        p.x >= self.min[0] && p.x <= self.max[0] && p.y >= self.min[1] && p.y <= self.max[1]
    }
}

/// The mission robot's start (`[robot]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Fixed start position.
    #[serde(default)]
    pub at: Option<[f64; 2]>,
    /// Random start in this rectangle, new every run.
    #[serde(default)]
    pub region: Option<Rect>,
    /// Start heading; random every run if absent.
    #[serde(default)]
    pub heading_deg: Option<f64>,
}

/// A room (`[[rooms]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomSpec {
    /// Name for messages.
    #[serde(default)]
    pub name: String,
    /// South-west corner.
    pub min: [f64; 2],
    /// North-east corner.
    pub max: [f64; 2],
}

impl RoomSpec {
    /// The room as a rectangle.
    pub fn rect(&self) -> Rect {
        Rect {
            min: self.min,
            max: self.max,
        }
    }
}

/// A wall segment or a marker (`[[walls]]`, `[[markers]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// One end.
    pub a: [f64; 2],
    /// The other end.
    pub b: [f64; 2],
    /// Colour seen by the camera.
    #[serde(default = "default_wall_colour")]
    pub colour: [u8; 3],
    /// Height (m) for the camera.
    #[serde(default = "default_height")]
    pub height: f64,
}

/// A marker painted on a wall (`[[markers]]`): visible to the camera, not solid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerSpec {
    /// One end.
    pub a: [f64; 2],
    /// The other end.
    pub b: [f64; 2],
    /// Colour (default blue).
    #[serde(default = "default_blue")]
    pub colour: [u8; 3],
    /// Height (m).
    #[serde(default = "default_height")]
    pub height: f64,
}

/// A box obstacle (`[[boxes]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Centre.
    pub center: [f64; 2],
    /// Full size along the box's own x and y.
    pub size: [f64; 2],
    /// Orientation.
    #[serde(default)]
    pub angle_deg: f64,
    /// Colour.
    #[serde(default = "default_obstacle_colour")]
    pub colour: [u8; 3],
    /// Height (m).
    #[serde(default = "default_height")]
    pub height: f64,
    /// rapier backend: pushed by robots instead of fixed (the kinematic backend keeps every
    /// object fixed).
    #[serde(default)]
    pub movable: bool,
    /// rapier backend: mass (kg) of a movable object; default `density` × volume.
    #[serde(default)]
    pub mass: Option<f64>,
    /// rapier backend: density (kg/m³) when `mass` is absent.
    #[serde(default = "default_density")]
    pub density: f64,
    /// rapier backend: contact friction coefficient against robots and other objects.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// rapier backend: Coulomb friction against the floor of a movable object (it
    /// decelerates at `floor_friction · g`).
    #[serde(default = "default_floor_friction")]
    pub floor_friction: f64,
}

/// A cylinder (`[[cylinders]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// Centre.
    pub center: [f64; 2],
    /// Radius (m).
    pub radius: f64,
    /// Colour.
    #[serde(default = "default_obstacle_colour")]
    pub colour: [u8; 3],
    /// Height (m).
    #[serde(default = "default_height")]
    pub height: f64,
    /// rapier backend: pushed by robots instead of fixed (the kinematic backend keeps every
    /// object fixed).
    #[serde(default)]
    pub movable: bool,
    /// rapier backend: mass (kg) of a movable object; default `density` × volume.
    #[serde(default)]
    pub mass: Option<f64>,
    /// rapier backend: density (kg/m³) when `mass` is absent.
    #[serde(default = "default_density")]
    pub density: f64,
    /// rapier backend: contact friction coefficient against robots and other objects.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// rapier backend: Coulomb friction against the floor of a movable object (it
    /// decelerates at `floor_friction · g`).
    #[serde(default = "default_floor_friction")]
    pub floor_friction: f64,
}

/// A door (`[[doors]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoorSpec {
    /// One end of the doorway.
    pub a: [f64; 2],
    /// The other end.
    pub b: [f64; 2],
    /// Index of the room the robot comes from.
    pub from: usize,
    /// Index of the room it enters; the door closes behind it.
    pub to: usize,
    /// Colour of the closed door.
    #[serde(default = "default_wall_colour")]
    pub colour: [u8; 3],
}

/// The finish line (`[finish]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinishSpec {
    /// One end.
    pub a: [f64; 2],
    /// The other end.
    pub b: [f64; 2],
}

/// Shape of a target or random obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    /// A square box (random angle for random obstacles, axis-aligned for targets).
    #[default]
    Box,
    /// A cylinder / ball.
    Cylinder,
}

/// The target (`[target]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Box (block) or cylinder (ball).
    #[serde(default)]
    pub shape: ShapeKind,
    /// Side or diameter (m).
    #[serde(default = "default_target_size")]
    pub size: f64,
    /// Colour (default blue).
    #[serde(default = "default_blue")]
    pub colour: [u8; 3],
    /// Height (m).
    #[serde(default = "default_target_height")]
    pub height: f64,
    /// Fixed position.
    #[serde(default)]
    pub at: Option<[f64; 2]>,
    /// Random position in this rectangle, new every run.
    #[serde(default)]
    pub region: Option<Rect>,
    /// Gap (m) between the robot's body and the target that counts as reached.
    #[serde(default = "default_reach")]
    pub reach: f64,
    /// rapier backend: pushed by robots instead of fixed (the kinematic backend keeps every
    /// object fixed).
    #[serde(default)]
    pub movable: bool,
    /// rapier backend: mass (kg) of a movable object; default `density` × volume.
    #[serde(default)]
    pub mass: Option<f64>,
    /// rapier backend: density (kg/m³) when `mass` is absent.
    #[serde(default = "default_density")]
    pub density: f64,
    /// rapier backend: contact friction coefficient against robots and other objects.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// rapier backend: Coulomb friction against the floor of a movable object (it
    /// decelerates at `floor_friction · g`).
    #[serde(default = "default_floor_friction")]
    pub floor_friction: f64,
}

/// Obstacles re-placed at random every run (`[[random_obstacles]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomObstaclesSpec {
    /// How many.
    pub count: u32,
    /// Box or cylinder.
    #[serde(default)]
    pub shape: ShapeKind,
    /// `[min, max]` side or diameter (m).
    pub size: [f64; 2],
    /// Where.
    pub region: Rect,
    /// Colour.
    #[serde(default = "default_obstacle_colour")]
    pub colour: [u8; 3],
    /// Height (m).
    #[serde(default = "default_height")]
    pub height: f64,
    /// rapier backend: pushed by robots instead of fixed (the kinematic backend keeps every
    /// object fixed).
    #[serde(default)]
    pub movable: bool,
    /// rapier backend: mass (kg) of a movable object; default `density` × volume.
    #[serde(default)]
    pub mass: Option<f64>,
    /// rapier backend: density (kg/m³) when `mass` is absent.
    #[serde(default = "default_density")]
    pub density: f64,
    /// rapier backend: contact friction coefficient against robots and other objects.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// rapier backend: Coulomb friction against the floor of a movable object (it
    /// decelerates at `floor_friction · g`).
    #[serde(default = "default_floor_friction")]
    pub floor_friction: f64,
}

/// A wandering dummy e-puck (`[[wanderers]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WandererSpec {
    /// Fixed start.
    #[serde(default)]
    pub at: Option<[f64; 2]>,
    /// Random start in this rectangle.
    #[serde(default)]
    pub region: Option<Rect>,
    /// Start heading; random if absent.
    #[serde(default)]
    pub heading_deg: Option<f64>,
    /// Keep it in the mission robot's room (re-placed there when either changes room).
    #[serde(default = "default_true")]
    pub follow_robot: bool,
    /// Cruise speed in steps/s.
    #[serde(default = "default_wander_speed")]
    pub speed: i16,
}

/// A world: static geometry, rooms and doors, the finish line or target, and the rules for
/// placing the robot, target, random obstacles and wanderers every run. See the module docs
/// for the TOML schema.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Ambient-light reading returned by all 8 sensors.
    #[serde(default = "default_ambient")]
    pub ambient: u16,
    /// Floor colour (camera, below the horizon).
    #[serde(default = "default_floor")]
    pub floor_colour: [u8; 3],
    /// Background colour (camera, nothing hit / above objects).
    #[serde(default = "default_sky")]
    pub sky_colour: [u8; 3],
    /// Min free gap (m) between randomly placed things.
    #[serde(default = "default_clearance")]
    pub clearance: f64,
    /// The mission robot's start.
    pub robot: RobotSpec,
    /// Rooms.
    #[serde(default)]
    pub rooms: Vec<RoomSpec>,
    /// Wall segments.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Box obstacles.
    #[serde(default)]
    pub boxes: Vec<BoxSpec>,
    /// Cylinders.
    #[serde(default)]
    pub cylinders: Vec<CylinderSpec>,
    /// Markers (paint).
    #[serde(default)]
    pub markers: Vec<MarkerSpec>,
    /// Doors.
    #[serde(default)]
    pub doors: Vec<DoorSpec>,
    /// Finish line.
    #[serde(default)]
    pub finish: Option<FinishSpec>,
    /// Target.
    #[serde(default)]
    pub target: Option<TargetSpec>,
    /// Obstacles re-placed every run.
    #[serde(default)]
    pub random_obstacles: Vec<RandomObstaclesSpec>,
    /// Wandering dummies.
    #[serde(default)]
    pub wanderers: Vec<WandererSpec>,
    /// Robot and wall dynamics for the rapier backend.
    #[serde(default)]
    pub dynamics: DynamicsSpec,
}

/// Why a world could not be loaded. Displays as one line naming the source and the field.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// Not a built-in name (and not a file).
    #[error("unknown world {0:?}: expected one of {names} or a .toml file", names = BUILTIN_NAMES.join(", "))]
    Unknown(String),
    /// The file could not be read.
    #[error("{origin}: {source}")]
    Io {
        /// The path.
        origin: String,
        /// The error.
        source: std::io::Error,
    },
    /// Not valid TOML or not the schema.
    #[error("{origin}:{line}:{column}: {message}")]
    Parse {
        /// File name or "built-in NAME".
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// toml's message (names the field).
        message: String,
    },
    /// Parsed but inconsistent.
    #[error("{origin}: {field}: {message}")]
    Invalid {
        /// File name or "built-in NAME".
        origin: String,
        /// The field, e.g. `doors[1].to`.
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
}

/// The names of the built-in worlds.
pub const BUILTIN_NAMES: [&str; 5] = ["world1", "world2", "world3", "world4", "pen"];

fn builtin_text(name: &str) -> Option<&'static str> {
    Some(match name {
        "world1" => include_str!("../worlds/world1.toml"),
        "world2" => include_str!("../worlds/world2.toml"),
        "world3" => include_str!("../worlds/world3.toml"),
        "world4" => include_str!("../worlds/world4.toml"),
        "pen" => include_str!("../worlds/pen.toml"),
        _ => return None,
    })
}

impl World {
    /// One of the built-in worlds ([`BUILTIN_NAMES`]).
    pub fn builtin(name: &str) -> Result<World, WorldError> {
        let text = builtin_text(name).ok_or_else(|| WorldError::Unknown(name.to_string()))?;
        World::parse(text, &format!("built-in world {name}"))
    }

    /// Load a world file.
    pub fn from_file(path: &Path) -> Result<World, WorldError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| WorldError::Io {
            origin: origin.clone(),
            source,
        })?;
        World::parse(&text, &origin)
    }

    /// Parse a world from TOML text.
    pub fn from_toml_str(text: &str) -> Result<World, WorldError> {
        World::parse(text, "<world>")
    }

    /// A built-in name, or else a file path (what `--world NAME|FILE` takes).
    pub fn load(name_or_path: &str) -> Result<World, WorldError> {
        if builtin_text(name_or_path).is_some() {
            return World::builtin(name_or_path);
        }
        let p = Path::new(name_or_path);
        if p.exists() || name_or_path.ends_with(".toml") {
            World::from_file(p)
        } else {
            Err(WorldError::Unknown(name_or_path.to_string()))
        }
    }

    fn parse(text: &str, origin: &str) -> Result<World, WorldError> {
        let world: World = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
            WorldError::Parse {
                origin: origin.to_string(),
                line,
                column,
                message: e.message().trim().replace('\n', " "),
            }
        })?;
        world
            .validate()
            .map_err(|(field, message)| WorldError::Invalid {
                origin: origin.to_string(),
                field,
                message,
            })?;
        Ok(world)
    }

    /// Index of the room containing `p`, if any.
    pub fn room_of(&self, p: V2) -> Option<usize> {
        self.rooms.iter().position(|r| r.rect().contains(p))
    }

    /// The bounding rectangle of all geometry and rooms.
    pub fn bounds(&self) -> Rect {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        let mut add = |p: [f64; 2], r: f64| {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i] - r);
                hi[i] = hi[i].max(p[i] + r);
            }
        };
        for w in &self.walls {
            add(w.a, 0.0);
            add(w.b, 0.0);
        }
        for r in &self.rooms {
            add(r.min, 0.0);
            add(r.max, 0.0);
        }
        for b in &self.boxes {
            add(b.center, b.size[0].hypot(b.size[1]) / 2.0);
        }
        for c in &self.cylinders {
            add(c.center, c.radius);
        }
        if !lo[0].is_finite() {
            return Rect {
                min: [0.0, 0.0],
                max: [1.0, 1.0],
            };
        }
        Rect { min: lo, max: hi }
    }

    /// The fixed solid shapes (walls, boxes, cylinders), for validation and tests.
    pub(crate) fn fixed_solids(&self) -> Vec<(String, Geom)> {
        let mut v = Vec::new();
        for (i, w) in self.walls.iter().enumerate() {
            v.push((
                format!("walls[{i}]"),
                Geom::Segment {
                    a: V2::from_arr(w.a),
                    b: V2::from_arr(w.b),
                },
            ));
        }
        for (i, b) in self.boxes.iter().enumerate() {
            v.push((format!("boxes[{i}]"), box_geom(b)));
        }
        for (i, c) in self.cylinders.iter().enumerate() {
            v.push((
                format!("cylinders[{i}]"),
                Geom::Circle {
                    c: V2::from_arr(c.center),
                    r: c.radius,
                },
            ));
        }
        v
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let bad = |f: String, m: String| Err((f, m));
        let pt = |f: &str, p: [f64; 2]| -> Result<(), (String, String)> {
            if p[0].is_finite() && p[1].is_finite() {
                Ok(())
            } else {
                Err((f.to_string(), format!("{p:?} is not a finite point")))
            }
        };
        let pos = |f: &str, x: f64| -> Result<(), (String, String)> {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err((
                    f.to_string(),
                    format!("{x} must be a positive number of metres"),
                ))
            }
        };
        let rect = |f: &str, r: &Rect| -> Result<(), (String, String)> {
            pt(&format!("{f}.min"), r.min)?;
            pt(&format!("{f}.max"), r.max)?;
            if r.min[0] < r.max[0] && r.min[1] < r.max[1] {
                Ok(())
            } else {
                Err((
                    f.to_string(),
                    format!("min {:?} must be south-west of max {:?}", r.min, r.max),
                ))
            }
        };
        let place = |f: &str, at: &Option<[f64; 2]>, region: &Option<Rect>| match (at, region) {
            (Some(p), None) => pt(&format!("{f}.at"), *p),
            (None, Some(r)) => rect(&format!("{f}.region"), r),
            (Some(_), Some(_)) => Err((f.to_string(), "give `at` or `region`, not both".into())),
            (None, None) => Err((f.to_string(), "missing `at` or `region`".into())),
        };
        if self.name.trim().is_empty() {
            return bad("name".into(), "must not be empty".into());
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return bad(
                "clearance".into(),
                format!("{} must be ≥ 0", self.clearance),
            );
        }
        if self.ambient > 4095 {
            return bad("ambient".into(), format!("{} is above 4095", self.ambient));
        }
        place("robot", &self.robot.at, &self.robot.region)?;
        if let Some(h) = self.robot.heading_deg
            && !h.is_finite()
        {
            return bad("robot.heading_deg".into(), format!("{h} is not finite"));
        }
        for (i, r) in self.rooms.iter().enumerate() {
            rect(&format!("rooms[{i}]"), &r.rect())?;
        }
        for (i, w) in self.walls.iter().enumerate() {
            pt(&format!("walls[{i}].a"), w.a)?;
            pt(&format!("walls[{i}].b"), w.b)?;
            if w.a == w.b {
                return bad(format!("walls[{i}]"), format!("a = b = {:?}", w.a));
            }
            pos(&format!("walls[{i}].height"), w.height)?;
        }
        for (i, m) in self.markers.iter().enumerate() {
            pt(&format!("markers[{i}].a"), m.a)?;
            pt(&format!("markers[{i}].b"), m.b)?;
            pos(&format!("markers[{i}].height"), m.height)?;
        }
        for (i, b) in self.boxes.iter().enumerate() {
            pt(&format!("boxes[{i}].center"), b.center)?;
            pos(&format!("boxes[{i}].size[0]"), b.size[0])?;
            pos(&format!("boxes[{i}].size[1]"), b.size[1])?;
            pos(&format!("boxes[{i}].height"), b.height)?;
            if !b.angle_deg.is_finite() {
                return bad(format!("boxes[{i}].angle_deg"), format!("{}", b.angle_deg));
            }
        }
        for (i, c) in self.cylinders.iter().enumerate() {
            pt(&format!("cylinders[{i}].center"), c.center)?;
            pos(&format!("cylinders[{i}].radius"), c.radius)?;
            pos(&format!("cylinders[{i}].height"), c.height)?;
        }
        for (i, d) in self.doors.iter().enumerate() {
            pt(&format!("doors[{i}].a"), d.a)?;
            pt(&format!("doors[{i}].b"), d.b)?;
            for (f, r) in [("from", d.from), ("to", d.to)] {
                if r >= self.rooms.len() {
                    return bad(
                        format!("doors[{i}].{f}"),
                        format!("room {r} does not exist ({} rooms)", self.rooms.len()),
                    );
                }
            }
            if d.from == d.to {
                return bad(format!("doors[{i}].to"), format!("{} equals `from`", d.to));
            }
        }
        if let Some(f) = &self.finish {
            pt("finish.a", f.a)?;
            pt("finish.b", f.b)?;
        }
        if let Some(t) = &self.target {
            place("target", &t.at, &t.region)?;
            pos("target.size", t.size)?;
            pos("target.height", t.height)?;
            if !(t.reach.is_finite() && t.reach >= 0.0) {
                return bad("target.reach".into(), format!("{} must be ≥ 0", t.reach));
            }
        }
        for (i, r) in self.random_obstacles.iter().enumerate() {
            let f = format!("random_obstacles[{i}]");
            rect(&format!("{f}.region"), &r.region)?;
            pos(&format!("{f}.size[0]"), r.size[0])?;
            pos(&format!("{f}.size[1]"), r.size[1])?;
            if r.size[0] > r.size[1] {
                return bad(
                    format!("{f}.size"),
                    format!("min {} > max {}", r.size[0], r.size[1]),
                );
            }
            pos(&format!("{f}.height"), r.height)?;
            if r.count > 1000 {
                return bad(
                    format!("{f}.count"),
                    format!("{} is more than 1000", r.count),
                );
            }
        }
        for (i, w) in self.wanderers.iter().enumerate() {
            let f = format!("wanderers[{i}]");
            // A follower may omit its start: it starts in the robot's room.
            let optional = w.follow_robot && !self.rooms.is_empty();
            if !optional || w.at.is_some() || w.region.is_some() {
                place(&f, &w.at, &w.region)?;
            }
            if !(0..=1100).contains(&w.speed) {
                return bad(
                    format!("{f}.speed"),
                    format!("{} is outside 0..=1100", w.speed),
                );
            }
        }
        for (i, b) in self.boxes.iter().enumerate() {
            check_dynamics(
                &format!("boxes[{i}]"),
                b.mass,
                b.density,
                b.friction,
                b.floor_friction,
            )?;
        }
        for (i, c) in self.cylinders.iter().enumerate() {
            check_dynamics(
                &format!("cylinders[{i}]"),
                c.mass,
                c.density,
                c.friction,
                c.floor_friction,
            )?;
        }
        if let Some(t) = &self.target {
            check_dynamics("target", t.mass, t.density, t.friction, t.floor_friction)?;
        }
        for (i, r) in self.random_obstacles.iter().enumerate() {
            check_dynamics(
                &format!("random_obstacles[{i}]"),
                r.mass,
                r.density,
                r.friction,
                r.floor_friction,
            )?;
        }
        let d = &self.dynamics;
        for (k, v, lo) in [
            ("robot_mass", d.robot_mass, 1e-3),
            ("wheel_grip", d.wheel_grip, 1e-3),
            ("robot_friction", d.robot_friction, 0.0),
            ("wall_friction", d.wall_friction, 0.0),
        ] {
            if !(v.is_finite() && v >= lo && v <= 10.0) {
                return bad(format!("dynamics.{k}"), format!("{v} must be in {lo}..=10"));
            }
        }
        if self.fixed_solids().is_empty() {
            return bad("walls".into(), "the world has no solid objects".into());
        }
        // A fixed start must not overlap anything solid.
        if let Some(p) = self.robot.at {
            let p = V2::from_arr(p);
            for (name, g) in self.fixed_solids() {
                if g.signed_distance(p) < crate::epuck::BODY_RADIUS {
                    return bad(
                        "robot.at".into(),
                        format!("{:?}: the robot would overlap {name}", [p.x, p.y]),
                    );
                }
            }
        }
        Ok(())
    }
}

/// The dynamics of an object of shape `geom` and `height` from its spec's fields: `mass`, or
/// else `density` × area × height.
pub(crate) fn object_dynamics(
    movable: bool,
    mass: Option<f64>,
    density: f64,
    friction: f64,
    floor_friction: f64,
    geom: &Geom,
    height: f64,
) -> ObjectDynamics {
    let area = match *geom {
        Geom::Segment { .. } => 0.0,
        Geom::Circle { r, .. } => std::f64::consts::PI * r * r,
        Geom::Box { half, .. } => 4.0 * half.x * half.y,
    };
    ObjectDynamics {
        mass: mass.unwrap_or(density * area * height).max(1e-4),
        friction,
        floor_friction,
        movable,
    }
}

/// Check the dynamics fields of `[[f]]`.
fn check_dynamics(
    f: &str,
    mass: Option<f64>,
    density: f64,
    friction: f64,
    floor_friction: f64,
) -> Result<(), (String, String)> {
    if let Some(m) = mass
        && !(m.is_finite() && m > 0.0)
    {
        return Err((
            format!("{f}.mass"),
            format!("{m} must be a positive number of kg"),
        ));
    }
    if !(density.is_finite() && density > 0.0) {
        return Err((
            format!("{f}.density"),
            format!("{density} must be > 0 kg/m³"),
        ));
    }
    for (k, v) in [("friction", friction), ("floor_friction", floor_friction)] {
        if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
            return Err((format!("{f}.{k}"), format!("{v} must be in 0..=10")));
        }
    }
    Ok(())
}

/// The geometry of a box spec.
pub(crate) fn box_geom(b: &BoxSpec) -> Geom {
    Geom::Box {
        c: V2::from_arr(b.center),
        half: V2::new(b.size[0] / 2.0, b.size[1] / 2.0),
        rot: V2::from_angle(b.angle_deg.to_radians()),
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |i| before.len() - i - 1)
        + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_world_parses() {
        for name in BUILTIN_NAMES {
            let w = World::builtin(name);
            assert!(
                w.is_ok(),
                "{name}: {}",
                w.err().map(|e| e.to_string()).unwrap_or_default()
            );
        }
        assert!(World::load("world1").is_ok());
        assert!(matches!(World::load("nope"), Err(WorldError::Unknown(_))));
    }

    const MINI: &str = r#"
name = "mini"
[robot]
at = [0.5, 0.5]
[[walls]]
a = [0, 0]
b = [1, 0]
"#;

    #[test]
    fn minimal_world_parses() {
        let w = World::from_toml_str(MINI);
        assert!(w.is_ok(), "{:?}", w.err());
    }

    fn err_of(text: &str) -> String {
        match World::from_toml_str(text) {
            Ok(_) => String::from("parsed"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn bad_worlds_name_the_field() {
        let e = err_of(&MINI.replace("b = [1, 0]", "b = [1, 0]\ncolor = [1, 2, 3]"));
        assert!(e.contains("color") && e.starts_with("<world>:"), "{e}");
        assert!(!e.contains('\n'), "{e}");
        let e = err_of(&MINI.replace("b = [1, 0]", ""));
        assert!(e.contains("missing field `b`"), "{e}");
        let e = err_of(&MINI.replace("at = [0.5, 0.5]", "at = [0.5, 0.01]"));
        assert!(e.contains("robot.at") && e.contains("walls[0]"), "{e}");
        let e = err_of(&format!(
            "{MINI}\n[[doors]]\na = [0, 0]\nb = [0, 1]\nfrom = 0\nto = 1\n"
        ));
        assert!(
            e.contains("doors[0].from") && e.contains("room 0 does not exist"),
            "{e}"
        );
        let e = err_of(&format!(
            "{MINI}\n[[cylinders]]\ncenter = [0.2, 0.8]\nradius = -1\n"
        ));
        assert!(e.contains("cylinders[0].radius") && e.contains("-1"), "{e}");
        let e = err_of(&MINI.replace("at = [0.5, 0.5]", ""));
        assert!(
            e.contains("robot") && e.contains("missing `at` or `region`"),
            "{e}"
        );
        let e = err_of(&MINI.replace("[0.5, 0.5]", "\"x\""));
        assert!(e.contains("<world>:4:"), "{e}");
    }
}

#[cfg(test)]
mod proptests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Arbitrary text never panics the loader.
        #[test]
        fn random_text_never_panics(s in "\\PC{0,400}") {
            let _ = World::from_toml_str(&s);
        }

        /// Mutated built-in worlds never panic the loader, and what loads can be simulated.
        #[test]
        fn mutated_worlds_never_panic(cut in 0usize..4000, junk in "[\\[\\]=a-z0-9.,\" \\n-]{0,12}") {
            let text = builtin_text("world2").unwrap_or_default();
            let cut = cut.min(text.len());
            let cut = (0..=cut).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
            let mutated = format!("{}{}{}", &text[..cut], junk, &text[cut..]);
            if let Ok(w) = World::from_toml_str(&mutated) {
                let mut sim = crate::Sim::new(&w, 1);
                crate::Body::advance(&mut sim, std::time::Duration::from_secs(2));
            }
        }
    }
}
