//! `experiments`: reproduce the paper's §6 (Tables 6–10, H1–H4) in the simulator.
//!
//! ```text
//! experiments run [--only ltl|stl|nine]... [--trials N] [--repeats N] [--seed N]
//!                 [--seed-files K] [--attempts N] [--shard K/N] [--seeds FILE]...
//!                 [--seeds-nine FILE]... [--camera-range M] [--threads N] --out DIR
//! experiments merge DIR... --out DIR
//! experiments report DIR
//! experiments crosscheck KINEMATIC_DIR RAPIER_DIR --out FILE
//! experiments calibrate --seeds FILE... [--grid b_k3,k1_k2] [--b ..] [--k3 ..] [--k1 ..] [--k2 ..]
//!                       [--trials N] [--seed N] [--config FILE] --out DIR
//! experiments trace --system SIE --world world3 --trial N [--set R1] [--seed N] [--file K]
//!                   [--seeds FILE] [--config FILE] --out FILE.csv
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
    /// Map the idiotypic constants (b × k3, k1 × k2) against SIE's difference rate, ˢT, ˢq
    /// and failures: calibrate.csv and heat maps in --out.
    Calibrate(CalibrateArgs),
    /// Write the per-step record of one STL trial of the sweep as CSV.
    Trace(TraceArgs),
}

fn parse_list(s: &[f64], name: &str) -> anyhow::Result<()> {
    if s.iter().any(|v| !v.is_finite()) {
        anyhow::bail!("--{name}: every value must be a finite number");
    }
    Ok(())
}

#[derive(Parser)]
struct CalibrateArgs {
    /// Seeds file(s) (8 antigens) of the SIE trials; repeat for several (the K-th runs the
    /// sweep's SIE trials on its K-th seeds file).
    #[arg(long, required = true)]
    seeds: Vec<PathBuf>,
    /// Grids to run: b_k3, k1_k2 (default both).
    #[arg(long, value_delimiter = ',')]
    grid: Vec<String>,
    /// Values of b (rows of b_k3).
    #[arg(long, value_delimiter = ',')]
    b: Vec<f64>,
    /// Values of k3 (columns of b_k3).
    #[arg(long, value_delimiter = ',')]
    k3: Vec<f64>,
    /// Values of k1 (rows of k1_k2).
    #[arg(long, value_delimiter = ',')]
    k1: Vec<f64>,
    /// Values of k2 (columns of k1_k2).
    #[arg(long, value_delimiter = ',')]
    k2: Vec<f64>,
    /// SIE trials per world and cell (three worlds: world3, world4, pen).
    #[arg(long, default_value_t = 10)]
    trials: u32,
    /// Base seed (the same trial identities as `run --seed`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Learning-core configuration (TOML) every cell starts from; default: built-in.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Output directory (calibrate.csv, calibrate_*.png).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Parser)]
struct TraceArgs {
    /// System: SIE, SRL, UIE, URL, HDC.
    #[arg(long)]
    system: String,
    /// Behaviour set of the unseeded systems: R1 or R2 (default R1 for UIE/URL, - otherwise).
    #[arg(long)]
    set: Option<String>,
    /// Experiment: stl (8 antigens) or nine.
    #[arg(long, default_value = "stl")]
    experiment: String,
    /// World: world3, world4, pen.
    #[arg(long)]
    world: String,
    /// Trial index (0-based, the `trial` column of stl.csv).
    #[arg(long, default_value_t = 0)]
    trial: u32,
    /// Base seed of the sweep (`run --seed`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Which of the sweep's seeds files SIE/SRL used (`stl.csv`'s `file` column, 1-based).
    #[arg(long, default_value_t = 1)]
    file: u8,
    /// Seeds file for SIE/SRL (that seeds file of the sweep's output directory).
    #[arg(long)]
    seeds: Option<PathBuf>,
    /// Learning-core configuration (TOML); default: built-in.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output CSV.
    #[arg(long)]
    out: PathBuf,
}

fn load_config(p: &Option<PathBuf>) -> anyhow::Result<Config> {
    Ok(match p {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    })
}

fn calibrate_cmd(a: CalibrateArgs) -> anyhow::Result<()> {
    use epuck_tools::calibrate::{self, CalibrateParams, Grid, GridKind};
    let start = Instant::now();
    if let Some(n) = a.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot set up the thread pool")?;
    }
    for (v, n) in [(&a.b, "b"), (&a.k3, "k3"), (&a.k1, "k1"), (&a.k2, "k2")] {
        parse_list(v, n)?;
    }
    let config = load_config(&a.config)?;
    let seeds = a
        .seeds
        .iter()
        .map(|p| SeedsFile::load(p).map_err(anyhow::Error::from))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let kinds: Vec<GridKind> = if a.grid.is_empty() {
        vec![GridKind::BK3, GridKind::K1K2]
    } else {
        a.grid
            .iter()
            .map(|g| g.parse().map_err(anyhow::Error::msg))
            .collect::<anyhow::Result<_>>()?
    };
    let defaults = calibrate::default_grids();
    let pick = |v: &[f64], d: &[f64]| if v.is_empty() { d.to_vec() } else { v.to_vec() };
    let grids: Vec<Grid> = kinds
        .iter()
        .map(|&kind| {
            let d = defaults.iter().find(|g| g.kind == kind).cloned();
            let (dr, dc) = d.map_or((vec![], vec![]), |g| (g.rows, g.cols));
            let (rows, cols) = match kind {
                GridKind::BK3 => (pick(&a.b, &dr), pick(&a.k3, &dc)),
                GridKind::K1K2 => (pick(&a.k1, &dr), pick(&a.k2, &dc)),
            };
            Grid { kind, rows, cols }
        })
        .collect();
    let p = CalibrateParams {
        grids,
        config: config.clone(),
        seeds,
        trials_per_world: a.trials,
        worlds: epuck_tools::plan::STL_WORLDS.to_vec(),
        base_seed: a.seed,
        settings: TrialSettings::default(),
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let rows = calibrate::run(&p, !a.quiet)?;
    calibrate::write_csv(&rows, &a.out)?;
    let chosen = calibrate::chosen_of(&config);
    let maps = calibrate::write_maps(&rows, &chosen, &a.out)?;
    let cells = rows
        .iter()
        .filter(|r| r.world == "all" && r.file == "all")
        .count();
    for r in rows.iter().filter(|r| r.world == "all" && r.file == "all") {
        println!(
            "grid={} row={} col={} n={} rate_pooled={:.4} rate_run={:.4} mean_T={:.0} mean_q={:.0} failures={}",
            r.grid.name(),
            r.row,
            r.col,
            r.n,
            r.pooled_rate,
            r.run_rate,
            r.t_s,
            r.q,
            r.failures
        );
    }
    println!("cells={cells}");
    println!(
        "trials={}",
        rows.iter()
            .filter(|r| r.world == "all" && r.file == "all")
            .map(|r| r.n)
            .sum::<usize>()
    );
    println!("threads={}", rayon::current_num_threads());
    println!("wall_time_s={:.1}", start.elapsed().as_secs_f64());
    println!("csv={}", a.out.join(calibrate::CSV).display());
    println!("maps={}", maps.join(","));
    Ok(())
}

fn trace_cmd(a: TraceArgs) -> anyhow::Result<()> {
    use epuck_tools::plan::{SetId, SystemId};
    use epuck_tools::trace::{TraceParams, to_csv, trace};
    let system: SystemId = a.system.parse().map_err(anyhow::Error::msg)?;
    let set: SetId = match &a.set {
        Some(s) => s.parse().map_err(anyhow::Error::msg)?,
        None if system.unseeded() => SetId::R1,
        None => SetId::None,
    };
    let experiment: Experiment = a.experiment.parse().map_err(anyhow::Error::msg)?;
    let world = epuck_tools::plan::STL_WORLDS
        .iter()
        .find(|w| **w == a.world)
        .copied()
        .with_context(|| format!("--world {}: expected world3, world4 or pen", a.world))?;
    let config = load_config(&a.config)?;
    let seeds = match &a.seeds {
        Some(p) => Some(SeedsFile::load(p)?),
        None => None,
    };
    let p = TraceParams {
        experiment,
        system,
        set,
        world,
        trial: a.trial,
        base_seed: a.seed,
        file: a
            .file
            .checked_sub(1)
            .with_context(|| format!("--file {}: expected 1, 2, …", a.file))?,
    };
    let (r, points) = trace(&p, &config, seeds.as_ref(), &TrialSettings::default())?;
    let sets = points
        .iter()
        .map(|p| p.record.paratope.len())
        .max()
        .unwrap_or(0);
    epuckd::atomic::write(&a.out, to_csv(&points, sets).as_bytes())
        .with_context(|| format!("{}: writing", a.out.display()))?;
    let diffs = points
        .iter()
        .filter(|p| p.record.idiotypic_difference)
        .count();
    let pens = points.iter().filter(|p| p.record.penalised).count();
    println!(
        "system={} set={} world={} trial={} end={} t_s={:.1} collisions={} steps={} differences={diffs} penalties={pens} out={}",
        system.label(),
        set.label(),
        world,
        a.trial,
        r.end.name(),
        r.t_s,
        r.collisions,
        points.len(),
        a.out.display()
    );
    Ok(())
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
    /// The simulator's physics backend for every trial and GA run (overrides the config's
    /// `[sim] physics`; docs/physics.md).
    #[arg(long, value_name = "kinematic|rapier")]
    physics: Option<epuck_sim::Physics>,
    /// Camera range of the simulated e-puck in metres (default: the simulator's, which sees
    /// the target from anywhere in the arena).
    #[arg(long)]
    camera_range: Option<f64>,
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
    if let Some(p) = a.physics {
        options.push(format!("--physics {p}"));
    }
    if let Some(r) = a.camera_range {
        if !(r.is_finite() && r > 0.0) {
            anyhow::bail!("--camera-range {r}: expected a positive number of metres");
        }
        options.push(format!("--camera-range {r}"));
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
        camera_range_m: a.camera_range,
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
        Cmd::Calibrate(a) => calibrate_cmd(a),
        Cmd::Trace(a) => trace_cmd(a),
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
