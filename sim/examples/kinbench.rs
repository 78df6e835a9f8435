//! The kinematic lane of `bench -- sim` alone, for profiling and quick A/B runs: one e-puck
//! in a built-in world (seed 1, the driver's RNG seeded 2) driven by the built-in controller
//! (IR every 192 ms, the 15×3 camera when no obstacle is near), runs of up to 1250 s, for
//! about `secs` of this thread's CPU time (or exactly `runs` runs). Prints `rtf_per_core`, simulated seconds per CPU
//! second (`cargo run --release -p epuck-sim --example kinbench -- world2 3 [runs]`).

use std::time::Duration;

use epuck_sim::controller::{WanderAvoid, drive};
use epuck_sim::{Sim, World};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// This thread's CPU time so far (from the kernel's schedstat).
fn thread_cpu() -> Duration {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    let ns: u64 = s
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    Duration::from_nanos(ns)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "world1".into());
    let secs: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(3.0);
    // Or a fixed number of runs (for instruction counts: `perf stat -e instructions:u`).
    let max_runs: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(u32::MAX);
    let world = World::builtin(&name).expect("a built-in world");
    let mut sim = Sim::new(&world, 1);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let limit = Duration::from_secs(1250);
    let (mut runs, mut sim_s, mut cycles) = (0u32, 0.0, 0u64);
    let c0 = thread_cpu();
    while runs < max_runs && (max_runs < u32::MAX || (thread_cpu() - c0).as_secs_f64() < secs) {
        sim.reset_run(runs);
        let mut ctrl = WanderAvoid::new(500);
        let (_, n) = drive(&mut sim, &mut ctrl, &mut rng, limit);
        runs += 1;
        cycles += n;
        sim_s += sim.supervisor().sim_time.as_secs_f64();
    }
    let cpu = (thread_cpu() - c0).as_secs_f64();
    println!(
        "world={name} rtf_per_core={:.0} us_per_cycle={:.3} runs={runs} cycles={cycles}",
        sim_s / cpu,
        cpu * 1e6 / cycles.max(1) as f64
    );
}
