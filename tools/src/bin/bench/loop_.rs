//! `bench -- loop`: the daemon for 60 s of real time on the sim transport (the SIE with the
//! shipped seeds, the virtual robot on the `pen` simulator over the loopback), printing
//! `loop_period_ms_p50=`, `loop_jitter_ms_p99=`, `loop_cpu_us_per_cycle=`, `loop_rss_mib=`.
//!
//! `EPUCKD_BENCH_LOOP_SECS` shortens the run (default 60).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use epuckd::config::Config;
use epuckd::config::daemon::{SystemKind, TransportKind};
use epuckd::daemon::Control;
use epuckd::daemon::launch::{self, LaunchOptions};
use tokio::sync::mpsc;

/// CPU time of every thread of this process so far (`/proc/self/task/*/schedstat`, ns).
fn cpu_ns() -> u64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    dir.filter_map(Result::ok)
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .sum()
}

/// Peak resident set (`VmHWM`), MiB.
fn rss_peak_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kib| kib / 1024.0)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// CPU per wake-up of a bare 192 ms tokio interval doing nothing: what sleeping and waking
/// costs on this machine, whatever the loop does.
fn idle_wakeup_cpu_us(ticks: u32, aligned: bool) -> anyhow::Result<f64> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let origin = tokio::time::Instant::now();
    Ok(rt.block_on(async {
        let p = Duration::from_millis(192);
        let start = if aligned {
            epuckd::daemon::engine::aligned_start(origin, tokio::time::Instant::now(), p)
        } else {
            tokio::time::Instant::now()
        };
        let mut iv = tokio::time::interval_at(start, p);
        iv.tick().await;
        let c0 = cpu_ns();
        for _ in 0..ticks {
            iv.tick().await;
        }
        (cpu_ns() - c0) as f64 / 1e3 / f64::from(ticks)
    }))
}

/// CPU per cycle of the same daemon in virtual time (`--fast`): the loop's own work — the
/// controller, both codecs, the virtual robot and the simulator — without any sleeping.
fn work_us_per_cycle(cfg: &Config) -> anyhow::Result<f64> {
    let mut cfg = cfg.clone();
    cfg.daemon.fast = true;
    cfg.daemon.runs = Some(3);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .start_paused(true)
        .build()?;
    let (_tx, mut rx) = mpsc::unbounded_channel();
    let c0 = cpu_ns();
    let fin = rt
        .block_on(launch::run(
            &cfg,
            &mut rx,
            LaunchOptions {
                out: Box::new(std::io::sink()),
                ..LaunchOptions::default()
            },
        ))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let cpu = cpu_ns() - c0;
    let cycles: u64 = fin
        .report
        .context("the daemon did not start")?
        .summaries
        .iter()
        .map(|s| s.cycles)
        .sum();
    Ok(cpu as f64 / 1e3 / cycles.max(1) as f64)
}

pub fn run() -> anyhow::Result<()> {
    let secs: u64 = std::env::var("EPUCKD_BENCH_LOOP_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut cfg = Config::default();
    cfg.daemon.transport = Some(TransportKind::Sim);
    cfg.daemon.seeds = root.join("config/seeds.json");
    if !cfg.daemon.seeds.is_file() {
        eprintln!("loop: no config/seeds.json yet; benchmarking the unseeded UIE instead");
        cfg.daemon.system = SystemKind::Uie;
    }
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("tokio runtime")?;
    let origin = tokio::time::Instant::now();
    let (samples, finished) = rt.block_on(async {
        let (tx, rx) = mpsc::unbounded_channel();
        // CPU is sampled inside the steady state (after start-up, before shutdown).
        let sampler = tokio::spawn(async move {
            let warm = Duration::from_secs(secs.min(10)) / 2;
            tokio::time::sleep(warm).await;
            let a = (tokio::time::Instant::now(), cpu_ns());
            tokio::time::sleep(Duration::from_secs(secs) - warm * 2).await;
            let b = (tokio::time::Instant::now(), cpu_ns());
            tokio::time::sleep(warm).await;
            let _ = tx.send(Control::Shutdown);
            (a, b)
        });
        let r = launch::spawn(
            cfg.clone(),
            rx,
            LaunchOptions {
                out: Box::new(std::io::sink()),
                record_timing: true,
                wheel_origin: Some(origin),
                ..LaunchOptions::default()
            },
        )
        .await
        .context("the daemon task")?;
        anyhow::Ok((sampler.await, r))
    })?;
    let ((t1, cpu1), (t2, cpu2)) = samples.context("cpu sampler")?;
    let report = finished
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .report
        .context("the daemon did not start")?;
    let t = &report.timing;
    anyhow::ensure!(t.len() > 2, "only {} cycles ran", t.len());
    let mut periods: Vec<f64> = t
        .windows(2)
        .map(|w| (w[1].woke - w[0].woke).as_secs_f64() * 1e3)
        .collect();
    periods.sort_by(f64::total_cmp);
    // The grid itself: the deadlines the interval handed out (wake-up minus lateness), so a
    // long period can be told apart as a late wake-up or a stretched grid.
    let mut grid: Vec<f64> = t
        .windows(2)
        .map(|w| ((w[1].woke - w[1].late) - (w[0].woke - w[0].late)).as_secs_f64() * 1e3)
        .collect();
    grid.sort_by(f64::total_cmp);
    let mut late: Vec<f64> = t.iter().map(|c| c.late.as_secs_f64() * 1e3).collect();
    late.sort_by(f64::total_cmp);
    let cycles: u64 = report.summaries.iter().map(|s| s.cycles).sum();
    let steady = t
        .iter()
        .filter(|c| c.woke >= t1 && c.woke < t2)
        .count()
        .max(1);
    println!("loop_cycles={cycles}");
    println!("loop_missed_ticks={}", report.missed_ticks);
    println!("loop_period_ms_p50={:.3}", percentile(&periods, 0.5));
    println!("loop_deadline_period_ms_p50={:.3}", percentile(&grid, 0.5));
    // Over the steady cycles (consecutive ones only: a run's end skips a record).
    let steady_periods: Vec<f64> = periods
        .iter()
        .copied()
        .filter(|p| *p < 1.5 * 192.0)
        .collect();
    println!(
        "loop_period_ms_mean={:.3}",
        steady_periods.iter().sum::<f64>() / steady_periods.len().max(1) as f64
    );
    println!("loop_jitter_ms_p99={:.3}", percentile(&late, 0.99));
    println!(
        "loop_jitter_ms_max={:.3}",
        late.last().copied().unwrap_or(f64::NAN)
    );
    println!(
        "loop_cpu_us_per_cycle={:.1}",
        (cpu2 - cpu1) as f64 / 1e3 / steady as f64
    );
    println!("loop_rss_mib={:.1}", rss_peak_mib());
    println!("loop_work_us_per_cycle={:.1}", work_us_per_cycle(&cfg)?);
    println!(
        "loop_idle_wakeup_cpu_us={:.1}",
        idle_wakeup_cpu_us(26, false)?
    );
    println!(
        "loop_idle_wakeup_aligned_cpu_us={:.1}",
        idle_wakeup_cpu_us(26, true)?
    );
    Ok(())
}
