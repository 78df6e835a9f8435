//! `experiments calibrate`: the map of the idiotypic constants the paper tuned but never
//! published (§6.4: b, k3, k1 and k2 "chosen in order to yield a mean idiotypic difference
//! rate of approximately 20 %").
//!
//! Two grids, each cell a batch of seeded-idiotypic (SIE) trials with every other knob as in
//! the given configuration:
//!
//! * `b × k3` — the clone dynamics of eq 7, `N ← b S₂ + N (1 − k3)`;
//! * `k1 × k2` — stimulation (eq 9) and suppression (eq 10), at the configuration's b, k3.
//!
//! Every cell meets the same trials (the reproduction's SIE trial identities on its first
//! seeds file, so the same layouts and controller seeds: common random numbers across cells). Per cell and world:
//! the difference rate pooled over steps (Σ differences / Σ steps) and as the mean of the
//! per-run rates, mean ˢT, ˢC, ˢq (capped as Table 8) and failures. Output: `calibrate.csv`,
//! heat maps `calibrate_<grid>_<metric>.png`; the report renders a section from the CSV.

use std::path::Path;

use anyhow::Context;
use epuck_sim::{Sim, World};
use epuckd::ais::System;
use epuckd::config::Config;
use epuckd::controller::AisController;
use epuckd::seeds::SeedsFile;
use epuckd::trial::{TrialSettings, run_stl_trial};
use rayon::prelude::*;

use crate::heatmap::HeatMap;
use crate::plan::{Experiment, SetId, SystemId, TrialSpec};
use crate::record::calibration::{grids_in, rate_pct};
use crate::record::{Caps, TrialEnd};

/// The rows, grids and file names of `calibrate.csv`, which live with the other records.
pub use crate::record::calibration::{
    CSV, CellRow, GridKind, HEADER, chosen_of, png_name, read, write_csv,
};

/// One grid to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Which constants.
    pub kind: GridKind,
    /// Row values (b or k1).
    pub rows: Vec<f64>,
    /// Column values (k3 or k2).
    pub cols: Vec<f64>,
}

/// What `experiments calibrate` runs.
#[derive(Debug, Clone)]
pub struct CalibrateParams {
    /// The grids.
    pub grids: Vec<Grid>,
    /// The configuration every cell starts from.
    pub config: Config,
    /// Seeds files of the SIE trials (file `k` runs the sweep's SIE trials on file `k`).
    pub seeds: Vec<SeedsFile>,
    /// Trials per world and cell.
    pub trials_per_world: u32,
    /// Worlds.
    pub worlds: Vec<&'static str>,
    /// Base seed (the reproduction's: the same trial identities as its SIE rows).
    pub base_seed: u64,
    /// Trial caps.
    pub settings: TrialSettings,
}

/// One SIE trial's result, as the calibration needs it.
#[derive(Debug, Clone, Copy)]
struct Run {
    world: usize,
    file: usize,
    cycles: u64,
    differences: f64,
    rate: f64,
    t_s: f64,
    collisions: u32,
    end: TrialEnd,
}

fn summarise(
    grid: GridKind,
    row: f64,
    col: f64,
    world: &str,
    file: &str,
    runs: &[&Run],
    caps: &Caps,
) -> CellRow {
    let n = runs.len();
    let nf = n.max(1) as f64;
    let steps: u64 = runs.iter().map(|r| r.cycles).sum();
    let diffs: f64 = runs.iter().map(|r| r.differences).sum();
    let t = |r: &Run| r.t_s.min(caps.max_time_s);
    let c = |r: &Run| r.collisions.min(caps.max_collisions);
    CellRow {
        grid,
        row,
        col,
        world: world.to_string(),
        file: file.to_string(),
        n,
        pooled_rate: if steps > 0 { diffs / steps as f64 } else { 0.0 },
        run_rate: runs.iter().map(|r| r.rate).sum::<f64>() / nf,
        t_s: runs.iter().map(|r| t(r)).sum::<f64>() / nf,
        collisions: runs.iter().map(|r| f64::from(c(r))).sum::<f64>() / nf,
        q: runs
            .iter()
            .map(|r| (t(r) + caps.rho * f64::from(c(r))) / 2.0)
            .sum::<f64>()
            / nf,
        failures: runs
            .iter()
            .filter(|r| {
                r.end != TrialEnd::Found
                    || r.t_s >= caps.max_time_s
                    || r.collisions >= caps.max_collisions
            })
            .count(),
    }
}

/// Run every grid; returns the rows (per cell: one per world and `all`), in grid, row, column
/// order. Trials run in parallel; the result does not depend on the thread count.
pub fn run(p: &CalibrateParams, progress: bool) -> anyhow::Result<Vec<CellRow>> {
    let worlds: Vec<World> = p
        .worlds
        .iter()
        .map(|w| World::builtin(w).with_context(|| format!("world {w}")))
        .collect::<anyhow::Result<_>>()?;
    let mut jobs = Vec::new();
    for (g, grid) in p.grids.iter().enumerate() {
        for (r, &rv) in grid.rows.iter().enumerate() {
            for (c, &cv) in grid.cols.iter().enumerate() {
                let cfg = grid.kind.apply(&p.config, rv, cv);
                cfg.ais
                    .validate()
                    .map_err(|e| anyhow::anyhow!("grid {}: {e}", grid.kind.name()))?;
                for f in 0..p.seeds.len() {
                    for w in 0..worlds.len() {
                        for t in 0..p.trials_per_world {
                            jobs.push((g, r, c, f, w, t));
                        }
                    }
                }
            }
        }
    }
    let pb = if progress {
        indicatif::ProgressBar::new(jobs.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let results: Vec<anyhow::Result<Run>> = jobs
        .par_iter()
        .map(|&(g, r, c, f, w, t)| {
            let grid = &p.grids[g];
            let cfg = grid.kind.apply(&p.config, grid.rows[r], grid.cols[c]);
            let spec = TrialSpec::Stl {
                experiment: Experiment::Stl,
                system: SystemId::Sie,
                set: SetId::None,
                world: p.worlds[w],
                trial: t,
                file: u8::try_from(f).unwrap_or(u8::MAX),
            };
            let mut ctl = AisController::for_system(
                &cfg,
                System::Sie,
                Some(&p.seeds[f]),
                spec.seed(p.base_seed),
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            let mut sim = Sim::new(&worlds[w], spec.layout_seed(p.base_seed));
            let res = run_stl_trial(&mut ctl, &mut sim, &p.settings);
            pb.inc(1);
            let d = ctl.run_difference_rate();
            Ok(Run {
                world: w,
                file: f,
                cycles: d.steps,
                differences: d.differences as f64,
                rate: d.rate().unwrap_or(0.0),
                t_s: res.t_s,
                collisions: res.collisions,
                end: res.end,
            })
        })
        .collect();
    pb.finish_and_clear();
    let results: Vec<Run> = results.into_iter().collect::<anyhow::Result<_>>()?;
    let caps = Caps::default();
    let mut rows = Vec::new();
    let mut k = 0;
    for grid in &p.grids {
        for &rv in &grid.rows {
            for &cv in &grid.cols {
                let n = p.seeds.len() * worlds.len() * p.trials_per_world as usize;
                let cell = &results[k..k + n];
                k += n;
                let mut files: Vec<(String, Option<usize>)> = vec![("all".into(), None)];
                if p.seeds.len() > 1 {
                    files.extend((0..p.seeds.len()).map(|f| ((f + 1).to_string(), Some(f))));
                }
                for (fname, fsel) in &files {
                    let of_file = |r: &&Run| fsel.is_none_or(|f| r.file == f);
                    for (w, name) in p.worlds.iter().enumerate() {
                        let runs: Vec<&Run> =
                            cell.iter().filter(|r| r.world == w && of_file(r)).collect();
                        rows.push(summarise(grid.kind, rv, cv, name, fname, &runs, &caps));
                    }
                    let all: Vec<&Run> = cell.iter().filter(of_file).collect();
                    rows.push(summarise(grid.kind, rv, cv, "all", fname, &all, &caps));
                }
            }
        }
    }
    Ok(rows)
}

/// The default grids: b × k3 from the paper's (b = 100, k3 = 0) to well past the default
/// (100, 0.03), and k1 × k2 around (0.85, 1.10); six values each.
pub fn default_grids() -> Vec<Grid> {
    vec![
        Grid {
            kind: GridKind::BK3,
            rows: vec![25.0, 50.0, 100.0, 150.0, 200.0, 400.0],
            cols: vec![0.0, 0.01, 0.03, 0.05, 0.1, 0.3],
        },
        Grid {
            kind: GridKind::K1K2,
            rows: vec![0.45, 0.65, 0.85, 1.05, 1.25, 1.45],
            cols: vec![0.7, 0.9, 1.1, 1.3, 1.5, 1.7],
        },
    ]
}

/// Values of one grid's cells for world `world` (`all` = pooled), as a map for the heat map:
/// rows and columns in increasing order.
fn matrix(
    rows: &[CellRow],
    kind: GridKind,
    world: &str,
    f: impl Fn(&CellRow) -> f64,
) -> (Vec<f64>, Vec<f64>, Vec<Vec<Option<f64>>>) {
    let sel: Vec<&CellRow> = rows
        .iter()
        .filter(|r| r.grid == kind && r.world == world && r.file == "all")
        .collect();
    let mut rv: Vec<f64> = sel.iter().map(|r| r.row).collect();
    let mut cv: Vec<f64> = sel.iter().map(|r| r.col).collect();
    for v in [&mut rv, &mut cv] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let m = rv
        .iter()
        .map(|&r| {
            cv.iter()
                .map(|&c| sel.iter().find(|x| x.row == r && x.col == c).map(|x| f(x)))
                .collect()
        })
        .collect();
    (rv, cv, m)
}

fn secs(v: f64) -> String {
    format!("{v:.0} s")
}

fn tick(v: f64) -> String {
    format!("{v}")
}

/// The heat maps of every grid in `rows`: the difference rate as the mean of the per-trial
/// rates (the calibration target, as the paper reports its means; band 15–25 % framed) and
/// mean ˢT, over all worlds; `chosen` (b, k3) / (k1, k2) gets a thick frame.
pub fn write_maps(
    rows: &[CellRow],
    chosen: &[(GridKind, f64, f64)],
    out: &Path,
) -> anyhow::Result<Vec<String>> {
    let mut written = Vec::new();
    for kind in grids_in(rows) {
        let (ry, cx) = kind.axes();
        let mark_of = |rv: &[f64], cv: &[f64]| {
            chosen
                .iter()
                .find(|(k, _, _)| *k == kind)
                .and_then(|&(_, r, c)| {
                    Some((
                        rv.iter().position(|&x| x == r)?,
                        cv.iter().position(|&x| x == c)?,
                    ))
                })
        };
        let (rv, cv, m) = matrix(rows, kind, "all", |r| r.run_rate);
        let title = format!("SIE idiotypic difference rate (mean per trial), {ry} x {cx}");
        let map = HeatMap {
            title: &title,
            x_label: cx,
            x_ticks: cv.iter().map(|&v| tick(v)).collect(),
            y_label: ry,
            y_ticks: rv.iter().map(|&v| tick(v)).collect(),
            values: m,
            range: (0.0, 0.4),
            band: Some((0.15, 0.25)),
            mark: mark_of(&rv, &cv),
            format: rate_pct,
        };
        let name = png_name(kind, "rate");
        map.save(&out.join(&name))?;
        written.push(name);
        let (rv, cv, m) = matrix(rows, kind, "all", |r| r.t_s);
        let title = format!("SIE mean task time T (s), {ry} x {cx}");
        let map = HeatMap {
            title: &title,
            values: m,
            range: (0.0, 2000.0),
            band: None,
            mark: mark_of(&rv, &cv),
            format: secs,
            x_label: cx,
            x_ticks: cv.iter().map(|&v| tick(v)).collect(),
            y_label: ry,
            y_ticks: rv.iter().map(|&v| tick(v)).collect(),
        };
        let name = png_name(kind, "T");
        map.save(&out.join(&name))?;
        written.push(name);
    }
    Ok(written)
}
