//! The rapier backend's acceptance list (issue 15): pushing the pen's ball, robots pushing
//! each other, no tunnelling at ±1100 steps/s, determinism, every shipped world on both
//! backends. Short runs: these run in the debug profile (rapier at opt-level 2).

use std::time::Duration;

use epuck_sim::controller::{WanderAvoid, drive};
use epuck_sim::geom::{Geom, V2};
use epuck_sim::sim::{BODY_RADIUS, StaticKind};
use epuck_sim::{BUILTIN_NAMES, Body, Physics, SUBSTEP, Sim, SimConfig, World};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn cfg(physics: Physics) -> SimConfig {
    SimConfig {
        physics,
        ..SimConfig::default()
    }
}

fn world(text: &str) -> World {
    World::from_toml_str(text).unwrap_or_else(|e| panic!("{e}"))
}

fn ball(sim: &Sim) -> (V2, f64) {
    let s = sim
        .statics()
        .iter()
        .find(|s| s.kind == StaticKind::Target)
        .unwrap_or_else(|| panic!("no target"));
    match s.geom {
        Geom::Circle { c, r } => (c, r),
        g => panic!("not a ball: {g:?}"),
    }
}

/// Place the mission robot just short of the pen's ball, facing it, from the first free
/// direction; drive straight for `secs`; return how far the ball moved.
fn push_the_pen_ball(physics: Physics, seed: u64) -> f64 {
    let w = World::builtin("pen").unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Sim::with_config(&w, seed, cfg(physics));
    let (c0, r) = ball(&sim);
    let placed = (0..12).any(|k| {
        let a = f64::from(k) * std::f64::consts::TAU / 12.0;
        let d = V2::from_angle(a);
        let p = c0 - d * (BODY_RADIUS + r + 0.01);
        // The way beyond the ball must be clear too, so that it can roll.
        let beyond = c0 + d * 0.15;
        let inside = |q: V2| q.x > 0.08 && q.y > 0.08 && q.x < 1.18 && q.y < 1.18;
        inside(p) && inside(beyond) && sim.place_robot(p.x, p.y, a)
    });
    assert!(placed, "seed {seed}: no free spot next to the ball");
    sim.set_wheel_speeds(600, 600);
    for _ in 0..10 {
        sim.advance(Duration::from_millis(192));
    }
    let (c1, _) = ball(&sim);
    (c1 - c0).norm()
}

#[test]
fn a_robot_driving_into_the_pen_ball_moves_it_on_rapier_only() {
    for seed in [1, 2, 3] {
        let moved = push_the_pen_ball(Physics::Rapier, seed);
        assert!(moved > 0.05, "seed {seed}: the ball moved only {moved} m");
        let fixed = push_the_pen_ball(Physics::Kinematic, seed);
        assert_eq!(fixed, 0.0, "seed {seed}: the kinematic ball moved");
    }
}

/// A robot drives head-on into a standing wanderer (speed 0).
fn meet(physics: Physics) -> (f64, f64) {
    let w = world(
        r#"
name = "meet"
[robot]
at = [0.3, 0.5]
heading_deg = 0.0
[[walls]]
a = [0, 0]
b = [2, 0]
[[walls]]
a = [2, 0]
b = [2, 1]
[[walls]]
a = [2, 1]
b = [0, 1]
[[walls]]
a = [0, 1]
b = [0, 0]
[[wanderers]]
at = [0.6, 0.5]
heading_deg = 0.0
follow_robot = false
speed = 0
"#,
    );
    let mut sim = Sim::with_config(&w, 7, cfg(physics));
    let q0 = sim.wanderer_poses()[0];
    sim.set_wheel_speeds(800, 800);
    let mut closest = f64::INFINITY;
    for _ in 0..(8 * 25) {
        sim.advance(SUBSTEP);
        let p = sim.pose();
        let q = sim.wanderer_poses()[0];
        closest = closest.min((p.x - q.x).hypot(p.y - q.y));
    }
    let q1 = sim.wanderer_poses()[0];
    ((q1.x - q0.x).hypot(q1.y - q0.y), closest)
}

#[test]
fn two_robots_meeting_push_each_other_rather_than_interpenetrate() {
    let (pushed, closest) = meet(Physics::Rapier);
    assert!(pushed > 0.1, "the standing robot moved only {pushed} m");
    assert!(
        closest > 2.0 * BODY_RADIUS - 2e-3,
        "centres came within {closest} m"
    );
    let (pushed, closest) = meet(Physics::Kinematic);
    assert_eq!(pushed, 0.0);
    assert!(closest >= 2.0 * BODY_RADIUS - 1e-9, "{closest}");
}

/// Worst penetration (m) of the mission robot into any solid shape over a run of random
/// full-speed driving at ±`speed`.
fn worst_penetration(w: &World, speed: i16, seconds: u32) -> f64 {
    let mut sim = Sim::with_config(
        w,
        5,
        SimConfig {
            physics: Physics::Rapier,
            ..SimConfig::epuck2()
        },
    );
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut worst: f64 = 0.0;
    let (mut l, mut r) = (speed, speed);
    for k in 0..seconds * 125 {
        if k % 20 == 0 {
            // Mostly straight at full speed, forwards or backwards, sometimes a turn.
            let s = if rng.random_bool(0.5) { speed } else { -speed };
            (l, r) = if rng.random_bool(0.7) {
                (s, s)
            } else {
                (s, -s)
            };
        }
        sim.set_wheel_speeds(l, r);
        sim.advance(SUBSTEP);
        let p = sim.pose();
        let p = V2::new(p.x, p.y);
        for s in sim.statics().iter().filter(|s| s.solid && s.active) {
            worst = worst.max(BODY_RADIUS - s.geom.signed_distance(p));
        }
    }
    worst
}

#[test]
fn no_tunnelling_at_1100_steps_per_second_on_rapier() {
    // A narrow corridor of zero-thickness walls and a pillar: the worst case for tunnelling.
    let w = world(
        r#"
name = "corridor"
[robot]
at = [0.5, 0.05]
heading_deg = 0.0
[[walls]]
a = [0, 0]
b = [1, 0]
[[walls]]
a = [1, 0]
b = [1, 0.1]
[[walls]]
a = [1, 0.1]
b = [0, 0.1]
[[walls]]
a = [0, 0.1]
b = [0, 0]
"#,
    );
    let pen = worst_penetration(&w, 1100, 20);
    assert!(pen < 2e-3, "penetrated {pen} m into a corridor wall");
    let w1 = World::builtin("world1").unwrap_or_else(|e| panic!("{e}"));
    let pen = worst_penetration(&w1, 1100, 20);
    assert!(pen < 2e-3, "penetrated {pen} m in world1");
}

fn run_trajectory(w: &World, physics: Physics, seed: u64, secs: u64) -> Vec<[f64; 3]> {
    let mut sim = Sim::with_config(w, seed, cfg(physics));
    let mut ctrl = WanderAvoid::new(700);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    drive(&mut sim, &mut ctrl, &mut rng, Duration::from_secs(secs));
    let mut v: Vec<[f64; 3]> = sim
        .trajectory()
        .points
        .iter()
        .map(|p| [p.x, p.y, p.heading[0]])
        .collect();
    for q in sim.wanderer_poses() {
        v.push([q.x, q.y, q.heading]);
    }
    v
}

#[test]
fn the_same_seed_gives_the_same_trajectory_on_both_backends() {
    let pen = World::builtin("pen").unwrap_or_else(|e| panic!("{e}"));
    for physics in [Physics::Kinematic, Physics::Rapier] {
        let a = run_trajectory(&pen, physics, 3, 60);
        let b = run_trajectory(&pen, physics, 3, 60);
        assert!(a.len() > 10);
        assert_eq!(a, b, "{physics}: not deterministic");
        let c = run_trajectory(&pen, physics, 4, 60);
        assert_ne!(a, c, "{physics}: the seed changes nothing");
    }
}

#[test]
fn every_shipped_world_loads_and_runs_on_both_backends() {
    for name in BUILTIN_NAMES {
        let w = World::builtin(name).unwrap_or_else(|e| panic!("{e}"));
        for physics in [Physics::Kinematic, Physics::Rapier] {
            let mut sim = Sim::with_config(&w, 11, cfg(physics));
            let mut ctrl = WanderAvoid::new(800);
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            for run in 0..2 {
                sim.reset_run(run);
                drive(&mut sim, &mut ctrl, &mut rng, Duration::from_secs(40));
                let st = sim.supervisor();
                assert!(st.sim_time > Duration::ZERO, "{name} {physics}");
                let p = V2::new(st.pose.x, st.pose.y);
                assert!(p.is_finite(), "{name} {physics}: {p:?}");
                for s in sim.statics().iter().filter(|s| s.solid && s.active) {
                    let gap = s.geom.signed_distance(p) - BODY_RADIUS;
                    assert!(gap > -3e-3, "{name} {physics}: {gap} into {:?}", s.kind);
                }
            }
            if physics == Physics::Rapier {
                let (stepped, free) = sim.rapier_substeps();
                assert!(stepped + free > 0, "{name}: rapier never ran");
            }
        }
    }
}

/// Free flight is exact: without contacts, skipping the solver and stepping rapier every
/// substep agree to f32 rounding, and both follow the kinematic arc.
#[test]
fn free_flight_agrees_with_stepping_rapier_and_with_the_kinematic_arc() {
    let w = world(
        r#"
name = "open"
[robot]
at = [0.0, 0.0]
heading_deg = 0.0
[[walls]]
a = [5.0, -5.0]
b = [5.0, 5.0]
"#,
    );
    let mut sims: Vec<Sim> = [
        cfg(Physics::Kinematic),
        cfg(Physics::Rapier),
        SimConfig {
            rapier_free_flight: false,
            ..cfg(Physics::Rapier)
        },
    ]
    .into_iter()
    .map(|c| Sim::with_config(&w, 1, c))
    .collect();
    for (l, r) in [(500, 700), (-300, 400), (900, 900), (0, 0)] {
        for s in &mut sims {
            s.set_wheel_speeds(l, r);
            s.advance(Duration::from_secs(2));
        }
    }
    let poses: Vec<_> = sims.iter().map(|s| s.pose()).collect();
    assert_eq!(sims[1].rapier_substeps().0, 0, "free flight stepped rapier");
    assert!(sims[2].rapier_substeps().1 == 0 && sims[2].rapier_substeps().0 > 300);
    for p in &poses[1..] {
        let d = (p.x - poses[0].x).hypot(p.y - poses[0].y);
        assert!(d < 2e-4, "{p:?} vs kinematic {:?}: {d} m", poses[0]);
    }
    // Free flight with grip is the kinematic arc itself.
    assert_eq!(poses[0], poses[1]);
}

/// A door closes behind the robot and then blocks it on the rapier backend too: driving
/// back into it, the robot stays in the second room.
#[test]
fn a_closed_door_is_a_collider_on_rapier() {
    let w = world(
        r#"
name = "door"
[robot]
at = [0.8, 0.5]
heading_deg = 0.0
[[rooms]]
min = [0, 0]
max = [1, 1]
[[rooms]]
min = [1, 0]
max = [2, 1]
[[walls]]
a = [0, 0]
b = [2, 0]
[[walls]]
a = [2, 0]
b = [2, 1]
[[walls]]
a = [2, 1]
b = [0, 1]
[[walls]]
a = [0, 1]
b = [0, 0]
[[walls]]
a = [1, 0]
b = [1, 0.4]
[[walls]]
a = [1, 0.6]
b = [1, 1]
[[doors]]
a = [1, 0.4]
b = [1, 0.6]
from = 0
to = 1
"#,
    );
    let mut sim = Sim::with_config(&w, 1, cfg(Physics::Rapier));
    sim.set_wheel_speeds(800, 800);
    sim.advance(Duration::from_secs(4));
    assert!(sim.door_closed(0), "{:?}", sim.supervisor());
    sim.set_wheel_speeds(-1000, -1000);
    let mut min_x = f64::INFINITY;
    for _ in 0..(5 * 125) {
        sim.advance(SUBSTEP);
        min_x = min_x.min(sim.pose().x);
    }
    assert!(
        min_x > 1.0 + BODY_RADIUS - 2e-3,
        "the robot went back through the closed door: x = {min_x}"
    );
    assert_eq!(sim.supervisor().room, Some(1));
}
