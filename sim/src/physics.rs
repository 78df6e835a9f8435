//! The physics backends: [`Physics::Kinematic`] (the default: exact arcs and push-out, in
//! `kinematics.rs` and `contacts.rs`) and `Physics::Rapier` (rigid-body dynamics on rapier2d,
//! `rapier_world.rs` and `rapier_step.rs`; an optional feature, `rapier`, as it is the
//! largest part of a clean build).
//!
//! Both backends sit behind the one `Sim` (the crate's stepper): the backend only decides where the bodies
//! go in each 24 ms substep. Everything that reads the world — the IR and camera rays, the
//! supervisor's contacts, doors, finish line and target — runs the same closed-form code over
//! the poses the backend produced. One sensor code path means a difference between the
//! backends' results can only come from the dynamics, never from two ray casters disagreeing;
//! and our closed-form rays are about 10× cheaper than rapier's query pipeline (whose BVH is
//! only refreshed by a step).
//!
//! # The rapier model
//!
//! * **The e-puck** is a dynamic disc (r = 37 mm, [`crate::world::DynamicsSpec::robot_mass`])
//!   driven by its wheels through traction: before each substep its velocity is moved towards
//!   the velocity that would follow the wheels' exact arc over the substep (chord / dt,
//!   dθ / dt), by at most the tyres' grip (`wheel_grip · g · dt` linearly,
//!   `wheel_grip · g · L / r² · dt` angularly, L the axle). Free, that reaches the arc in one
//!   substep (the grip allows 0.19 m/s per 24 ms; top speed is 0.14 m/s); in contact the
//!   solver takes the velocity away again and the wheels slip: the step counters advance, the
//!   body does not. Wanderers are the same dynamic robots.
//! * **Walls, pillars, boxes** are fixed colliders (segments, balls, cuboids); **doors** are
//!   fixed segment colliders created disabled and enabled when the door closes behind the
//!   robot.
//! * **Movable objects** (`movable = true` in the world: the pen's ball) are dynamic bodies
//!   with the world's mass or density and friction; the floor brakes them with Coulomb
//!   friction `floor_friction · g` (they come to an exact stop).
//! * **Free flight.** A substep in which nothing can touch anything (every robot's exact gap
//!   to every solid shape and every other robot exceeds what it can travel plus 1 mm, and
//!   every movable object is at rest) cannot produce a contact, so the solver has nothing to
//!   do: the robots are moved by their velocities directly (on the exact arc when the wheels
//!   have grip, which is what rapier's integrator would also produce up to f32 rounding), and
//!   rapier is not stepped (the substep itself is in `rapier_step.rs`). The configuration's
//!   `rapier_free_flight = false` steps rapier every substep (the reference; `bench sim`
//!   reports both).
//!
//! rapier's parameters: gravity 0 (top view), dt = 24 ms, the default `length_unit` (1 m: its
//! 2 cm prediction distance exceeds the 3.4 mm a robot moves per substep at 1100 steps/s,
//! see docs/physics.md), default solver iterations, no CCD.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Why `"rapier"` is refused by a build without the backend.
#[cfg(not(feature = "rapier"))]
pub const NO_RAPIER: &str = "\"rapier\": this build has no rapier backend \
    (it is an optional feature: build with `--features rapier`)";

/// Which physics moves the bodies. Read from text by [`FromStr`] (config files too), so a
/// build without the rapier backend names the feature instead of calling the name unknown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", try_from = "String")]
pub enum Physics {
    /// Exact arcs and push-out; robots block, nothing is pushed (the default, the GA's
    /// workhorse).
    #[default]
    Kinematic,
    /// rapier2d rigid bodies: robots and movable objects push and are pushed, wheels slip.
    /// Only in builds with the `rapier` feature.
    #[cfg(feature = "rapier")]
    Rapier,
}

impl Physics {
    /// Is this the default (kinematic)? (for `skip_serializing_if`)
    pub fn is_kinematic(&self) -> bool {
        *self == Physics::Kinematic
    }

    /// The config / command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Physics::Kinematic => "kinematic",
            #[cfg(feature = "rapier")]
            Physics::Rapier => "rapier",
        }
    }
}

impl fmt::Display for Physics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl TryFrom<String> for Physics {
    type Error = String;
    fn try_from(s: String) -> Result<Physics, String> {
        s.parse()
    }
}

impl FromStr for Physics {
    type Err = String;
    fn from_str(s: &str) -> Result<Physics, String> {
        match s {
            "kinematic" => Ok(Physics::Kinematic),
            #[cfg(feature = "rapier")]
            "rapier" => Ok(Physics::Rapier),
            #[cfg(not(feature = "rapier"))]
            "rapier" => Err(NO_RAPIER.to_string()),
            _ => Err(format!("{s:?}: expected kinematic or rapier")),
        }
    }
}

/// Standard gravity (m/s²), for grip and floor friction.
pub const G: f64 = 9.81;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn physics_names_round_trip() {
        for p in [
            Physics::Kinematic,
            #[cfg(feature = "rapier")]
            Physics::Rapier,
        ] {
            assert_eq!(p.name().parse::<Physics>(), Ok(p));
            assert_eq!(p.to_string(), p.name());
        }
        assert!(
            "bullet"
                .parse::<Physics>()
                .is_err_and(|e| e.contains("kinematic or rapier"))
        );
        assert!(Physics::default().is_kinematic());
        #[cfg(not(feature = "rapier"))]
        assert!(
            "rapier"
                .parse::<Physics>()
                .is_err_and(|e| e.contains("--features rapier"))
        );
    }
}
