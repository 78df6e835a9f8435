//! `epuckd sim render`: draw a world and a run to a PNG file.
//!
//! Without `--system` the run is the simulator's built-in wander / avoid / go-to-blue
//! controller. With `--system sie|srl|uie|url|hdc` it is one STL trial of that controller —
//! the same [`AnyController`] state machine and the same trial loop
//! ([`epuckd::trial::trace_stl_trial`]) as the daemon and the experiments — with the trajectory
//! coloured by acting set (AIS) or by antigen (`--colour`), IR collisions and contacts, where
//! the target was first seen, and a legend.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use epuck_plot::plotters::prelude::*;
use epuck_plot::{MapLegend, Mark};
use epuck_sim::controller::{WanderAvoid, drive};
use epuck_sim::render::{RenderOptions, encode_png, render, render_figure, render_figure_with};
use epuck_sim::{Sim, World};
use epuckd::antigen::{AntigenKind, Side};
use epuckd::config::Config;
use epuckd::controller::{AnyController, ControllerKind};
use epuckd::seeds::SeedsFile;
use epuckd::trial::{TracePoint, TrialSettings, trace_stl_trial};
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
    /// Render a world and a run (built-in controller, or --system) to PNG.
    Render(RenderArgs),
}

/// How the trajectory is coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Colour {
    /// By the acting set β (AIS systems; the HDC falls back to antigen).
    Set,
    /// By the antigen presented.
    Antigen,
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
    /// Default 300, or the §6.4 cap of 4000 with --system.
    #[arg(long)]
    seconds: Option<f64>,
    /// Run index (worlds with random placement re-place per run).
    #[arg(long, default_value_t = 0)]
    run: u32,
    /// Pixels per metre.
    #[arg(long, default_value_t = 300.0)]
    px_per_m: f64,
    /// The physics backend (docs/physics.md).
    #[arg(long, default_value = "kinematic", value_name = "kinematic|rapier")]
    physics: epuck_sim::Physics,
    /// Run this STL controller instead of the built-in one: sie, srl, uie, url, hdc.
    #[arg(long)]
    system: Option<ControllerKind>,
    /// Seeds file for sie / srl.
    #[arg(long)]
    seeds: Option<PathBuf>,
    /// Learning-core configuration (TOML); default: built-in.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Layout seed of the world (default --seed); `experiments trace` prints a trial's.
    #[arg(long)]
    layout_seed: Option<u64>,
    /// Seed of the controller's RNG (default --seed); `experiments trace` prints a trial's.
    #[arg(long)]
    controller_seed: Option<u64>,
    /// Colour the trajectory by acting set or by antigen.
    #[arg(long, value_enum, default_value_t = Colour::Set)]
    colour: Colour,
}

/// Entry point.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    match args.command {
        Command::Render(a) => render_cmd(a),
    }
}

fn check_seconds(s: f64) -> anyhow::Result<f64> {
    if !(s.is_finite() && (0.0..=1e6).contains(&s)) {
        anyhow::bail!("--seconds {s}: expected 0..=1000000");
    }
    Ok(s)
}

fn render_cmd(a: RenderArgs) -> anyhow::Result<ExitCode> {
    if !(a.px_per_m.is_finite() && (10.0..=2000.0).contains(&a.px_per_m)) {
        anyhow::bail!("--px-per-m {}: expected 10..=2000", a.px_per_m);
    }
    if let Some(kind) = a.system {
        return render_system(&a, kind);
    }
    let seconds = check_seconds(a.seconds.unwrap_or(300.0))?;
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
        Duration::from_secs_f64(seconds),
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

/// Colours of the five sets (and more, cycling).
const SET_COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn antigen_style(kind: Option<AntigenKind>) -> (RGBColor, &'static str) {
    match kind {
        Some(AntigenKind::TargetUnseen) => (RGBColor(150, 150, 150), "0 target unseen"),
        Some(AntigenKind::TargetSeen) => (RGBColor(0, 90, 255), "1 target seen"),
        Some(AntigenKind::Near(Side::Right)) => (RGBColor(255, 170, 0), "near right"),
        Some(AntigenKind::Near(Side::Rear)) => (RGBColor(200, 200, 0), "near rear"),
        Some(AntigenKind::Near(Side::Left)) => (RGBColor(255, 110, 0), "near left"),
        Some(AntigenKind::NearLeftRight) => (RGBColor(160, 100, 0), "near left and right"),
        Some(AntigenKind::Collision(Side::Right)) => (RGBColor(230, 0, 0), "collision right"),
        Some(AntigenKind::Collision(Side::Rear)) => (RGBColor(150, 0, 60), "collision rear"),
        Some(AntigenKind::Collision(Side::Left)) => (RGBColor(180, 0, 0), "collision left"),
        None => (RGBColor(0, 0, 0), "?"),
    }
}

fn render_system(a: &RenderArgs, kind: ControllerKind) -> anyhow::Result<ExitCode> {
    let seconds = check_seconds(a.seconds.unwrap_or(4000.0))?;
    let cfg = match &a.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    let seeds = match &a.seeds {
        Some(p) => Some(SeedsFile::load(p)?),
        None if kind.needs_seeds() => {
            anyhow::bail!("--system {kind} needs --seeds FILE (an LTL seeds file)")
        }
        None => None,
    };
    let mut cfg = cfg;
    if let Some(s) = &seeds {
        cfg.perception.antigens = s.antigens;
    }
    let world = World::load(&a.world)?;
    let mut sim = Sim::with_config(
        &world,
        a.layout_seed.unwrap_or(a.seed),
        epuck_sim::SimConfig {
            physics: a.physics,
            ..epuck_sim::SimConfig::default()
        },
    );
    if a.run > 0 {
        sim.reset_run(a.run);
    }
    let mut ctl = AnyController::new(
        &cfg,
        kind,
        seeds.as_ref(),
        a.controller_seed.unwrap_or(a.seed),
    )
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut settings = TrialSettings::default();
    settings.limits.max_time = Duration::from_secs_f64(seconds);
    let (r, points) = trace_stl_trial(&mut ctl, &mut sim, &settings);
    let opts = RenderOptions {
        px_per_m: a.px_per_m,
        ..RenderOptions::default()
    };
    let img = render(&sim, &opts);
    let by_set = a.colour == Colour::Set && kind != ControllerKind::Hdc;
    let sets = ctl.ais().map_or(0, |c| c.network().sets());
    let diff = ctl.run_difference_rate().rate().unwrap_or(0.0);
    let title = format!(
        "{} in {}: {} after {:.0} s, {} collisions, α≠β {:.1} %",
        kind.name().to_uppercase(),
        world.name,
        r.end.name(),
        r.t_s,
        r.collisions,
        100.0 * diff
    );
    let img = overlay(
        &img,
        &sim,
        &opts,
        &points,
        cfg.perception.antigens,
        by_set,
        sets,
        &title,
    )?;
    let png = encode_png(&img).context("encoding the PNG")?;
    epuckd::atomic::write(&a.out, &png).with_context(|| format!("{}: writing", a.out.display()))?;
    let first_seen = points.iter().find(|p| p.record.antigen == 1).map(|p| p.t_s);
    println!(
        "system={} world={} end={} t_s={:.1} collisions={} contacts={} steps={} difference_rate={:.4} first_seen_s={} out={}",
        kind,
        world.name,
        r.end.name(),
        r.t_s,
        r.collisions,
        r.contacts,
        points.len(),
        diff,
        first_seen.map_or_else(|| "-".into(), |t| format!("{t:.1}")),
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Draw the coloured trajectory and the first sighting of the target over the simulator's
/// picture (same world → pixel mapping as `epuck_sim::render`), then frame it like every
/// world render (axes in metres, scale bar, legend: `render_figure_with`).
#[allow(clippy::too_many_arguments)]
fn overlay(
    raster: &image::RgbImage,
    sim: &Sim,
    opts: &RenderOptions,
    points: &[TracePoint],
    scheme: epuckd::antigen::AntigenScheme,
    by_set: bool,
    sets: usize,
    title: &str,
) -> anyhow::Result<image::RgbImage> {
    epuck_plot::init();
    let mut img = raster.clone();
    let (w, h) = img.dimensions();
    let b = sim.world().bounds();
    let k = opts.px_per_m.max(10.0);
    let (ox, oy) = (b.min[0] - opts.margin, b.min[1] - opts.margin);
    let to_px = |x: f64, y: f64| -> (i32, i32) {
        (
            ((x - ox) * k).round() as i32,
            (f64::from(h) - (y - oy) * k).round() as i32,
        )
    };
    let err = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("drawing: {e}");
    let colour_of = |p: &TracePoint| -> RGBColor {
        if by_set {
            p.record
                .beta
                .map_or(RGBColor(0, 0, 0), |s| SET_COLOURS[s % SET_COLOURS.len()])
        } else {
            antigen_style(AntigenKind::from_code(p.record.antigen, scheme)).0
        }
    };
    let first_seen = RGBColor(0, 90, 255);
    {
        let root = BitMapBackend::with_buffer(img.as_mut(), (w, h)).into_drawing_area();
        for pair in points.windows(2) {
            let (a, c) = (&pair[0], &pair[1]);
            root.draw(&PathElement::new(
                vec![to_px(a.pose.x, a.pose.y), to_px(c.pose.x, c.pose.y)],
                colour_of(a).stroke_width(3),
            ))
            .map_err(err)?;
        }
        if let Some(p) = points.iter().find(|p| p.record.antigen == 1) {
            let c = to_px(p.pose.x, p.pose.y);
            root.draw(&Circle::new(c, 9, BLACK.stroke_width(2)))
                .map_err(err)?;
            root.draw(&Circle::new(c, 5, first_seen.filled()))
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    let line = |colour: RGBColor, label: String| MapLegend {
        label,
        colour,
        mark: Mark::Line,
    };
    let mut legend: Vec<MapLegend> = if by_set {
        (0..sets)
            .map(|s| {
                line(
                    SET_COLOURS[s % SET_COLOURS.len()],
                    format!("set {s} acts (β)"),
                )
            })
            .collect()
    } else {
        (0..scheme.count() as u8)
            .map(|code| {
                let (c, l) = antigen_style(AntigenKind::from_code(code, scheme));
                line(c, format!("antigen {l}"))
            })
            .collect()
    };
    legend.push(MapLegend {
        label: "target first seen".into(),
        colour: first_seen,
        mark: Mark::Disc,
    });
    render_figure_with(sim, opts, &img, title, &legend).context("framing the picture")
}
