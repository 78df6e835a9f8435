//! `bench`: performance figures, printed as `name=value` lines.
//!
//! `cargo run --release -p epuck-tools --bin bench -- <ais|sim|link|loop|all>`

mod ais;
mod link;
mod loop_;
mod sim;

use anyhow::bail;

fn main() -> anyhow::Result<()> {
    let which: Vec<String> = std::env::args().skip(1).collect();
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
            other => bail!("unknown benchmark {other:?}: expected ais, sim, link, loop or all"),
        }
    }
    Ok(())
}
