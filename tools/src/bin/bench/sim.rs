//! `bench -- sim`: simulator speed, one e-puck in `world1` with IR every 192 ms and the
//! 15×3 / 0.3 rad camera read only when no obstacle is near (paper §4.2), driven by the
//! built-in wander / avoid / go-to-blue controller, on one thread.
//!
//! `sim_rtf_per_core` is simulated seconds per second of this thread's CPU time (from
//! `/proc/thread-self/schedstat`, so other processes on a shared machine do not count
//! against it); `sim_rtf_wall` is the same per wall-clock second.
//!
//! Both physics backends run side by side, interleaved per repetition so that machine noise
//! hits them alike: keys without a backend suffix are the kinematic backend; `_rapier` is the
//! rapier backend (free flight on, the default); `_rapier_every_substep` steps rapier's solver
//! in every substep (the reference). `sim_rapier_stepped_share` is the fraction of substeps
//! the default rapier run handed to the solver.

use std::time::{Duration, Instant};

use epuck_sim::controller::{DriveEnd, WanderAvoid, drive};
use epuck_sim::{Physics, Sim, SimConfig, World};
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

/// One backend's run: its simulator, driver RNG and totals.
struct Lane {
    suffix: &'static str,
    sim: Sim,
    rng: ChaCha8Rng,
    cycles: u64,
    runs: u32,
    finished: u32,
    sim_s: f64,
    cpu: f64,
    wall: f64,
    best: f64,
}

fn bench_world(name: &str, suffix: &str) -> anyhow::Result<()> {
    let world = World::builtin(name)?;
    let lane = |physics: Physics, free: bool, suffix: &'static str| Lane {
        suffix,
        sim: Sim::with_config(
            &world,
            1,
            SimConfig {
                physics,
                rapier_free_flight: free,
                ..SimConfig::default()
            },
        ),
        rng: ChaCha8Rng::seed_from_u64(2),
        cycles: 0,
        runs: 0,
        finished: 0,
        sim_s: 0.0,
        cpu: 0.0,
        wall: 0.0,
        best: 0.0,
    };
    let mut lanes = [
        lane(Physics::Kinematic, true, ""),
        lane(Physics::Rapier, true, "_rapier"),
        lane(Physics::Rapier, false, "_rapier_every_substep"),
    ];
    // One "evaluation" = up to 1250 s (the GA's limit, §4.2) or the finish line.
    let limit = Duration::from_secs(1250);
    for _rep in 0..5 {
        for l in &mut lanes {
            let (c0, w0, s0) = (thread_cpu(), Instant::now(), l.sim_s);
            while w0.elapsed() < Duration::from_millis(600) {
                l.sim.reset_run(l.runs);
                let mut ctrl = WanderAvoid::new(500);
                let (end, n) = drive(&mut l.sim, &mut ctrl, &mut l.rng, limit);
                l.runs += 1;
                l.finished += u32::from(end == DriveEnd::Finished);
                l.cycles += n;
                l.sim_s += l.sim.supervisor().sim_time.as_secs_f64();
            }
            let wall = w0.elapsed().as_secs_f64();
            let used = match (c0, thread_cpu()) {
                (Some(a), Some(b)) => (b - a).as_secs_f64(),
                _ => wall,
            };
            l.cpu += used;
            l.wall += wall;
            l.best = l.best.max((l.sim_s - s0) / used);
        }
    }
    for l in &lanes {
        let s = format!("{}{suffix}", l.suffix);
        println!("sim_rtf_per_core{s}={:.0}", l.sim_s / l.cpu);
        println!("sim_rtf_per_core_best_of_5{s}={:.0}", l.best);
        println!("sim_rtf_wall{s}={:.0}", l.sim_s / l.wall);
        println!(
            "sim_us_per_cycle{s}={:.3}",
            l.cpu * 1e6 / l.cycles.max(1) as f64
        );
        println!("sim_cycles{s}={}", l.cycles);
        println!("sim_runs{s}={}", l.runs);
        println!("sim_runs_finished{s}={}", l.finished);
    }
    let (stepped, free) = lanes[1].sim.rapier_substeps();
    println!(
        "sim_rapier_stepped_share{suffix}={:.4}",
        stepped as f64 / (stepped + free).max(1) as f64
    );
    println!(
        "sim_rapier_cost_ratio{suffix}={:.2}",
        (lanes[1].cpu / lanes[1].sim_s) / (lanes[0].cpu / lanes[0].sim_s)
    );
    Ok(())
}
