//! `epuckd sim render`: draw a world with a run of the built-in wander / avoid / go-to-blue
//! controller (trajectory, start, target, collision points) to a PNG file.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use epuck_sim::controller::{WanderAvoid, drive};
use epuck_sim::render::{RenderOptions, encode_png, render_figure};
use epuck_sim::{Sim, World};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Simulator tools.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Render a world and a run of the built-in controller to PNG.
    Render(RenderArgs),
}

/// `epuckd sim render` arguments.
#[derive(Debug, clap::Args)]
struct RenderArgs {
    /// A built-in world (world1, world2, world3, world4, pen) or a world .toml file.
    #[arg(long)]
    world: String,
    /// Output PNG file.
    #[arg(long)]
    out: PathBuf,
    /// Seed of the simulator (placement, wanderers, IR noise) and the controller.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated seconds to drive (stops early at the finish line or target); 0 = none.
    #[arg(long, default_value_t = 300.0)]
    seconds: f64,
    /// Run index (worlds with random placement re-place per run).
    #[arg(long, default_value_t = 0)]
    run: u32,
    /// Pixels per metre.
    #[arg(long, default_value_t = 300.0)]
    px_per_m: f64,
    /// The physics backend (docs/physics.md).
    #[arg(long, default_value = "kinematic", value_name = "kinematic|rapier")]
    physics: epuck_sim::Physics,
}

/// Entry point.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    match args.command {
        Command::Render(a) => render_cmd(a),
    }
}

fn render_cmd(a: RenderArgs) -> anyhow::Result<ExitCode> {
    if !(a.seconds.is_finite() && (0.0..=1e6).contains(&a.seconds)) {
        anyhow::bail!("--seconds {}: expected 0..=1000000", a.seconds);
    }
    if !(a.px_per_m.is_finite() && (10.0..=2000.0).contains(&a.px_per_m)) {
        anyhow::bail!("--px-per-m {}: expected 10..=2000", a.px_per_m);
    }
    let world = World::load(&a.world)?;
    let cfg = epuck_sim::SimConfig {
        physics: a.physics,
        ..epuck_sim::SimConfig::default()
    };
    let mut sim = Sim::with_config(&world, a.seed, cfg);
    sim.reset_run(a.run);
    let mut ctrl = WanderAvoid::new(500);
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed ^ 0x5eed);
    let (end, _) = drive(
        &mut sim,
        &mut ctrl,
        &mut rng,
        Duration::from_secs_f64(a.seconds),
    );
    let st = sim.supervisor();
    let title = format!(
        "{}: wander / avoid / go-to-blue, seed {}, run {}, {:.0} s simulated",
        world.name,
        a.seed,
        a.run,
        st.sim_time.as_secs_f64()
    );
    let img = render_figure(
        &sim,
        &RenderOptions {
            px_per_m: a.px_per_m,
            ..RenderOptions::default()
        },
        &title,
    )
    .context("drawing the figure")?;
    let png = encode_png(&img).context("encoding the PNG")?;
    epuckd::atomic::write(&a.out, &png).with_context(|| format!("{}: writing", a.out.display()))?;
    println!(
        "world={} physics={} run={} end={end:?} sim_time_s={:.1} doors_passed={}/{} collisions_ir={} contacts={} out={}",
        world.name,
        a.physics,
        a.run,
        st.sim_time.as_secs_f64(),
        st.doors_passed,
        st.doors_total,
        st.collisions_ir,
        st.contacts,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
