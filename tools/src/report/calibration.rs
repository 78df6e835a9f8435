//! The calibration section (§6.4: the paper tuned b, k3, k1, k2 to a ≈ 20 % difference rate
//! but published no map): the `experiments calibrate` grids as tables beside their heat maps.

use std::fmt::Write as _;

use crate::plan::STL_WORLDS;
use crate::record::calibration::{CellRow, GridKind, grids_in, png_name, rate_pct};
use crate::record::dataset::Dataset;

/// The calibration section: the `experiments calibrate` grids (tables and heat maps) and the
/// chosen point.
pub fn calibration_section(out: &mut String, ds: &Dataset) {
    if ds.calibration.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "## Calibration of the idiotypic constants (`experiments calibrate`)\n\n\
         The paper chose b, k3, k1 and k2 \"to yield a mean idiotypic difference rate of \
         approximately 20 %\" (§6.4) but published only the values (b = 100, k3 = 0, \
         k1 = 0.85, k2 = 1.10), not the map. Each cell below is a batch of SIE trials (the \
         sweep's SIE trial identities: the same layouts and controller seeds in every cell) with \
         every other knob at its default; the rate maps show each trial's share of selections \
         with α ≠ β averaged over the trials (the calibration target: the paper reports every \
         figure as a mean over trials), the band 15–25 % framed and the default framed thick; \
         the tables give the rate pooled over steps beside it. The data: `calibrate.csv` in this directory.\n"
    );
    for kind in [GridKind::BK3, GridKind::K1K2] {
        if !ds.calibration.iter().any(|r| r.grid == kind) {
            continue;
        }
        let (ry, cx) = kind.axes();
        let _ = writeln!(
            out,
            "### Grid {ry} × {cx}\n\n![difference rate, {ry} × {cx}]({})\n\n![mean ˢT, {ry} × {cx}]({})\n",
            png_name(kind, "rate"),
            png_name(kind, "T")
        );
        let rows: Vec<CellRow> = ds
            .calibration
            .iter()
            .filter(|r| r.grid == kind)
            .cloned()
            .collect();
        let _ = writeln!(out, "{}", markdown(&rows));
    }
}

/// Markdown tables of the grids (for the report): per cell, the per-trial mean and pooled rates,
/// ˢT, ˢq and failures over all worlds and seeds files, the per-world per-run rates and the
/// per-seeds-file per-run rates.
pub fn markdown(rows: &[CellRow]) -> String {
    let mut s = String::new();
    for kind in grids_in(rows) {
        let (ry, cx) = kind.axes();
        let _ = writeln!(
            s,
            "\n| {ry} | {cx} | n | rate per trial (mean) | rate pooled | world3 | world4 | pen | per seeds file | ˢT (s) | ˢq | fail |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for r in rows
            .iter()
            .filter(|r| r.grid == kind && r.world == "all" && r.file == "all")
        {
            let same = |x: &&CellRow| x.grid == kind && x.row == r.row && x.col == r.col;
            let w = |name: &str| {
                rows.iter()
                    .find(|x| same(x) && x.world == name && x.file == "all")
                    .map_or_else(|| "–".to_string(), |x| rate_pct(x.run_rate))
            };
            let per_file: Vec<String> = rows
                .iter()
                .filter(|x| same(x) && x.world == "all" && x.file != "all")
                .map(|x| format!("{:.0}", 100.0 * x.run_rate))
                .collect();
            let per_file = if per_file.is_empty() {
                "–".to_string()
            } else {
                format!("{} %", per_file.join(" / "))
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {per_file} | {:.0} | {:.0} | {} |",
                r.row,
                r.col,
                r.n,
                rate_pct(r.run_rate),
                rate_pct(r.pooled_rate),
                w(STL_WORLDS[0]),
                w(STL_WORLDS[1]),
                w(STL_WORLDS[2]),
                r.t_s,
                r.q,
                r.failures
            );
        }
    }
    s
}
