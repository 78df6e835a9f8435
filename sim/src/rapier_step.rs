//! The rapier backend's substep over the scene (see [`crate::physics`] for the model): the
//! tyres' traction towards the exact kinematic arc, then either free flight when nothing can
//! touch (exact, and the solver skipped) or one step of rapier's solver, whose poses are
//! copied back into the scene.

use crate::epuck::{AXLE, BODY_RADIUS, SUBSTEP_S};
use crate::geom::V2;
use crate::physics::G;
use crate::rapier_world::{BodyState, RapierWorld, ShapeSpec};
use crate::scene::{Scene, StaticKind};
use crate::world::DynamicsSpec;

/// Reused buffers of the rapier substep: body states, moved objects, grip flags.
pub(crate) type RapierScratch = (Vec<BodyState>, Vec<(usize, V2, V2)>, Vec<bool>);

impl Scene {
    /// The rapier world of this scene (robots, statics, doors, movable objects).
    pub(crate) fn build_rapier(&self, dynamics: DynamicsSpec) -> RapierWorld {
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

    /// One substep on the rapier backend: the wheels' traction, then either free flight
    /// (nothing can touch) or one rapier step. Returns whether rapier's solver ran.
    pub(crate) fn rapier_substep(
        &mut self,
        rw: &mut RapierWorld,
        scratch: &mut RapierScratch,
        wheel_grip: f64,
        free_flight: bool,
    ) -> bool {
        let dt = SUBSTEP_S;
        let grip = wheel_grip * G * dt;
        let ang_grip = grip * AXLE / (BODY_RADIUS * BODY_RADIUS);
        let skin = 1e-3;
        let at_rest = rw.floor_friction(dt);
        let mut free = at_rest && free_flight;
        let (states, moved, exact) = scratch;
        exact.clear();
        let n = self.robots.len();
        for i in 0..n {
            let rb = &mut self.robots[i];
            rb.count_steps();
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
            for (i, &ok) in exact.iter().enumerate() {
                let rb = &mut self.robots[i];
                let (p0, h) = (rb.p, rb.h);
                if ok && rb.arc.moving {
                    (rb.p, rb.h) = rb.arc.step(p0, h);
                } else if rb.vel != V2::default() || rb.angvel != 0.0 {
                    rb.p = p0 + rb.vel * dt;
                    rb.h = h.rot(V2::from_angle(rb.angvel * dt));
                }
                let moved = (rb.p - p0).norm() * (1.0 + 1e-9) + 1e-12;
                rb.gap -= moved;
            }
        } else {
            states.clear();
            states.extend(self.robots.iter().map(|r| BodyState {
                p: r.p,
                h: r.h,
                v: r.vel,
                w: r.angvel,
            }));
            rw.step(states, moved);
            for (r, s) in self.robots.iter_mut().zip(states.iter()) {
                r.p = s.p;
                r.h = s.h;
                r.vel = s.v;
                r.angvel = s.w;
            }
            for &(k, c, rot) in moved.iter() {
                self.statics[k].set_pose(c, rot);
            }
            for i in 0..n {
                self.recompute_gap(i);
            }
        }
        !free
    }
}
