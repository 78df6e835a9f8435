//! `epuckd evolve`: long-term learning — run the GA of §4 in the simulator and write a seeds
//! file for the AIS.
//!
//! ```text
//! epuckd evolve --world world1 --populations 5 --size 10 --seed 42 --out seeds.json
//! epuckd evolve --world world2 --population 50 --out seeds-w2.json
//! epuckd evolve --world world1 --limits stl --out config/seeds.json     # §6.4 STL seeding
//! epuckd seeds show config/seeds.json          # what each antigen starts with, and its P
//! epuckd evolve ... --resume            # continue from the checkpoint after a kill
//! ```
//!
//! A checkpoint is written after every generation (`--checkpoint`, default
//! `<out>.checkpoint.json`); `--resume` continues from it and ends with the same seeds as an
//! uninterrupted run. The result does not depend on `--threads`.
//!
//! With the §6.4 rule (`--limits stl`) the GA is re-run with the next derived seed until its
//! final generation meets ᴸT < 500 and ᴸC < 25, up to `--attempts` runs (10); the seeds file
//! records every attempt, and if none meets the target no file is written and the command
//! fails, listing them. `--attempts N` with a Table 3 rule re-runs until a Table 3 criterion
//! other than `g > 30` is met.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::{Deserialize, Serialize};

use epuckd::antibody::LimitsKind;
use epuckd::antigen::AntigenScheme;
use epuckd::ga::checkpoint::Checkpoint;
use epuckd::ga::checkpoint::write_json_atomic;
use epuckd::ga::evaluation::{EvalConfig, EvalPath, LtlProblem};
use epuckd::ga::ltl::Robot;
use epuckd::ga::plot::write_convergence_png;
use epuckd::ga::seeding::{self, evolve_until_target};
use epuckd::ga::{Ga, GaError, GaKnobs, GaParams, GenerationRecord, StepOutcome, StoppingRule};
use epuckd::seeds::GaAttempt;

/// The §6.4 limit sets, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Limits {
    /// Table 2.
    Table2,
    /// §6.4: static turn S ≤ 100, reverse turn S 300–400, every other S ≤ 400.
    Stl,
}

/// Stopping criteria, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Rule {
    /// Table 3, World 1.
    World1,
    /// Table 3, World 2.
    World2,
    /// §6.4 simplified criterion.
    Stl,
}

/// Arguments of `epuckd evolve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// World: a built-in name (world1, world2) or a world TOML file.
    #[arg(long, default_value = "world1")]
    pub world: String,
    /// Number of autonomous populations that never interbreed.
    #[arg(long, default_value_t = 5, conflicts_with = "population")]
    pub populations: usize,
    /// Robots per population.
    #[arg(long, default_value_t = 10, conflicts_with = "population")]
    pub size: usize,
    /// One single population of this many robots (instead of --populations × --size).
    #[arg(long)]
    pub population: Option<usize>,
    /// Run seed: every random number of the GA and the simulator derives from it.
    #[arg(long, default_value_t = 42)]
    pub seed: u64,
    /// Output seeds file (written atomically).
    #[arg(long, default_value = "seeds.json")]
    pub out: PathBuf,
    /// Number of antigens: 8 (Table 1) or 9 (Table 11).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(8..=9))]
    pub antigens: u8,
    /// Attribute limits: Table 2, or the §6.4 reduced limits for STL seeding.
    #[arg(long, value_enum, default_value = "table2")]
    pub limits: Limits,
    /// Stopping criteria (default: stl with --limits stl, else Table 3 of the world:
    /// world2 for world2 or a file named world2.toml, world1 otherwise).
    #[arg(long, value_enum)]
    pub rule: Option<Rule>,
    /// TOML file with `[ga]` (GA knobs) and `[eval]` (perception, RL, sim, camera) sections.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Checkpoint file (default: `<out>.checkpoint.json`, removed once the seeds file is
    /// written; an explicit checkpoint file is kept).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Continue from the checkpoint instead of starting afresh.
    #[arg(long)]
    pub resume: bool,
    /// Convergence plot PNG (best / mean fitness, Z_U / Z_S per generation).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Worker threads for the evaluations (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// GA runs to try (each with the next derived seed) until one meets its target: the
    /// §6.4 target with the stl rule (default 10 attempts), a Table 3 criterion other than
    /// `g > 30` otherwise (default 1 attempt, whose seeds are written whatever it met).
    #[arg(long)]
    pub attempts: Option<u32>,
    /// Stop after this many generations whatever the criteria say (smoke tests).
    #[arg(long)]
    pub max_generations: Option<u32>,
    /// Run every evaluation through the wire protocol and the virtual robot over a loopback
    /// link in virtual time, instead of calling the simulator directly.
    #[arg(long)]
    pub through_link: bool,
    /// The simulator's physics backend (overrides `[eval.sim] physics`; docs/physics.md).
    #[arg(long, value_name = "kinematic|rapier")]
    pub physics: Option<epuck_sim::Physics>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Testing aid: exit (code 3) right after the checkpoint of this many generations, as if
    /// the process had been killed.
    #[arg(long, hide = true)]
    pub halt_after: Option<u32>,
}

/// The optional `--config` file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvolveConfig {
    /// GA knobs.
    pub ga: GaKnobs,
    /// Evaluation knobs.
    pub eval: EvalConfig,
}

fn load_config(path: Option<&Path>) -> anyhow::Result<EvolveConfig> {
    let Some(path) = path else {
        return Ok(EvolveConfig::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read config {}", path.display()))?;
    // Syntax, unknown keys, wrong types: `config FILE: line N: in [table]: key: …`, as the
    // daemon's config loader writes them.
    let cfg: EvolveConfig = epuckd::config::parse_toml(&text, &path.display().to_string())?;
    // Out-of-range knobs: one line naming the file and the key (`ga.x = …`, `eval.…`).
    if let Err(e) = cfg.ga.validate() {
        anyhow::bail!("config {}: {e}", path.display());
    }
    if let Err(e) = cfg.eval.validate() {
        anyhow::bail!("config {}: {e}", path.display());
    }
    Ok(cfg)
}

/// `world2` for `world2` and for `…/world2.toml`.
fn world_stem(world: &str) -> &str {
    Path::new(world)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(world)
}

fn default_checkpoint(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".checkpoint.json");
    PathBuf::from(s)
}

/// The progress line: elapsed time, the generation against its cap (the criteria usually stop
/// the run earlier, so the cap is not shown as a total), then the last generation's figures,
/// cut to the terminal's width (`{wide_msg}`).
fn progress(quiet: bool, cap: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(
        None,
        if quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    let template = format!("{{elapsed_precise}} gen {{pos}} ({cap}) {{wide_msg}}");
    let style =
        ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// One generation in a few words (most important first, so a narrow terminal keeps them).
fn describe(rec: &GenerationRecord) -> String {
    format!(
        "Lq={:.0} T={:.0} C={:.1} | best f={:.0} | Z_U={:.2} Z_S={:.2} | {} finished",
        rec.quality, rec.assessed.t, rec.assessed.c, rec.best.f, rec.z_u, rec.z_s, rec.finished
    )
}

/// Refuse worlds the GA cannot score: the LTL fitness (paper §4.2) is the time to a finish
/// line through doors; the STL worlds (world3, world4, pen) have a target instead.
fn check_ltl_world(name: &str, world: &epuck_sim::World) -> anyhow::Result<()> {
    if world.finish.is_none() {
        bail!(
            "--world {name}: no finish line, so every robot would fail its evaluation: the GA \
             (paper §4) evolves in an LTL course with a finish line (world1, world2, or a world \
             file with [finish]); {name} is for the AIS (`epuckd --transport sim --world {name}`) \
             and the experiments"
        );
    }
    Ok(())
}

/// Ctrl-C: say where the last checkpoint is and how to continue, then exit 130.
fn on_ctrl_c(bar: ProgressBar, checkpoint: PathBuf, done: std::sync::Arc<AtomicU32>) {
    std::thread::spawn(move || {
        let Ok(rt) = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .build()
        else {
            return;
        };
        if rt.block_on(tokio::signal::ctrl_c()).is_err() {
            return;
        }
        bar.abandon();
        let g = done.load(Ordering::SeqCst);
        if g == 0 {
            eprintln!("interrupted before the first generation finished: nothing to resume");
        } else {
            let mut cmd: Vec<String> = std::env::args().collect();
            if !cmd.iter().any(|a| a == "--resume") {
                cmd.push("--resume".into());
            }
            eprintln!(
                "interrupted: {g} generation(s) are saved in {}; continue with:\n  {}",
                checkpoint.display(),
                cmd.join(" ")
            );
        }
        std::process::exit(130);
    });
}

/// Entry point.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let cfg_file = load_config(args.config.as_deref())?;
    let (populations, size) = match args.population {
        Some(n) => (1, n),
        None => (args.populations, args.size),
    };
    let scheme = AntigenScheme::from_count(usize::from(args.antigens))
        .with_context(|| format!("--antigens {} must be 8 or 9", args.antigens))?;
    let limits = match args.limits {
        Limits::Table2 => LimitsKind::Table2,
        Limits::Stl => LimitsKind::Stl,
    };
    let rule = match args.rule {
        Some(Rule::World1) => StoppingRule::World1,
        Some(Rule::World2) => StoppingRule::World2,
        Some(Rule::Stl) => StoppingRule::Stl,
        None if limits == LimitsKind::Stl => StoppingRule::Stl,
        None if world_stem(&args.world) == "world2" => StoppingRule::World2,
        None => StoppingRule::World1,
    };
    let world = epuck_sim::World::load(&args.world)
        .map_err(|e| anyhow::anyhow!("--world {}: {e}", args.world))?;
    check_ltl_world(&args.world, &world)?;
    let deviations = epuckd::paper::deviations_in(&cfg_file, epuckd::paper::Scope::Evolve);
    if let Some(line) = epuckd::paper::log_line(&deviations)
        && !args.quiet
    {
        eprintln!("{line}");
    }
    let mut eval = cfg_file.eval.clone();
    eval.ltl.perception.antigens = scheme;
    if let Some(p) = args.physics {
        eval.sim.physics = p;
    }
    let knobs = cfg_file.ga.clone();
    let knobs_runs = knobs.runs;
    let params = GaParams {
        populations,
        size,
        seed: args.seed,
        rule,
        knobs: knobs.clone(),
        max_generations: args.max_generations,
    };
    let path = if args.through_link {
        EvalPath::ThroughLink
    } else {
        EvalPath::Direct
    };
    let problem = LtlProblem::new(&args.world, world, eval, limits, knobs).with_path(path);
    let cp_path = args
        .checkpoint
        .clone()
        .unwrap_or_else(|| default_checkpoint(&args.out));
    let attempts_path = {
        let mut s = cp_path.as_os_str().to_owned();
        s.push(".attempts.json");
        PathBuf::from(s)
    };
    let require = rule == StoppingRule::Stl || args.attempts.is_some();
    let max_attempts = args
        .attempts
        .unwrap_or(if rule == StoppingRule::Stl { 10 } else { 1 });
    if max_attempts == 0 {
        bail!("--attempts 0: need at least one GA run");
    }
    // Attempts already made by an interrupted session.
    let done: Vec<GaAttempt> = if args.resume && attempts_path.exists() {
        let text = std::fs::read_to_string(&attempts_path)
            .with_context(|| format!("cannot read {}", attempts_path.display()))?;
        serde_json::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}: {e}", attempts_path.display()))?
    } else {
        Vec::new()
    };

    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = args.threads {
            if n == 0 {
                bail!("--threads 0: need at least one thread");
            }
            b = b.num_threads(n);
        }
        b.build().context("cannot start the worker threads")?
    };
    let cap = match args.max_generations {
        Some(n) => format!("stops by {n}"),
        None => "cap g>30".to_string(),
    };
    let saved_gen = std::sync::Arc::new(AtomicU32::new(0));
    on_ctrl_c(ProgressBar::hidden(), cp_path.clone(), saved_gen.clone());
    let mut halted = false;
    let mut resume = args.resume;
    let run_one = |k: u32, seed: u64| -> Result<_, GaError> {
        let ga = Ga::new(
            &problem,
            GaParams {
                seed,
                ..params.clone()
            },
        )?;
        let fresh_after_kill = k > 0 && !cp_path.exists();
        let mut state: Checkpoint<Robot> = if resume && !fresh_after_kill {
            let cp = Checkpoint::<Robot>::load(&cp_path)?;
            ga.check_resumable(&cp).map_err(|e| GaError::Checkpoint {
                path: cp_path.display().to_string(),
                why: format!("--resume: {e}"),
            })?;
            cp
        } else {
            ga.start()
        };
        let bar = progress(args.quiet, &cap);
        bar.set_position(u64::from(state.generation));
        saved_gen.store(state.generation, Ordering::SeqCst);
        bar.set_message(format!(
            "{} {}×{} seed {}{}{}",
            args.world,
            populations,
            size,
            seed,
            if k > 0 {
                format!(" (attempt {})", k + 1)
            } else {
                String::new()
            },
            if resume { " (resumed)" } else { "" }
        ));
        resume = false;
        loop {
            match pool.install(|| ga.step(&state))? {
                StepOutcome::Continue(rec, next) => {
                    next.save(&cp_path)?;
                    saved_gen.store(next.generation, Ordering::SeqCst);
                    bar.set_position(u64::from(next.generation));
                    bar.set_message(describe(&rec));
                    state = next;
                    if args.halt_after.is_some_and(|h| state.generation >= h) {
                        bar.abandon();
                        halted = true;
                        return Err(GaError::Checkpoint {
                            path: cp_path.display().to_string(),
                            why: "halted (--halt-after)".into(),
                        });
                    }
                }
                StepOutcome::Finished(result) => {
                    bar.finish_and_clear();
                    return Ok(result);
                }
            }
        }
    };
    // After a missed attempt: record it, and drop its checkpoint so that a resume after a
    // kill starts the next attempt afresh.
    let save_attempts = |a: &[GaAttempt]| {
        write_json_atomic(&attempts_path, &a)?;
        if cp_path.exists() {
            std::fs::remove_file(&cp_path).map_err(|e| GaError::Checkpoint {
                path: cp_path.display().to_string(),
                why: format!("cannot remove after a missed attempt: {e}"),
            })?;
        }
        Ok(())
    };
    let evolved = if require {
        evolve_until_target(args.seed, max_attempts, done, run_one, save_attempts)
    } else {
        // One run whose seeds are written whatever it met.
        let mut run_one = run_one;
        run_one(0, args.seed).map(|result| seeding::Evolved {
            attempts: vec![seeding::attempt_of(&result)],
            result,
        })
    };
    let evolved = match evolved {
        Ok(e) => e,
        Err(_) if halted => return Ok(ExitCode::from(3)),
        Err(e) => {
            // Nothing left to resume: every attempt ran.
            if matches!(e, GaError::TargetNotMet { .. }) && attempts_path.exists() {
                let _ = std::fs::remove_file(&attempts_path);
            }
            return Err(anyhow::anyhow!("{e}"));
        }
    };
    let result = &evolved.result;
    let seeds = seeding::seeds_file(result, &problem, evolved.attempts.clone());
    seeds.save(&args.out).map_err(|e| anyhow::anyhow!("{e}"))?;
    if attempts_path.exists() {
        std::fs::remove_file(&attempts_path)
            .with_context(|| format!("cannot remove {}", attempts_path.display()))?;
    }
    if args.checkpoint.is_none() && cp_path.exists() {
        std::fs::remove_file(&cp_path)
            .with_context(|| format!("cannot remove checkpoint {}", cp_path.display()))?;
    }
    if let Some(plot) = &args.plot {
        let title = format!(
            "GA convergence: {}, {} populations × {}, seed {}, {} limits",
            args.world,
            populations,
            size,
            args.seed,
            match limits {
                LimitsKind::Table2 => "Table 2",
                LimitsKind::Stl => "STL",
            }
        );
        write_convergence_png(plot, &result.history, &title).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let last = result.history.last();
    let wall = started.elapsed().as_secs_f64();
    println!("world={}", args.world);
    println!(
        "populations={populations} size={size} seed={} attempts={}",
        result.params.seed,
        evolved.attempts.len()
    );
    for a in &evolved.attempts {
        println!(
            "attempt seed={} generations={} stop_reason={} T={:.1} C={:.1} met={}",
            a.seed, a.generations, a.stop_reason, a.t, a.c, a.met
        );
    }
    println!("generations={}", result.generations);
    println!("stop_reason={}", seeding::stop_reason_name(result.reason));
    if let Some(r) = last {
        println!(
            "T={:.1} C={:.1} f={:.1} Lq={:.1} Z_U={:.3} Z_S={:.3}",
            r.assessed.t, r.assessed.c, r.assessed.f, r.quality, r.z_u, r.z_s
        );
    }
    let sim_s: f64 = result.history.iter().map(|r| r.sim_s).sum();
    let evaluations =
        u64::from(result.generations) * (populations * size) as u64 * u64::from(knobs_runs);
    println!("evaluations={evaluations} sim_s={sim_s:.0}");
    println!("wall_s={wall:.2}");
    println!("rtf={:.0}", sim_s / wall.max(1e-9));
    println!("seeds={}", args.out.display());
    // What the AIS starts with (default [ais]; `epuckd seeds show` takes --config).
    let ais = epuckd::config::Config::default().ais;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let table = seeds
        .starting_table(&ais.eq4(), &ais.seeding, &mut rng)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    print!("{table}");
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use epuckd::paper::{Scope, deviations_in};

    /// `config/paper-literal-evolve.toml` loads and leaves no knob of the list away from
    /// the paper; the defaults deviate in the LTL obstacle scale only.
    #[test]
    fn paper_literal_evolve_file_is_literal() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-literal-evolve.toml");
        let cfg = load_config(Some(&p)).unwrap();
        assert_eq!(deviations_in(&cfg, Scope::Evolve), vec![]);
        let d: Vec<&str> = deviations_in(&EvolveConfig::default(), Scope::Evolve)
            .iter()
            .map(|d| d.knob.key)
            .collect();
        assert_eq!(d, ["eval.ltl.rl.ltl.obstacle_scale"]);
    }
}
