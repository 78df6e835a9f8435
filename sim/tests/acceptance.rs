//! The simulator issue's acceptance list (issue 3), as tests.

use std::time::Duration;

use epuck_sim::controller::{WanderAvoid, blue_offset, drive};
use epuck_sim::ir::{IR_POSES, IrTable};
use epuck_sim::sim::{BODY_RADIUS, StaticKind, rgb565};
use epuck_sim::{Body, CONTROL_PERIOD, SUBSTEP, Sim, SimConfig, SpeedUnit, World};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn world(text: &str) -> World {
    World::from_toml_str(text).unwrap_or_else(|e| panic!("{e}"))
}

/// A vertical wall at x = `x` and nothing else nearby.
fn wall_world(x: f64) -> World {
    world(&format!(
        r#"
name = "wall"
[robot]
at = [-0.5, 0.0]
heading_deg = 0.0
[[walls]]
a = [{x}, -2.0]
b = [{x}, 2.0]
"#
    ))
}

fn open_world() -> World {
    world(
        r#"
name = "open"
[robot]
at = [0.0, 0.0]
heading_deg = 0.0
[[walls]]
a = [5.0, -5.0]
b = [5.0, 5.0]
"#,
    )
}

/// Put the robot at the origin with ps0 pointing along +x; return ps0's world x.
fn face_ps0_east(sim: &mut Sim) -> f64 {
    let ps0 = IR_POSES[0];
    let th = -ps0.yaw_deg.to_radians();
    let sx = ps0.x * th.cos() - ps0.y * th.sin();
    assert!(sim.place_robot(0.0, 0.0, th));
    sx
}

fn ps0_samples(d: f64, noise: bool) -> Vec<f64> {
    let sx = {
        let mut probe = Sim::new(&wall_world(10.0), 0);
        face_ps0_east(&mut probe)
    };
    let cfg = SimConfig {
        ir_noise: noise,
        ..SimConfig::default()
    };
    let mut sim = Sim::with_config(&wall_world(sx + d), 3, cfg);
    face_ps0_east(&mut sim);
    (0..400)
        .map(|_| {
            sim.advance(CONTROL_PERIOD);
            f64::from(sim.proximity()[0])
        })
        .collect()
}

#[test]
fn ir_wall_in_front_of_ps0_reads_the_old_table() {
    for (d, value, rel) in [(0.01, 2211.0, 0.071), (0.03, 306.0, 0.125)] {
        let exact = ps0_samples(d, false);
        assert!(exact.iter().all(|&v| v == value), "{d}: {:?}", &exact[..3]);
        let s = ps0_samples(d, true);
        let n = s.len() as f64;
        let mean = s.iter().sum::<f64>() / n;
        let sd = (s.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        let sigma = rel * value;
        assert!(
            (mean - value).abs() < 4.0 * sigma / n.sqrt(),
            "{d}: mean {mean}"
        );
        assert!((sd - sigma).abs() < 0.2 * sigma, "{d}: sd {sd} vs {sigma}");
        assert!(s.iter().all(|v| (v - value).abs() < 5.0 * sigma), "{d}");
    }
    // The paper's thresholds (§4.1) sit near 0.9 cm and 3.4 cm on this table.
    let d2400 = IrTable::Old.distance_of(2400.0).unwrap_or(0.0);
    let d250 = IrTable::Old.distance_of(250.0).unwrap_or(0.0);
    assert!((0.0088..0.0097).contains(&d2400), "{d2400}");
    assert!((0.0335..0.0345).contains(&d250), "{d250}");
    assert_eq!(ps0_samples(d2400, false)[0], 2400.0);
    assert_eq!(ps0_samples(d250, false)[0], 250.0);
}

#[test]
fn ir_multi_ray_aperture_averages() {
    let sx = {
        let mut probe = Sim::new(&wall_world(10.0), 0);
        face_ps0_east(&mut probe)
    };
    let cfg = SimConfig {
        ir_noise: false,
        ir_rays: 5,
        ir_aperture_rad: 0.5,
        ..SimConfig::default()
    };
    let mut sim = Sim::with_config(&wall_world(sx + 0.02), 3, cfg);
    face_ps0_east(&mut sim);
    let v = f64::from(sim.proximity()[0]);
    // Oblique rays see the wall slightly farther away: a little below the 676 of 2 cm.
    assert!(v < 676.0 && v > 600.0, "{v}");
}

#[test]
fn ir_new_table_and_far_readings() {
    let cfg = SimConfig {
        ir_table: IrTable::New,
        ir_noise: false,
        ..SimConfig::default()
    };
    let mut sim = Sim::with_config(&open_world(), 1, cfg);
    // Nothing in range: every sensor reads the last row.
    assert_eq!(sim.proximity(), [67; 8]);
    let mut sim = Sim::with_config(&open_world(), 1, SimConfig::default());
    let far = sim.proximity();
    assert!(far.iter().all(|&v| v < 250), "{far:?}");
}

fn block_world() -> World {
    world(
        r#"
name = "block"
[robot]
at = [0.0, 0.0]
heading_deg = 0.0
[[walls]]
a = [3.0, -3.0]
b = [3.0, 3.0]
[target]
shape = "box"
size = 0.06
at = [0.5, 0.0]
"#,
    )
}

#[test]
fn camera_sees_the_blue_block_centred_then_off_centre() {
    let mut sim = Sim::new(&block_world(), 1);
    let img = sim.camera(15, 3, 0.3);
    assert_eq!(img.len(), 45);
    let blue = rgb565([0, 0, 255]);
    assert_eq!(img[15 + 7], blue, "{img:04x?}");
    let x = blue_offset(&img, 15).unwrap_or(f64::NAN);
    assert!(x.abs() < 0.05, "{x}");
    // Turned left, the block moves right in the image, and vice versa.
    assert!(sim.place_robot(0.0, 0.0, 0.08));
    let right = blue_offset(&sim.camera(15, 3, 0.3), 15).unwrap_or(f64::NAN);
    assert!(right > 0.2, "{right}");
    assert!(sim.place_robot(0.0, 0.0, -0.08));
    let left = blue_offset(&sim.camera(15, 3, 0.3), 15).unwrap_or(f64::NAN);
    assert!(left < -0.2, "{left}");
    // Turned away, no blue.
    assert!(sim.place_robot(0.0, 0.0, 1.0));
    assert_eq!(blue_offset(&sim.camera(15, 3, 0.3), 15), None);
    // Size and FOV are configurable.
    assert_eq!(sim.camera(52, 39, 0.84).len(), 52 * 39);
    assert!(sim.camera(0, 3, 0.3).is_empty());
}

#[test]
fn kinematics_straight_and_spin() {
    // 2 s is 83 whole 24 ms substeps (1.992 s) of motion; 2.016 s is 84.
    for (t, moved) in [(2.0, 1.992), (2.016, 2.016)] {
        let mut sim = Sim::new(&open_world(), 1);
        sim.set_wheel_speeds(500, 500);
        sim.advance(Duration::from_secs_f64(t));
        let p = sim.pose();
        let expect = 0.5 * std::f64::consts::TAU * 0.0205 * moved;
        assert!((p.x - expect).abs() < 1e-9, "{} vs {expect}", p.x);
        assert!((p.x - 0.5 * std::f64::consts::TAU * 0.0205 * 2.0).abs() < 0.0011);
        assert!(p.y.abs() < 1e-12 && p.heading.abs() < 1e-12);
        assert_eq!(sim.steps()[0], (500.0 * moved) as i32);
    }
    // Spin on the spot.
    let mut sim = Sim::new(&open_world(), 1);
    sim.set_wheel_speeds(-300, 300);
    sim.advance(Duration::from_millis(960));
    let p = sim.pose();
    assert!(p.x.abs() < 1e-12 && p.y.abs() < 1e-12, "{p:?}");
    let w = 2.0 * 0.3 * std::f64::consts::TAU * 0.0205 / 0.053;
    assert!(
        (p.heading - w * 0.96).abs() < 1e-9,
        "{} vs {}",
        p.heading,
        w * 0.96
    );
    assert_eq!(sim.steps(), [-288, 288]);
    sim.set_steps(5, -7);
    assert_eq!(sim.steps(), [5, -7]);
    // The paper's Webots unit: 0.00683 rad/s per unit.
    let cfg = SimConfig {
        speed_unit: SpeedUnit::Webots,
        ..SimConfig::default()
    };
    let mut sim = Sim::with_config(&open_world(), 1, cfg);
    sim.set_wheel_speeds(500, 500);
    sim.advance(Duration::from_millis(1992));
    let expect = 500.0 * 0.00683 * 0.0205 * 1.992;
    assert!((sim.pose().x - expect).abs() < 1e-9);
}

#[test]
fn wheel_speeds_are_clamped_to_the_model_limit() {
    let mut sim = Sim::new(&open_world(), 1);
    sim.set_wheel_speeds(3000, 3000);
    sim.advance(Duration::from_millis(960));
    assert_eq!(sim.steps(), [960, 960]);
    let cfg = SimConfig {
        speed_limit: 1100,
        ..SimConfig::default()
    };
    let mut sim = Sim::with_config(&open_world(), 1, cfg);
    sim.set_wheel_speeds(-3000, 3000);
    sim.advance(Duration::from_millis(960));
    assert_eq!(sim.steps(), [-1056, 1056]);
}

#[test]
fn no_tunnelling_through_a_wall_at_full_speed() {
    let cfg = SimConfig {
        speed_limit: 1100,
        ..SimConfig::default()
    };
    for speed in [1100i16, -1100] {
        let mut sim = Sim::with_config(&wall_world(0.2), 1, cfg);
        assert!(sim.place_robot(0.0, 0.0, if speed > 0 { 0.0 } else { std::f64::consts::PI }));
        sim.set_wheel_speeds(speed, speed);
        for _ in 0..400 {
            sim.advance(SUBSTEP);
            let x = sim.pose().x;
            assert!(x <= 0.2 - BODY_RADIUS + 1e-9, "{x}");
        }
        assert!((sim.pose().x - (0.2 - BODY_RADIUS)).abs() < 1e-9);
        let st = sim.supervisor();
        assert_eq!(
            st.contacts, 1,
            "one contact event while pressed against the wall"
        );
        assert!(st.collisions_ir >= 1);
    }
}

fn assert_no_overlap(sim: &Sim, what: &str) {
    let p = sim.pose();
    let c = epuck_sim::geom::V2::new(p.x, p.y);
    let others = sim.wanderer_poses();
    for s in sim.statics() {
        if s.solid && s.active {
            let d = s.geom.signed_distance(c);
            assert!(
                d >= BODY_RADIUS - 1e-9,
                "{what}: robot {p:?} into {:?} ({d})",
                s.geom
            );
            for q in &others {
                let d = s.geom.signed_distance(epuck_sim::geom::V2::new(q.x, q.y));
                assert!(
                    d >= BODY_RADIUS - 1e-9,
                    "{what}: wanderer {q:?} into {:?}",
                    s.geom
                );
            }
        }
    }
    for q in &others {
        let d = (q.x - p.x).hypot(q.y - p.y);
        assert!(
            d >= 2.0 * BODY_RADIUS - 1e-9,
            "{what}: robots overlap ({d})"
        );
    }
}

#[test]
fn random_driving_never_interpenetrates() {
    let cfg = SimConfig {
        speed_limit: 1100,
        ..SimConfig::default()
    };
    for name in epuck_sim::BUILTIN_NAMES {
        let w = World::builtin(name).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Sim::with_config(&w, 9, cfg);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for run in 0..3 {
            sim.reset_run(run);
            assert_no_overlap(&sim, name);
            for step in 0..1500 {
                if step % 8 == 0 {
                    sim.set_wheel_speeds(
                        rng.random_range(-1100..=1100),
                        rng.random_range(-1100..=1100),
                    );
                }
                sim.advance(SUBSTEP * 3);
                assert_no_overlap(&sim, name);
            }
        }
    }
}

#[test]
fn doors_close_behind_the_robot() {
    let w = World::builtin("world1").unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Sim::new(&w, 1);
    assert!(sim.place_robot(0.9, 0.775, 0.0));
    sim.set_wheel_speeds(500, 500);
    sim.advance(Duration::from_secs(1));
    // In the doorway: still open.
    assert!(!sim.door_closed(0));
    sim.advance(Duration::from_secs(2));
    assert!(sim.door_closed(0));
    assert!(!sim.door_closed(1));
    let st = sim.supervisor();
    assert_eq!((st.doors_passed, st.doors_total, st.room), (1, 2, Some(1)));
    // No way back.
    sim.set_wheel_speeds(-800, -800);
    sim.advance(Duration::from_secs(5));
    assert!(sim.pose().x >= 1.0 + BODY_RADIUS - 1e-9, "{:?}", sim.pose());
    // The next run opens the doors again.
    sim.reset_run(1);
    assert!(!sim.door_closed(0) && sim.supervisor().doors_passed == 0);
}

#[test]
fn finish_line_and_target_are_detected() {
    let w = World::builtin("world1").unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Sim::new(&w, 1);
    assert!(sim.place_robot(2.75, 0.5, 0.0));
    sim.set_wheel_speeds(500, 500);
    sim.advance(Duration::from_millis(192));
    assert!(!sim.finished());
    sim.advance(Duration::from_secs(1));
    assert!(sim.supervisor().finished);

    let w = World::builtin("world3").unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Sim::new(&w, 1);
    let t = sim
        .statics()
        .iter()
        .find(|s| s.kind == StaticKind::Target)
        .map(|s| s.geom.bound().0)
        .unwrap_or_default();
    assert!(sim.place_robot(t.x, t.y - 0.15, std::f64::consts::FRAC_PI_2));
    assert!(!sim.supervisor().target_reached);
    sim.set_wheel_speeds(300, 300);
    sim.advance(Duration::from_secs(3));
    let st = sim.supervisor();
    assert!(st.target_reached, "{st:?}");
    assert!(st.target_gap.is_some_and(|g| g <= 0.03));
}

#[test]
fn the_dummy_stays_in_the_robots_room() {
    let w = World::builtin("world2").unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Sim::new(&w, 5);
    assert_eq!(sim.wanderer_poses().len(), 1);
    let room_of = |sim: &Sim| {
        let q = sim.wanderer_poses()[0];
        sim.world().room_of(epuck_sim::geom::V2::new(q.x, q.y))
    };
    assert_eq!(room_of(&sim), Some(0));
    // Teleport the robot to room 3: the dummy follows within one control period.
    assert!(sim.place_robot(2.5, 0.5, 0.0));
    sim.advance(CONTROL_PERIOD);
    assert_eq!(sim.supervisor().room, Some(2));
    assert_eq!(room_of(&sim), Some(2));
    // And while the robot drives around.
    let mut sim = Sim::new(&w, 6);
    let mut ctrl = WanderAvoid::new(600);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..3000 {
        let prox = sim.proximity();
        let (l, r) = ctrl.step(&prox, None, &mut rng);
        sim.set_wheel_speeds(l, r);
        sim.advance(CONTROL_PERIOD);
        assert_eq!(room_of(&sim), sim.supervisor().room);
    }
}

fn run_log(world: &World, seed: u64, extra_reads: bool) -> (Vec<[u64; 4]>, [i32; 2], String) {
    let mut sim = Sim::new(world, seed);
    let mut ctrl = WanderAvoid::new(500);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..1500 {
        let prox = sim.proximity();
        if extra_reads {
            let _ = sim.proximity();
            let _ = sim.camera(40, 40, 0.84);
        }
        let img = sim.camera(15, 3, 0.3);
        let (l, r) = ctrl.step(&prox, blue_offset(&img, 15), &mut rng);
        sim.set_wheel_speeds(l, r);
        if extra_reads {
            // Same total time, split unevenly, with reads in between.
            sim.advance(Duration::from_millis(100));
            let _ = sim.proximity();
            sim.advance(Duration::from_millis(92));
        } else {
            sim.advance(CONTROL_PERIOD);
        }
    }
    let log = sim
        .trajectory()
        .points
        .iter()
        .map(|p| {
            [
                p.t.to_bits(),
                p.x.to_bits(),
                p.y.to_bits(),
                p.heading[0].to_bits(),
            ]
        })
        .collect();
    (log, sim.steps(), format!("{:?}", sim.supervisor()))
}

#[test]
fn same_seed_same_trajectory_bit_for_bit() {
    for name in ["world2", "pen"] {
        let w = World::builtin(name).unwrap_or_else(|e| panic!("{e}"));
        let a = run_log(&w, 11, false);
        let b = run_log(&w, 11, false);
        assert_eq!(a, b, "{name}");
        // Reading the sensors more often, or advancing in uneven pieces, changes nothing.
        let c = run_log(&w, 11, true);
        assert_eq!(a, c, "{name}: extra reads");
        let d = run_log(&w, 12, false);
        assert_ne!(a.0, d.0, "{name}: another seed");
    }
}

#[test]
fn advance_is_additive_and_zero_is_a_no_op() {
    let w = World::builtin("world2").unwrap_or_else(|e| panic!("{e}"));
    let split = |parts: &[u64]| {
        let mut sim = Sim::new(&w, 3);
        sim.set_wheel_speeds(700, 650);
        for &ms in parts {
            sim.advance(Duration::from_millis(ms));
        }
        sim.advance(Duration::ZERO);
        let p = sim.pose();
        (
            [p.x.to_bits(), p.y.to_bits(), p.heading.to_bits()],
            sim.sim_time(),
            sim.proximity(),
            sim.steps(),
        )
    };
    let whole = split(&[192 * 20]);
    assert_eq!(whole, split(&[192 * 7, 192 * 13]));
    assert_eq!(whole, split(&[24 * 5, 192 * 20 - 24 * 5]));
    assert_eq!(whole, split(&[100, 92, 1000, 192 * 20 - 1192]));
    let mut sim = Sim::new(&w, 3);
    sim.set_wheel_speeds(700, 700);
    let before = (sim.pose(), sim.sim_time(), sim.proximity());
    sim.advance(Duration::ZERO);
    assert_eq!(before, (sim.pose(), sim.sim_time(), sim.proximity()));
}

#[test]
fn runs_are_replaced_deterministically() {
    let w = World::builtin("world3").unwrap_or_else(|e| panic!("{e}"));
    let layout = |sim: &Sim| {
        let t = sim
            .statics()
            .iter()
            .find(|s| s.kind == StaticKind::Target)
            .map(|s| s.geom.bound().0);
        (sim.pose(), t, sim.wanderer_poses())
    };
    let mut a = Sim::new(&w, 8);
    let first = layout(&a);
    a.set_wheel_speeds(500, 500);
    a.advance(Duration::from_secs(10));
    a.reset_run(3);
    let mut b = Sim::new(&w, 8);
    b.reset_run(3);
    assert_eq!(layout(&a), layout(&b));
    assert_ne!(layout(&a), first, "start and target change between runs");
    a.reset_run(0);
    assert_eq!(layout(&a), first);
    assert_eq!(a.sim_time(), Duration::ZERO);
    // The robot starts south of the pillars, the target is in the north.
    for run in 0..20 {
        a.reset_run(run);
        let (p, t, _) = layout(&a);
        assert!(p.y < 0.75 && t.is_some_and(|t| t.y > 0.75), "{p:?} {t:?}");
    }
    // The pen re-places its obstacles too.
    let pen = World::builtin("pen").unwrap_or_else(|e| panic!("{e}"));
    let mut s = Sim::new(&pen, 2);
    let obstacles = |s: &Sim| {
        s.statics()
            .iter()
            .filter(|x| x.kind == StaticKind::Obstacle)
            .map(|x| x.geom.bound().0)
            .collect::<Vec<_>>()
    };
    let o0 = obstacles(&s);
    assert_eq!(o0.len(), 3);
    s.reset_run(1);
    assert_ne!(obstacles(&s), o0);
    // Random placement never overlaps anything.
    for name in ["world3", "world4", "pen"] {
        let w = World::builtin(name).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Sim::new(&w, 21);
        for run in 0..200 {
            sim.reset_run(run);
            assert_no_overlap(&sim, name);
            assert_eq!(sim.wanderer_poses().len(), 1, "{name} run {run}");
        }
    }
}

#[test]
fn drive_reaches_the_target_in_the_pen() {
    let w = World::builtin("pen").unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Sim::new(&w, 1);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (end, cycles) = drive(
        &mut sim,
        &mut WanderAvoid::new(500),
        &mut rng,
        Duration::from_secs(1000),
    );
    assert_eq!(
        end,
        epuck_sim::controller::DriveEnd::TargetReached,
        "{cycles}"
    );
}

#[test]
fn a_bad_world_file_names_the_file_and_field() {
    let dir = std::env::temp_dir().join(format!("epuck-sim-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let path = dir.join("bad.toml");
    std::fs::write(
        &path,
        "name = \"bad\"\n[robot]\nat = [0.5, 0.5]\n[[walls]]\na = [0, 0]\nb = [1, 0]\nheight = -2\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let e = World::from_file(&path)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.starts_with(&path.display().to_string()), "{e}");
    assert!(e.contains("walls[0].height") && e.contains("-2"), "{e}");
    let e = World::load(path.to_str().unwrap_or(""))
        .err()
        .map(|e| e.to_string());
    assert!(e.is_some_and(|e| e.contains("walls[0].height")));
    let missing = dir.join("missing.toml");
    let e = World::load(missing.to_str().unwrap_or(""))
        .err()
        .map(|e| e.to_string());
    assert!(e.is_some_and(|e| e.contains("missing.toml")));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sim_works_as_a_boxed_body() {
    let w = World::builtin("pen").unwrap_or_else(|e| panic!("{e}"));
    let mut body: Box<dyn Body + Send> = Box::new(Sim::new(&w, 1));
    body.set_wheel_speeds(200, 200);
    body.advance(CONTROL_PERIOD);
    assert_eq!(body.sim_time(), CONTROL_PERIOD);
    assert_eq!(body.ambient(), [3800; 8]);
    assert_eq!(body.camera(15, 3, 0.3).len(), 45);
}
