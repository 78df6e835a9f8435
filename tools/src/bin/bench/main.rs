//! `bench`: performance figures, printed as `name=value` lines.
//!
//! `cargo run --release -p epuck-tools --bin bench -- <ais|sim|link|loop|all>`

mod ais;
mod link;
mod loop_;
mod sim;

use anyhow::bail;

const HELP: &str = "\
bench: performance figures, printed as key=value lines (run a release build)

usage: cargo run --release -p epuck-tools --bin bench -- [BENCHMARK...]

benchmarks:
  ais    one idiotypic network step and one AIS controller cycle (ais_step_ns, ...)
  sim    simulator real-time factor per core in world1 and world2 (sim_rtf_per_core, ...)
  link   codec cost and bytes per control cycle for every protocol (link_bytes_per_cycle, ...)
  loop   the daemon on the sim transport for 60 s of real time (loop_jitter_ms_p99, ...)
  all    ais, sim and link (the default; loop takes a minute, so it is left out)
";

fn main() -> anyhow::Result<()> {
    let which: Vec<String> = std::env::args().skip(1).collect();
    if which.iter().any(|a| a == "-h" || a == "--help") {
        print!("{HELP}");
        return Ok(());
    }
    let which: Vec<&str> = if which.is_empty() {
        vec!["all"]
    } else {
        which.iter().map(String::as_str).collect()
    };
    for w in which {
        match w {
            "ais" => ais::run()?,
            "sim" => sim::run()?,
            "link" => link::run()?,
            "loop" => loop_::run()?,
            "all" => {
                ais::run()?;
                sim::run()?;
                link::run()?;
            }
            other => bail!(
                "unknown benchmark {other:?}: expected ais, sim, link, loop or all (see --help)"
            ),
        }
    }
    Ok(())
}
