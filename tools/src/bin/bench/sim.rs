//! `bench -- sim`: simulator speed, one e-puck in `world1` with IR every 192 ms and the
//! 15×3 / 0.3 rad camera read only when no obstacle is near (paper §4.2), driven by the
//! built-in wander / avoid / go-to-blue controller, on one thread.
//!
//! `sim_rtf_per_core` is simulated seconds per second of this thread's CPU time (from
//! `/proc/thread-self/schedstat`, so other processes on a shared machine do not count
//! against it); `sim_rtf_wall` is the same per wall-clock second.

use std::time::{Duration, Instant};

use epuck_sim::controller::{DriveEnd, WanderAvoid, drive};
use epuck_sim::{Sim, World};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// This thread's CPU time so far, if the kernel tells us.
fn thread_cpu() -> Option<Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(Duration::from_nanos(ns))
}

/// Run the benchmark and print `name=value` lines.
pub fn run() -> anyhow::Result<()> {
    bench_world("world1", "")?;
    // For scale: the cluttered LTL world with its wandering dummy.
    bench_world("world2", "_world2")
}

fn bench_world(name: &str, suffix: &str) -> anyhow::Result<()> {
    let world = World::builtin(name)?;
    let mut sim = Sim::new(&world, 1);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    // One "evaluation" = up to 1250 s (the GA's limit, §4.2) or the finish line.
    let limit = Duration::from_secs(1250);
    let (mut cycles, mut runs, mut finished, mut sim_s) = (0u64, 0u32, 0u32, 0.0);
    let mut best = 0.0f64;
    let cpu0 = thread_cpu();
    let wall0 = Instant::now();
    for _rep in 0..5 {
        let (c0, w0, s0) = (thread_cpu(), Instant::now(), sim_s);
        while w0.elapsed() < Duration::from_millis(600) {
            sim.reset_run(runs);
            let mut ctrl = WanderAvoid::new(500);
            let (end, n) = drive(&mut sim, &mut ctrl, &mut rng, limit);
            runs += 1;
            finished += u32::from(end == DriveEnd::Finished);
            cycles += n;
            sim_s += sim.supervisor().sim_time.as_secs_f64();
        }
        let used = match (c0, thread_cpu()) {
            (Some(a), Some(b)) => (b - a).as_secs_f64(),
            _ => w0.elapsed().as_secs_f64(),
        };
        best = best.max((sim_s - s0) / used);
    }
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = match (cpu0, thread_cpu()) {
        (Some(a), Some(b)) => (b - a).as_secs_f64(),
        _ => wall,
    };
    println!("sim_rtf_per_core{suffix}={:.0}", sim_s / cpu);
    println!("sim_rtf_per_core_best_of_5{suffix}={best:.0}");
    println!("sim_rtf_wall{suffix}={:.0}", sim_s / wall);
    println!(
        "sim_us_per_cycle{suffix}={:.3}",
        cpu * 1e6 / cycles.max(1) as f64
    );
    println!("sim_cycles{suffix}={cycles}");
    println!("sim_runs{suffix}={runs}");
    println!("sim_runs_finished{suffix}={finished}");
    Ok(())
}
