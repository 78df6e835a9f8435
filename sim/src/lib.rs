//! epuck-sim: a 2D simulator of the e-puck for the two-timescale learning system.
//!
//! It knows nothing of wire protocols. The virtual robot in `epuckd` drives a simulated
//! e-puck through the [`Body`] trait.
//!
//! # API
//!
//! ```
//! use std::time::Duration;
//! use epuck_sim::{Body, Sim, World, CONTROL_PERIOD};
//!
//! let world = World::builtin("world1")?;     // or World::from_file(path) / from_toml_str / load
//! let mut sim = Sim::new(&world, 42);          // run 0; Sim::with_config(&world, seed, cfg)
//! sim.set_wheel_speeds(500, 500);              // steps/s
//! sim.advance(CONTROL_PERIOD);                 // 192 ms = 8 fixed 24 ms substeps
//! let ir: [u16; 8] = sim.proximity();          // ps0..ps7, 0..4095, with table noise
//! let img: Vec<u16> = sim.camera(15, 3, 0.3);  // RGB565, row-major
//! let st = sim.supervisor();                   // time, doors, finished, collisions, pose
//! assert!(st.sim_time == Duration::from_millis(192) && !st.finished);
//! sim.reset_run(1);                            // next run: re-placed from (seed, 1)
//! # let _ = (ir, img);
//! # Ok::<(), epuck_sim::WorldError>(())
//! ```
//!
//! * [`World`]: a TOML world (schema in [`world`]); five built-ins [`BUILTIN_NAMES`].
//! * [`Sim`]: one mission robot (implements [`Body`]) plus the world's wanderers;
//!   [`Sim::reset_run`], [`Sim::supervisor`] ([`SupervisorStatus`]), [`Sim::trajectory`].
//! * [`SimConfig`]: speed limit (1000 / 1100), [`SpeedUnit`] (steps/s or the paper's Webots
//!   0.00683 rad/s), [`IrTable`] (old default / new), IR noise, multi-ray aperture, camera.
//!   [`Physics`] backend (kinematic default, rapier).
//! * [`controller::WanderAvoid`] and [`controller::drive`]: a tiny built-in controller.
//! * [`render::render`]: a PNG picture of the world with the run's trajectory.
//!
//! # Time
//!
//! The sim advances in fixed 24 ms substeps ([`SUBSTEP`]); 192 ms is exactly 8. `advance(dt)`
//! adds `dt` to an exact nanosecond clock and runs every substep whose end has been reached,
//! so `advance(a); advance(b)` is bit-identical to `advance(a + b)` for any `a`, `b`, and
//! `advance(0)` does nothing. Wheel speeds set between substeps apply from the next one.
//! Every 192 ms of simulated time the supervisor samples the IR (the same noisy reading that
//! [`Body::proximity`] returns at that instant), runs the wanderers' controllers and logs the
//! trajectory.
//!
//! # Determinism
//!
//! All randomness comes from ChaCha8 generators seeded with the `seed`, one stream per purpose
//! and run: placement (`reset_run`), wanderers, IR noise. IR noise is addressed by simulated
//! time (8 words per control tick, read sequentially; the generator is only seeked for a read
//! between ticks), so reading the sensors more or less often never changes the trajectory:
//! the direct path and the through-link path see the same world.
//! Same binary + same seed → bit-identical trajectory.
//!
//! # Physics: why kinematic with exact push-out and closed-form rays (the default)
//!
//! docs/algorithm.md Appendix B measured four designs on this machine: rapier2d's full rigid-body step
//! reaches about 8,500–12,400× real time (its pipeline has a fixed ~5 µs cost per step, and
//! it needs 4–12 substeps per 192 ms); rapier as a query engine with its character controller
//! 20,000–64,000×; a kinematic integrator with parry2d ray casts 114,000–141,000× with IR only
//! but ≈ 20,000× with a camera; closed-form ray casts 175,000–249,000× (IR). The e-puck is a
//! light, velocity-driven disc among static discs, boxes and segments, which a rigid-body
//! solver buys nothing for, so:
//!
//! * **Kinematics** are exact circular arcs for constant wheel speeds (v = r(ωl+ωr)/2,
//!   ω = r(ωr−ωl)/L), with the per-substep displacement and rotation precomputed when the
//!   speeds change — no trigonometry per substep.
//! * **Contacts** are exact push-out: after each 24 ms substep the body is projected out of
//!   every penetrated shape (closest point, up to 8 passes); if that fails (a wedge), it stays
//!   where it was, which was free. At the top speed (1100 steps/s ≈ 0.142 m/s) a substep moves
//!   3.4 mm ≪ the 37 mm radius, so the centre can never cross a segment: no tunnelling, no
//!   interpenetration (tolerance 1 nm). Robots do not push each other: each moves against the
//!   others as obstacles. Doors close only when nothing overlaps them.
//! * **Rays** (IR, camera) are closed-form against segments, discs and oriented boxes
//!   (`geom`), cross-checked against parry2d in the tests (that is parry2d's only use, so it is
//!   a dev-dependency). IR rays and push-out only test a neighbour list (shapes within 21 cm,
//!   rebuilt after 10 cm of travel), and skip it while a lower bound on the gap to every wall
//!   says nothing is within reach; camera rays only the shapes whose bounding circle meets the
//!   view wedge, nearest first, each column stopping at the first shape that cannot beat its
//!   hit. In a flat world every image row is the same scan line, so a 15×3 image costs 15 rays;
//!   rows differ only in floor / object height / sky. Long walls are cut into 0.5 m pieces so
//!   the culling stays tight.
//! * **rapier2d** is the optional second backend ([`physics`], `SimConfig::physics =
//!   Physics::Rapier`): robots shove each other and movable objects (the pen's ball), wheels
//!   slip. The sensors and the supervisor run the same code over its poses. It skips the
//!   solver in substeps where nothing can touch (exact), which keeps it near 100,000× in
//!   `world1`; stepping the solver every substep would cap it near 10,000×.
//!
//! Measured (`cargo run --release -p epuck-tools --bin bench -- sim`: one e-puck in `world1`,
//! IR every 192 ms, the 15×3 camera whenever no obstacle is near, one thread): 148,000–170,000×
//! real time per core, ≈ 1.1–1.2 µs and ≈ 9,300 instructions per 192 ms control cycle.

// The modules from the bottom up: each uses only modules listed before it (the file-level
// import graph has no circle). `sim` is the stepper on top; `render` draws a `Sim`.
pub mod body;
mod camera;
pub mod config;
mod contacts;
pub mod controller;
pub mod epuck;
pub mod geom;
pub mod ir;
mod kinematics;
pub mod physics;
#[cfg(feature = "rapier")]
mod rapier_step;
#[cfg(feature = "rapier")]
mod rapier_world;
pub mod render;
mod scene;
pub mod sim;
pub mod supervisor;
pub mod world;

pub use body::Body;
pub use config::SimConfig;
pub use epuck::{CONTROL_PERIOD, Pose, SUBSTEP, SpeedUnit};
pub use ir::IrTable;
pub use physics::Physics;
pub use sim::Sim;
pub use supervisor::{SupervisorStatus, Trajectory};
pub use world::{BUILTIN_NAMES, World, WorldError};
