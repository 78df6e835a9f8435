//! `bench -- loop`: the daemon for 60 s of real time on the sim transport (the SIE with the
//! shipped seeds, the virtual robot on the `pen` simulator over the loopback), printing
//! `loop_period_ms_p50=`, `loop_jitter_ms_p99=`, `loop_cpu_us_per_cycle=`, `loop_rss_mib=`.
//!
//! `EPUCKD_BENCH_LOOP_SECS` shortens the run (default 60).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use epuckd::config::Config;
use epuckd::daemon::Control;
use epuckd::daemon::config::{SystemKind, TransportKind};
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
    let (cpu, finished) = rt.block_on(async {
        let (tx, mut rx) = mpsc::unbounded_channel();
        tokio::spawn(async move {
            tokio::time::sleep(Duration::from_secs(secs)).await;
            let _ = tx.send(Control::Shutdown);
        });
        let cpu0 = cpu_ns();
        let r = launch::run(
            &cfg,
            &mut rx,
            LaunchOptions {
                out: Box::new(std::io::sink()),
                record_timing: true,
                ..LaunchOptions::default()
            },
        )
        .await;
        (cpu_ns() - cpu0, r)
    });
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
    let mut late: Vec<f64> = t.iter().map(|c| c.late.as_secs_f64() * 1e3).collect();
    late.sort_by(f64::total_cmp);
    let cycles = report
        .summaries
        .iter()
        .map(|s| s.cycles)
        .sum::<u64>()
        .max(1);
    println!("loop_cycles={cycles}");
    println!("loop_missed_ticks={}", report.missed_ticks);
    println!("loop_period_ms_p50={:.3}", percentile(&periods, 0.5));
    println!("loop_jitter_ms_p99={:.3}", percentile(&late, 0.99));
    println!(
        "loop_jitter_ms_max={:.3}",
        late.last().copied().unwrap_or(f64::NAN)
    );
    println!(
        "loop_cpu_us_per_cycle={:.1}",
        cpu as f64 / 1e3 / cycles as f64
    );
    println!("loop_rss_mib={:.1}", rss_peak_mib());
    Ok(())
}
