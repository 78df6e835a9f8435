//! The simulator as Foxglove scene entities (`foxglove.SceneUpdate`) and frame transforms
//! (`foxglove.FrameTransform`), for the 3D panel.
//!
//! Frames: `world` (the simulator's metres, x east, y north, z up) and `robot` (the mission
//! e-puck, x forward). Walls, doors and markers are line segments, obstacles and robots
//! cylinders or boxes of their simulated height; the target is drawn in its own colour.

pub use crate::record::{ArenaPose, Planar};
use epuck_sim::geom::Geom;
use epuck_sim::sim::{BODY_RADIUS, EPUCK_COLOUR, Static, StaticKind};
use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, LinePrimitive, Point3, Pose,
    Quaternion, SceneEntity, SceneUpdate, TextPrimitive, Timestamp, Vector3,
    line_primitive::Type as LineType,
};

/// The world frame's name.
pub const WORLD_FRAME: &str = "world";
/// The mission robot's frame.
pub const ROBOT_FRAME: &str = "robot";
/// Height of an e-puck body (m), for drawing.
const EPUCK_HEIGHT: f64 = 0.05;

fn stamp(ns: u64) -> Option<Timestamp> {
    Some(Timestamp::new(
        u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
        (ns % 1_000_000_000) as u32,
    ))
}

fn yaw(heading: f64) -> Quaternion {
    let h = heading / 2.0;
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: h.sin(),
        w: h.cos(),
    }
}

fn colour(rgb: [u8; 3], a: f64) -> Option<Color> {
    Some(Color {
        r: f64::from(rgb[0]) / 255.0,
        g: f64::from(rgb[1]) / 255.0,
        b: f64::from(rgb[2]) / 255.0,
        a,
    })
}

fn pose(x: f64, y: f64, z: f64, heading: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(yaw(heading)),
    })
}

fn entity(id: &str, ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: stamp(ns),
        frame_id: WORLD_FRAME.to_owned(),
        id: id.to_owned(),
        ..SceneEntity::default()
    }
}

fn epuck(p: Planar, rgb: [u8; 3]) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: pose(p.x, p.y, EPUCK_HEIGHT / 2.0, p.heading),
        size: Some(Vector3 {
            x: 2.0 * BODY_RADIUS,
            y: 2.0 * BODY_RADIUS,
            z: EPUCK_HEIGHT,
        }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: colour(rgb, 1.0),
    }
}

/// A heading mark on top of a robot: a line from its centre to its front edge.
fn heading_mark(p: Planar) -> LinePrimitive {
    let z = EPUCK_HEIGHT + 0.002;
    LinePrimitive {
        r#type: LineType::LineStrip as i32,
        thickness: 0.006,
        points: vec![
            Point3 { x: p.x, y: p.y, z },
            Point3 {
                x: p.x + BODY_RADIUS * p.heading.cos(),
                y: p.y + BODY_RADIUS * p.heading.sin(),
                z,
            },
        ],
        color: colour([255, 255, 255], 1.0),
        ..LinePrimitive::default()
    }
}

/// The mission robot's colour in the 3D panel.
pub const ROBOT_COLOUR: [u8; 3] = [230, 120, 20];
/// The wanderers' colour (the simulator's e-puck green).
pub const WANDERER_COLOUR: [u8; 3] = EPUCK_COLOUR;

/// `world` → `robot` at this cycle.
pub fn robot_transform(p: &ArenaPose, ns: u64) -> FrameTransform {
    FrameTransform {
        timestamp: stamp(ns),
        parent_frame_id: WORLD_FRAME.to_owned(),
        child_frame_id: ROBOT_FRAME.to_owned(),
        translation: Some(Vector3 {
            x: p.robot.x,
            y: p.robot.y,
            z: 0.0,
        }),
        rotation: Some(yaw(p.robot.heading)),
    }
}

/// The moving bodies: the mission robot (entity `robot`) and the wanderers (`wanderers`).
pub fn bodies(p: &ArenaPose, ns: u64) -> SceneUpdate {
    let mut robot = entity("robot", ns);
    robot.cylinders.push(epuck(p.robot, ROBOT_COLOUR));
    robot.lines.push(heading_mark(p.robot));
    let mut wanderers = entity("wanderers", ns);
    for w in &p.wanderers {
        wanderers.cylinders.push(epuck(*w, WANDERER_COLOUR));
        wanderers.lines.push(heading_mark(*w));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![robot, wanderers],
    }
}

/// The robot's path so far in this run (entity `trail`).
pub fn trail(points: &[[f64; 2]], ns: u64) -> SceneUpdate {
    let mut e = entity("trail", ns);
    e.lines.push(LinePrimitive {
        r#type: LineType::LineStrip as i32,
        thickness: 0.004,
        points: points
            .iter()
            .map(|&[x, y]| Point3 { x, y, z: 0.001 })
            .collect(),
        color: colour(ROBOT_COLOUR, 0.8),
        ..LinePrimitive::default()
    });
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

/// The static world of this run (entity `world`): walls, doors, markers, obstacles and the
/// target; inactive shapes (open doors) are left out. `label` is drawn above the origin.
pub fn world(statics: &[Static], label: &str, ns: u64) -> SceneUpdate {
    let mut e = entity("world", ns);
    for s in statics.iter().filter(|s| s.active) {
        let alpha = if s.kind == StaticKind::Marker {
            0.6
        } else {
            1.0
        };
        match s.geom {
            Geom::Segment { a, b } => {
                let z = if s.kind == StaticKind::Marker {
                    0.001
                } else {
                    s.height / 2.0
                };
                e.lines.push(LinePrimitive {
                    r#type: LineType::LineStrip as i32,
                    thickness: if s.kind == StaticKind::Marker {
                        0.02
                    } else {
                        0.01
                    },
                    points: vec![Point3 { x: a.x, y: a.y, z }, Point3 { x: b.x, y: b.y, z }],
                    color: colour(s.colour, alpha),
                    ..LinePrimitive::default()
                });
            }
            Geom::Circle { c, r } => e.cylinders.push(CylinderPrimitive {
                pose: pose(c.x, c.y, s.height / 2.0, 0.0),
                size: Some(Vector3 {
                    x: 2.0 * r,
                    y: 2.0 * r,
                    z: s.height,
                }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: colour(s.colour, alpha),
            }),
            Geom::Box { c, half, rot } => e.cubes.push(CubePrimitive {
                pose: pose(c.x, c.y, s.height / 2.0, rot.y.atan2(rot.x)),
                size: Some(Vector3 {
                    x: 2.0 * half.x,
                    y: 2.0 * half.y,
                    z: s.height,
                }),
                color: colour(s.colour, alpha),
            }),
        }
    }
    e.texts.push(TextPrimitive {
        pose: pose(0.0, 0.0, 0.3, 0.0),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: colour([255, 255, 255], 1.0),
        text: label.to_owned(),
    });
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_carries_the_pose() {
        let p = ArenaPose {
            robot: Planar {
                x: 0.5,
                y: -0.25,
                heading: std::f64::consts::FRAC_PI_2,
            },
            wanderers: vec![Planar::default(); 2],
        };
        let t = robot_transform(&p, 1_500_000_000);
        assert_eq!(t.translation.unwrap().x, 0.5);
        let q = t.rotation.unwrap();
        assert!((q.z - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        assert!((q.w - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        let b = bodies(&p, 0);
        assert_eq!(b.entities[0].cylinders.len(), 1);
        assert_eq!(b.entities[1].cylinders.len(), 2);
    }

    #[test]
    fn the_pen_has_walls_and_a_target() {
        let w = epuck_sim::World::builtin("pen").unwrap();
        let sim = epuck_sim::Sim::new(&w, 1);
        let u = world(sim.statics(), "pen", 0);
        let e = &u.entities[0];
        assert!(!e.lines.is_empty(), "walls");
        assert!(!e.cubes.is_empty() || !e.cylinders.is_empty(), "target");
    }
}
