//! A fingerprint of the simulator's behaviour: every built-in world (both backends) driven by
//! the built-in controller for a few runs and seeds, hashing every trajectory point, IR
//! reading, camera image and supervisor status bit for bit. Refactors and speed work must
//! leave the printed hashes unchanged (`cargo run --release -p epuck-sim --features rapier --example
//! fingerprint`).

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::time::Duration;

use epuck_sim::controller::{WanderAvoid, blue_offset};
use epuck_sim::{
    BUILTIN_NAMES, Body, CONTROL_PERIOD, IrTable, Physics, Sim, SimConfig, SpeedUnit, World,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() {
    let mut all = DefaultHasher::new();
    for name in BUILTIN_NAMES {
        let world = World::builtin(name).expect("built-in world");
        // The defaults on both backends, and a configuration with every other knob turned:
        // three rays per IR sensor, the new table, the Webots unit, the e-puck2's limit.
        let variants = [
            ("kinematic", SimConfig::default()),
            (
                "rapier",
                SimConfig {
                    physics: Physics::Rapier,
                    ..SimConfig::default()
                },
            ),
            (
                "kinematic-3rays-new-webots-epuck2",
                SimConfig {
                    ir_rays: 3,
                    ir_table: IrTable::New,
                    speed_unit: SpeedUnit::Webots,
                    ..SimConfig::epuck2()
                },
            ),
        ];
        for (label, cfg) in variants {
            let physics = cfg.physics;
            let mut h = DefaultHasher::new();
            let runs = if physics == Physics::Rapier { 2 } else { 12 };
            for seed in [1u64, 7, 42] {
                let mut sim = Sim::with_config(&world, seed, cfg);
                let mut rng = ChaCha8Rng::seed_from_u64(seed + 100);
                for run in 0..runs {
                    sim.reset_run(run);
                    let mut ctrl = WanderAvoid::new(500);
                    let limit = Duration::from_secs(600);
                    while !sim.finished() && !sim.target_reached() && sim.sim_time() < limit {
                        let prox = sim.proximity();
                        prox.hash(&mut h);
                        let near = prox.iter().any(|&v| v >= 250);
                        let img = sim.camera(15, 3, 0.3);
                        img.hash(&mut h);
                        let blue = if near { None } else { blue_offset(&img, 15) };
                        let (l, r) = ctrl.step(&prox, blue, &mut rng);
                        sim.set_wheel_speeds(l, r);
                        // An odd read between ticks too (the noise stream for off-tick reads).
                        sim.advance(CONTROL_PERIOD / 2);
                        sim.proximity().hash(&mut h);
                        sim.advance(CONTROL_PERIOD / 2);
                    }
                    let st = sim.supervisor();
                    format!("{st:?}").hash(&mut h);
                    sim.steps().hash(&mut h);
                    let t = sim.trajectory();
                    for p in &t.points {
                        [p.t, p.x, p.y, p.heading[0], p.heading[1]]
                            .map(f64::to_bits)
                            .hash(&mut h);
                    }
                    for c in t.contacts.iter().chain(&t.ir_collisions) {
                        c.map(f64::to_bits).hash(&mut h);
                    }
                    for w in sim.wanderer_poses() {
                        [w.x, w.y, w.heading].map(f64::to_bits).hash(&mut h);
                    }
                }
            }
            let v = h.finish();
            v.hash(&mut all);
            println!("{name} {label} {v:016x}");
        }
    }
    println!("all {:016x}", all.finish());
}
