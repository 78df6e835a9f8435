//! The rapier backend's world (feature `rapier`; the model is described in [`crate::physics`]):
//! robots and movable objects as rapier2d rigid bodies, walls, pillars, boxes and doors as
//! fixed colliders, and one solver step.

use std::fmt;

use rapier2d::prelude::*;

use crate::geom::{Geom, V2};
use crate::physics::G;

/// A body's state as the simulator keeps it: pose, heading unit vector, velocities.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct BodyState {
    pub p: V2,
    pub h: V2,
    pub v: V2,
    pub w: f64,
}

/// A movable object as rapier sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Mover {
    /// Index into the simulator's statics.
    pub stat: usize,
    /// Floor friction coefficient.
    pub floor_mu: f64,
    /// Bounding radius (for the angular floor friction).
    pub radius: f64,
    body: RigidBodyHandle,
}

/// What a static shape contributes to rapier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ShapeSpec {
    pub geom: Geom,
    pub friction: f64,
    /// `Some(mass, floor_mu)`: a movable body.
    pub movable: Option<(f64, f64)>,
    /// A door: created disabled.
    pub door: bool,
    /// Solid at all (markers are not).
    pub solid: bool,
}

/// The rapier world of one run.
pub(crate) struct RapierWorld {
    w: PhysicsWorld,
    robots: Vec<RigidBodyHandle>,
    statics: Vec<Option<ColliderHandle>>,
    movers: Vec<Mover>,
    /// rapier steps taken this run.
    pub steps: u64,
}

impl Clone for RapierWorld {
    fn clone(&self) -> RapierWorld {
        let w = &self.w;
        RapierWorld {
            w: PhysicsWorld {
                gravity: w.gravity,
                integration_parameters: w.integration_parameters,
                physics_pipeline: PhysicsPipeline::new(),
                collision_pipeline: CollisionPipeline::new(),
                islands: w.islands.clone(),
                broad_phase: w.broad_phase.clone(),
                narrow_phase: w.narrow_phase.clone(),
                bodies: w.bodies.clone(),
                colliders: w.colliders.clone(),
                impulse_joints: w.impulse_joints.clone(),
                multibody_joints: w.multibody_joints.clone(),
                soft_bodies: w.soft_bodies.clone(),
                ccd_solver: w.ccd_solver.clone(),
            },
            robots: self.robots.clone(),
            statics: self.statics.clone(),
            movers: self.movers.clone(),
            steps: self.steps,
        }
    }
}

impl fmt::Debug for RapierWorld {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RapierWorld")
            .field("robots", &self.robots.len())
            .field("colliders", &self.w.colliders.len())
            .field("movers", &self.movers.len())
            .field("steps", &self.steps)
            .finish()
    }
}

fn vec(p: V2) -> Vector {
    Vector::new(p.x as f32, p.y as f32)
}

fn pose(p: V2, h: V2) -> Pose {
    Pose::new(vec(p), (h.y as f32).atan2(h.x as f32))
}

fn read(rb: &RigidBody) -> BodyState {
    let t = rb.translation();
    let r = rb.rotation();
    let h = V2::new(f64::from(r.re), f64::from(r.im));
    let v = rb.linvel();
    BodyState {
        p: V2::new(f64::from(t.x), f64::from(t.y)),
        h: h * (1.0 / h.norm()),
        v: V2::new(f64::from(v.x), f64::from(v.y)),
        w: f64::from(rb.angvel()),
    }
}

impl RapierWorld {
    /// Build the world: `shapes` in the simulator's static order, `robots` as discs of
    /// `radius` and `mass` with contact `friction`.
    pub fn new(
        shapes: &[ShapeSpec],
        robots: &[BodyState],
        radius: f64,
        mass: f64,
        friction: f64,
        dt: f64,
    ) -> RapierWorld {
        let mut w = PhysicsWorld::new();
        w.gravity = Vector::ZERO;
        w.integration_parameters.dt = dt as f32;
        let ground = w.insert_body(RigidBodyBuilder::fixed());
        let mut statics = Vec::with_capacity(shapes.len());
        let mut movers = Vec::new();
        for (k, s) in shapes.iter().enumerate() {
            if !s.solid {
                statics.push(None);
                continue;
            }
            let (builder, at) = match s.geom {
                Geom::Segment { a, b } => {
                    (ColliderBuilder::segment(vec(a), vec(b)), Pose::IDENTITY)
                }
                Geom::Circle { c, r } => {
                    (ColliderBuilder::ball(r as f32), pose(c, V2::new(1.0, 0.0)))
                }
                Geom::Box { c, half, rot } => (
                    ColliderBuilder::cuboid(half.x as f32, half.y as f32),
                    pose(c, rot),
                ),
            };
            let builder = builder.friction(s.friction as f32).restitution(0.0);
            let handle = match s.movable {
                Some((m, floor_mu)) => {
                    let body = w.insert_body(RigidBodyBuilder::dynamic().pose(at).can_sleep(false));
                    let h = w.insert_collider(builder.mass(m as f32), Some(body));
                    let (_, br) = s.geom.bound();
                    movers.push(Mover {
                        stat: k,
                        floor_mu,
                        radius: br,
                        body,
                    });
                    h
                }
                None => w.insert_collider(builder.position(at).enabled(!s.door), Some(ground)),
            };
            statics.push(Some(handle));
        }
        let robots = robots
            .iter()
            .map(|b| {
                let body = w.insert_body(
                    RigidBodyBuilder::dynamic()
                        .pose(pose(b.p, b.h))
                        .can_sleep(false),
                );
                w.insert_collider(
                    ColliderBuilder::ball(radius as f32)
                        .mass(mass as f32)
                        .friction(friction as f32)
                        .restitution(0.0),
                    Some(body),
                );
                body
            })
            .collect();
        RapierWorld {
            w,
            robots,
            statics,
            movers,
            steps: 0,
        }
    }

    /// Enable static `k`'s collider (a door closing).
    pub fn enable(&mut self, k: usize) {
        if let Some(Some(h)) = self.statics.get(k)
            && let Some(c) = self.w.colliders.get_mut(*h)
        {
            c.set_enabled(true);
        }
    }

    /// Brake every movable object by its floor friction over `dt`; `true` if all are at rest.
    pub fn floor_friction(&mut self, dt: f64) -> bool {
        let mut rest = true;
        for m in &self.movers {
            let Some(rb) = self.w.bodies.get_mut(m.body) else {
                continue;
            };
            let dv = m.floor_mu * G * dt;
            let v = rb.linvel();
            let s = f64::from(v.length());
            let v = if s <= dv {
                Vector::ZERO
            } else {
                v * ((1.0 - dv / s) as f32)
            };
            let w = f64::from(rb.angvel());
            let dw = dv / m.radius.max(1e-3);
            let w = if w.abs() <= dw {
                0.0
            } else {
                w - dw * w.signum()
            };
            rest &= v == Vector::ZERO && w == 0.0;
            rb.set_linvel(v, false);
            rb.set_angvel(w as f32, false);
        }
        rest
    }

    /// One rapier step: the robots start from `robots` (pose and velocity), end where the
    /// solver puts them; the movable objects' new poses come back through `movers_out`
    /// (static index, centre, rotation).
    pub fn step(&mut self, robots: &mut [BodyState], movers_out: &mut Vec<(usize, V2, V2)>) {
        for (b, &h) in robots.iter().zip(&self.robots) {
            if let Some(rb) = self.w.bodies.get_mut(h) {
                rb.set_position(pose(b.p, b.h), true);
                rb.set_linvel(vec(b.v), true);
                rb.set_angvel(b.w as f32, true);
            }
        }
        self.w.step();
        self.steps += 1;
        for (b, &h) in robots.iter_mut().zip(&self.robots) {
            if let Some(rb) = self.w.bodies.get(h) {
                *b = read(rb);
            }
        }
        movers_out.clear();
        for m in &self.movers {
            if let Some(rb) = self.w.bodies.get(m.body) {
                let s = read(rb);
                movers_out.push((m.stat, s.p, s.h));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Geom;

    /// rapier's integrator on a free body follows the chord velocity to the arc's endpoint,
    /// which is what free flight assumes.
    #[test]
    fn a_free_rapier_body_lands_on_the_chord() {
        let shapes = [ShapeSpec {
            geom: Geom::Segment {
                a: V2::new(-10.0, -10.0),
                b: V2::new(10.0, -10.0),
            },
            friction: 0.5,
            movable: None,
            door: false,
            solid: true,
        }];
        let start = BodyState {
            p: V2::new(0.5, 0.5),
            h: V2::new(1.0, 0.0),
            v: V2::new(0.1, 0.02),
            w: 1.5,
        };
        let mut rw = RapierWorld::new(&shapes, &[start], 0.037, 0.16, 0.5, 0.024);
        let mut robots = [start];
        let mut out = Vec::new();
        rw.step(&mut robots, &mut out);
        let want = V2::new(0.5 + 0.1 * 0.024, 0.5 + 0.02 * 0.024);
        assert!((robots[0].p - want).norm() < 1e-6, "{:?}", robots[0].p);
        let dth = robots[0].h.angle();
        assert!((dth - 1.5 * 0.024).abs() < 1e-4, "{dth}");
        assert_eq!(rw.steps, 1);
    }
}
