//! The `epuckd` command: the daemon (default), the virtual robot, the GA and the simulator
//! tools. Each subcommand's arguments and entry point live in `src/cli/<name>.rs`.

mod cli;

use clap::{Parser, Subcommand};

/// The version and the git revision it was built from (see build.rs).
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("EPUCKD_GIT_REV"), ")");

/// epuckd — two-timescale (GA + idiotypic AIS) learning on e-puck robots.
#[derive(Debug, Parser)]
#[command(version = VERSION, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: cli::run::Args,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check a robot before the AIS drives it: banner, IR, ambient, camera, latency, steps.
    Check(cli::check::Args),
    /// Serve a simulated e-puck over a pseudo-terminal or TCP, speaking the real protocols.
    VirtualRobot(cli::virtual_robot::Args),
    /// Long-term learning: run the GA in the simulator and write a seeds file.
    Evolve(cli::evolve::Args),
    /// Simulator tools (render a world to PNG, ...).
    Sim(cli::sim::Args),
    /// Seeds-file tools: `seeds show FILE` (the antibody each antigen starts with, its P).
    Seeds(cli::seeds::Args),
}

fn main() -> std::process::ExitCode {
    let parsed = Cli::parse();
    let result = match parsed.command {
        None => cli::run::main(parsed.run),
        Some(Command::Check(a)) => cli::check::main(a),
        Some(Command::VirtualRobot(a)) => cli::virtual_robot::main(a),
        Some(Command::Evolve(a)) => cli::evolve::main(a),
        Some(Command::Sim(a)) => cli::sim::main(a),
        Some(Command::Seeds(a)) => cli::seeds::main(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // One line naming the problem (file, field, offset) — the chain joined by ": ".
            eprintln!("epuckd: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
