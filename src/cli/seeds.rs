//! `epuckd seeds show FILE`: what a seeds file hands the AIS — for each antigen the antibody
//! the first stage starts with, its initial P (eqs 3, 4 with `[ais.seeding]`), the runner-up's
//! P and what decided — plus the GA attempts recorded in the file (§6.4).
//!
//! ```text
//! epuckd seeds show config/seeds.json
//! epuckd seeds show seeds.json --config config/epuckd.toml
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use epuckd::config::Config;
use epuckd::seeds::SeedsFile;

/// Arguments of `epuckd seeds`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Print, per antigen, the antibody the AIS starts with and its P, and the GA attempts.
    Show {
        /// The seeds file.
        file: PathBuf,
        /// Configuration whose `[ais]` (ρ, φ, `[ais.seeding]`) derives P (default: built-in
        /// defaults, as `config/epuckd.toml`).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Seed of the random draws (full ties, untested antigens); a trial uses its own.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

/// Entry point.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let Command::Show { file, config, seed } = args.command;
    let cfg = match &config {
        Some(p) => Config::load(p).map_err(|e| anyhow::anyhow!("{e}"))?,
        None => Config::default(),
    };
    let seeds = SeedsFile::load(&file).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let table = seeds
        .starting_table(&cfg.ais.eq4(), &cfg.ais.seeding, &mut rng)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("seeds file {}", file.display()))?;
    println!(
        "seeds={} antigens={} limits={:?} rng_seed={} generations={} sets={}",
        file.display(),
        seeds.antigens.count(),
        seeds.limits,
        seeds.rng_seed,
        seeds.generations,
        seeds.sets.len()
    );
    for (i, s) in seeds.sets.iter().enumerate() {
        println!("set {i}: T={:.1} C={}", s.t, s.c);
    }
    for a in &seeds.attempts {
        println!(
            "attempt seed={} generations={} stop_reason={} T={:.1} C={:.1} met={}",
            a.seed, a.generations, a.stop_reason, a.t, a.c, a.met
        );
    }
    print!("{table}");
    Ok(ExitCode::SUCCESS)
}
