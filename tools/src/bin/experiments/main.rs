//! `experiments`: reproduce the paper's §6 (Tables 6–10, H1–H4) in the simulator.
//!
//! ```text
//! experiments run [--only ltl|stl|nine]... [--trials N] [--repeats N] [--seed N]
//!                 [--shard K/N] [--seeds FILE] [--seeds-nine FILE] [--threads N] --out DIR
//! experiments merge DIR... --out DIR
//! experiments report DIR
//! experiments crosscheck KINEMATIC_DIR RAPIER_DIR --out FILE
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
    /// Compare two runs that differ only in `--physics` (verdicts, Table 8 means) into a
    /// Markdown file (docs/experiments/physics-crosscheck.md).
    Crosscheck {
        /// Output directory of the `--physics kinematic` run.
        kinematic: PathBuf,
        /// Output directory of the `--physics rapier` run.
        rapier: PathBuf,
        /// The commands that made them, quoted in the file.
        #[arg(long)]
        how: Option<String>,
        /// Markdown file to write.
        #[arg(long)]
        out: PathBuf,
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
    /// Seeds file (8 antigens) for SIE/SRL; default: evolve with the GA (`--limits stl`).
    #[arg(long)]
    seeds: Option<PathBuf>,
    /// Seeds file (9 antigens) for the nine-antigen SIE/SRL; default: evolve with the GA.
    #[arg(long)]
    seeds_nine: Option<PathBuf>,
    /// Learning-core configuration (TOML); default: the built-in defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// End a run at 100 collisions (daemon behaviour) instead of the paper's accounting.
    #[arg(long)]
    stop_at_collision_cap: bool,
    /// The simulator's physics backend for every trial and GA run (overrides the config's
    /// `[sim] physics`; docs/physics.md).
    #[arg(long, value_name = "kinematic|rapier")]
    physics: Option<epuck_sim::Physics>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// Output directory (must be empty or new, unless --force).
    #[arg(long)]
    out: PathBuf,
    /// Write into a non-empty --out directory, overwriting what is there.
    #[arg(long)]
    force: bool,
}

/// Refuse to write into a directory that already holds files (a previous run's report and
/// CSVs would be silently mixed with or replaced by this one's), unless `force`.
fn check_out_dir(out: &std::path::Path, force: bool) -> anyhow::Result<()> {
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(()); // does not exist yet (or is not a directory: the writer will say)
    };
    let mut names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if names.is_empty() || force {
        return Ok(());
    }
    names.sort();
    anyhow::bail!(
        "--out {}: not empty ({} entries, e.g. {}); choose a new directory, or add --force to overwrite",
        out.display(),
        names.len(),
        names[0]
    )
}

fn load_seeds(path: &Option<PathBuf>) -> anyhow::Result<Option<SeedsSource>> {
    let Some(p) = path else { return Ok(None) };
    let file = SeedsFile::load(p)?;
    Ok(Some(SeedsSource {
        file,
        origin: p.display().to_string(),
    }))
}

fn run_cmd(a: RunArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    check_out_dir(&a.out, a.force)?;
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
    let mut config = match &a.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    if let Some(p) = a.physics {
        config.sim.physics = p;
    }
    let params = PlanParams {
        base_seed: a.seed,
        experiments: experiments.clone(),
        trials: a.trials,
        repeats: a.repeats,
    };
    let mut seeds_stl = load_seeds(&a.seeds)?;
    let mut seeds_nine = load_seeds(&a.seeds_nine)?;
    for (e, slot, scheme) in [
        (Experiment::Stl, &mut seeds_stl, AntigenScheme::Eight),
        (Experiment::Nine, &mut seeds_nine, AntigenScheme::Nine),
    ] {
        if experiments.contains(&e) && slot.is_none() {
            let t = Instant::now();
            eprintln!("evolving {e} seeds with the GA (world1, 5 x 10, --limits stl)…");
            *slot = Some(epuck_tools::ltl::evolve_stl_seeds(
                &config, a.seed, e, scheme, &a.out,
            )?);
            eprintln!("  done in {:.1} s", t.elapsed().as_secs_f64());
        }
    }
    let mut options = Vec::new();
    for (flag, v) in [
        ("--config", &a.config),
        ("--seeds", &a.seeds),
        ("--seeds-nine", &a.seeds_nine),
    ] {
        if let Some(p) = v {
            options.push(format!("{flag} {}", p.display()));
        }
    }
    if a.stop_at_collision_cap {
        options.push("--stop-at-collision-cap".into());
    }
    if let Some(p) = a.physics {
        options.push(format!("--physics {p}"));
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
        Cmd::Crosscheck {
            kinematic,
            rapier,
            how,
            out,
        } => {
            let kin = run::load_dataset(&kinematic)?;
            let rap = run::load_dataset(&rapier)?;
            let how = how.unwrap_or_else(|| {
                format!(
                    "experiments run … --physics kinematic --out {}\nexperiments run … --physics rapier --out {}",
                    kinematic.display(),
                    rapier.display()
                )
            });
            let text = epuck_tools::crosscheck::render(&kin, &rap, &how);
            epuck_tools::record::write_atomic(&out, text.as_bytes())?;
            println!("crosscheck={}", out.display());
            Ok(())
        }
    }
}
