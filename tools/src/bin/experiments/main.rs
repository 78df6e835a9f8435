//! `experiments`: reproduce the paper's §6 (Tables 6–10, H1–H4) in the simulator.
//!
//! ```text
//! experiments run [--only ltl|stl|nine]... [--trials N] [--repeats N] [--seed N]
//!                 [--seed-files K] [--attempts N] [--shard K/N] [--seeds FILE]...
//!                 [--seeds-nine FILE]... [--threads N] --out DIR
//! experiments merge DIR... --out DIR
//! experiments report DIR
//! ```
//!
//! Drives the library directly (no subprocess per trial); trials run in parallel (rayon) and
//! are deterministic per seed; `--shard K/N` runs a deterministic slice that `merge` combines
//! into the identical report.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Parser, Subcommand};
use epuck_tools::plan::{Experiment, PlanParams, Shard};
use epuck_tools::run::{self, RunConfig, SeedsSource};
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::seeds::SeedsFile;
use epuckd::trial::TrialSettings;

#[derive(Parser)]
#[command(about = "Reproduce the paper's experiments (Tables 6–10, H1–H4) in the simulator")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the sweep (or one shard of it) and write CSVs, report and plots into --out.
    Run(RunArgs),
    /// Merge shard output directories into one (CSVs, report, plots).
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Re-generate report.md and the plots of an output directory from its CSVs.
    Report {
        /// Output directory of `run` or `merge`.
        dir: PathBuf,
    },
}

#[derive(Parser)]
struct RunArgs {
    /// Experiments to run (repeat or comma-separate): ltl, stl, nine. Default: all.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// STL trials per system and world (paper: 30).
    #[arg(long, default_value_t = 30)]
    trials: u32,
    /// LTL repeats per population scheme and world (paper: 10).
    #[arg(long, default_value_t = 10)]
    repeats: u32,
    /// Base seed of every derived seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Run only slice K of N (1-based), e.g. 3/8.
    #[arg(long, default_value = "1/1")]
    shard: Shard,
    /// Independent seeds files per STL experiment (8 and 9 antigens): the seeded systems run
    /// every trial on each, and the report gives Tables 8–10 and H2/H4 per file and pooled.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u8).range(1..=20))]
    seed_files: u8,
    /// Seeds file (8 antigens) for SIE/SRL, repeatable (as many as --seed-files); default:
    /// evolve with the GA (`--limits stl`, re-run until the §6.4 target is met).
    #[arg(long)]
    seeds: Vec<PathBuf>,
    /// Seeds file (9 antigens) for the nine-antigen SIE/SRL, repeatable; default: evolve.
    #[arg(long)]
    seeds_nine: Vec<PathBuf>,
    /// GA runs per seeds file before giving up on the §6.4 target.
    #[arg(long, default_value_t = epuck_tools::ltl::SEEDS_ATTEMPTS)]
    attempts: u32,
    /// Learning-core configuration (TOML); default: the built-in defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// End a run at 100 collisions (daemon behaviour) instead of the paper's accounting.
    #[arg(long)]
    stop_at_collision_cap: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

fn load_seeds(paths: &[PathBuf], files: u8, flag: &str) -> anyhow::Result<Vec<SeedsSource>> {
    if !paths.is_empty() && paths.len() != usize::from(files) {
        anyhow::bail!(
            "{flag} given {} time(s) but --seed-files is {files}: pass one {flag} per seeds file (e.g. --seed-files {})",
            paths.len(),
            paths.len()
        );
    }
    paths
        .iter()
        .map(|p| {
            Ok(SeedsSource {
                file: SeedsFile::load(p)?,
                origin: p.display().to_string(),
            })
        })
        .collect()
}

fn run_cmd(a: RunArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    if let Some(n) = a.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot set up the thread pool")?;
    }
    let experiments: Vec<Experiment> = if a.only.is_empty() {
        Experiment::ALL.to_vec()
    } else {
        let mut v = Vec::new();
        for s in &a.only {
            let e: Experiment = s.parse().map_err(anyhow::Error::msg)?;
            if !v.contains(&e) {
                v.push(e);
            }
        }
        v.sort();
        v
    };
    let config = match &a.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    let params = PlanParams {
        base_seed: a.seed,
        experiments: experiments.clone(),
        trials: a.trials,
        repeats: a.repeats,
        seed_files: a.seed_files,
    };
    let mut seeds_stl = load_seeds(&a.seeds, a.seed_files, "--seeds")?;
    let mut seeds_nine = load_seeds(&a.seeds_nine, a.seed_files, "--seeds-nine")?;
    for (e, slot, scheme) in [
        (Experiment::Stl, &mut seeds_stl, AntigenScheme::Eight),
        (Experiment::Nine, &mut seeds_nine, AntigenScheme::Nine),
    ] {
        if experiments.contains(&e) && slot.is_empty() {
            for k in 0..a.seed_files {
                let t = Instant::now();
                eprintln!(
                    "evolving {e} seeds file {}/{} with the GA (world1, 5 x 10, --limits stl)…",
                    k + 1,
                    a.seed_files
                );
                let s = epuck_tools::ltl::evolve_stl_seeds(
                    &config, a.seed, e, k, scheme, &a.out, a.attempts,
                )?;
                eprintln!(
                    "  done in {:.1} s ({} attempt(s))",
                    t.elapsed().as_secs_f64(),
                    s.file.attempts.len()
                );
                slot.push(s);
            }
        }
    }
    let mut options = Vec::new();
    if let Some(p) = &a.config {
        options.push(format!("--config {}", p.display()));
    }
    for (flag, v) in [("--seeds", &a.seeds), ("--seeds-nine", &a.seeds_nine)] {
        for p in v {
            options.push(format!("{flag} {}", p.display()));
        }
    }
    if a.attempts != epuck_tools::ltl::SEEDS_ATTEMPTS {
        options.push(format!("--attempts {}", a.attempts));
    }
    if a.stop_at_collision_cap {
        options.push("--stop-at-collision-cap".into());
    }
    let cfg = RunConfig {
        params,
        shard: a.shard,
        seeds_stl,
        seeds_nine,
        config,
        settings: TrialSettings {
            stop_at_collision_cap: a.stop_at_collision_cap,
            ..TrialSettings::default()
        },
        progress: !a.quiet,
        options,
    };
    let stats = run::run(&cfg, &a.out, Some(epuck_tools::ltl::run_ltl_trials))?;
    let wall = start.elapsed().as_secs_f64();
    println!("trials={}", stats.trials);
    println!("shard={}", a.shard);
    println!("stl_sim_time_s={:.0}", stats.sim_s.abs());
    println!("wall_time_s={wall:.1}");
    println!("report={}", a.out.join(run::files::REPORT).display());
    Ok(())
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().cmd {
        Cmd::Run(a) => run_cmd(a),
        Cmd::Merge { dirs, out } => {
            let (n, expected) = run::merge(&dirs, &out)?;
            if n != expected {
                eprintln!("warning: merged {n} of the sweep's {expected} trials (missing shards?)");
            }
            println!("merged={n}");
            println!("report={}", out.join(run::files::REPORT).display());
            Ok(())
        }
        Cmd::Report { dir } => {
            let ds = run::load_dataset(&dir)?;
            run::write_report(&ds, &dir)?;
            println!("report={}", dir.join(run::files::REPORT).display());
            Ok(())
        }
    }
}
