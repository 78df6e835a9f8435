//! `bench -- sim`: simulator speed, one e-puck in `world1` with IR every 192 ms and the
//! 15×3 / 0.3 rad camera read only when no obstacle is near (paper §4.2), driven by the
//! built-in wander / avoid / go-to-blue controller, on one thread.

use std::time::{Duration, Instant};

use epuck_sim::controller::{WanderAvoid, drive};
use epuck_sim::{Sim, World};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Run the benchmark and print `name=value` lines.
pub fn run() -> anyhow::Result<()> {
    let world = World::builtin("world1")?;
    let mut sim = Sim::new(&world, 1);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    // One "evaluation" = up to 1250 s (the GA's limit, §4.2) or the finish line.
    let limit = Duration::from_secs(1250);
    let mut best = 0.0f64;
    let mut total_cycles = 0u64;
    let mut total_sim = 0.0;
    let mut total_wall = 0.0;
    let mut finished = 0u32;
    let mut runs = 0u32;
    for _rep in 0..5 {
        let t0 = Instant::now();
        let mut sim_s = 0.0;
        while t0.elapsed() < Duration::from_millis(600) {
            sim.reset_run(runs);
            let mut ctrl = WanderAvoid::new(500);
            let (end, cycles) = drive(&mut sim, &mut ctrl, &mut rng, limit);
            runs += 1;
            finished += u32::from(end == epuck_sim::controller::DriveEnd::Finished);
            total_cycles += cycles;
            sim_s += sim.supervisor().sim_time.as_secs_f64();
        }
        let wall = t0.elapsed().as_secs_f64();
        best = best.max(sim_s / wall);
        total_sim += sim_s;
        total_wall += wall;
    }
    let median_like = total_sim / total_wall;
    println!("sim_rtf_per_core={median_like:.0}");
    println!("sim_rtf_per_core_best_of_5={best:.0}");
    println!(
        "sim_us_per_cycle={:.3}",
        total_wall * 1e6 / total_cycles.max(1) as f64
    );
    println!("sim_runs={runs}");
    println!("sim_runs_finished={finished}");
    Ok(())
}
