//! The report's figures, drawn by the shared plotting crate ([`epuck_plot`]): box plots of
//! ˢC, ˢT, ˢq per system and world, and GA convergence per world.

use std::path::Path;

use anyhow::Context;
use epuck_plot::plotters::chart::SeriesLabelPosition;
use epuck_plot::{BoxItem, BoxPanel, FiveNumber, LinePanel, RGBColor, RgbImage, Series, Stroke};

use crate::plan::{Experiment, LTL_WORLDS, STL_WORLDS, Scheme, SetId, SystemId, stl_rows};
use crate::record::dataset::{Dataset, Metric, cell_values};
use crate::record::{HistoryRow, write_atomic};
use crate::stats::five_number;

/// Colour of a (system, set) box.
fn system_colour(s: SystemId, set: SetId) -> RGBColor {
    match (s, set) {
        (SystemId::Sie, _) => RGBColor(46, 160, 67),
        (SystemId::Srl, _) => RGBColor(31, 119, 180),
        (SystemId::Uie, SetId::R2) => RGBColor(255, 187, 120),
        (SystemId::Uie, _) => RGBColor(255, 127, 14),
        (SystemId::Url, SetId::R2) => RGBColor(240, 120, 120),
        (SystemId::Url, _) => RGBColor(214, 39, 40),
        (SystemId::Hdc, _) => RGBColor(127, 127, 127),
        (SystemId::HdcTrack, _) => RGBColor(190, 190, 190),
    }
}

/// What a system label means, for the legend.
fn system_meaning(s: SystemId) -> &'static str {
    match s {
        SystemId::Sie => "SIE seeded, idiotypic",
        SystemId::Srl => "SRL seeded, RL only",
        SystemId::Uie => "UIE unseeded, idiotypic",
        SystemId::Url => "URL unseeded, RL only",
        SystemId::Hdc => "HDC hand-designed (the paper's: wander only)",
        SystemId::HdcTrack => "HDC-T hand-designed, tracks the target",
    }
}

/// Colour of a population scheme's line (25 red, 40 orange, 50 yellow, 5x5 blue, 5x8 cyan,
/// 5x10 green).
fn scheme_colour(i: usize) -> RGBColor {
    [
        RGBColor(214, 39, 40),
        RGBColor(255, 127, 14),
        RGBColor(200, 170, 0),
        RGBColor(31, 119, 180),
        RGBColor(23, 190, 207),
        RGBColor(46, 160, 67),
    ][i % 6]
}

fn save(img: &RgbImage, path: &Path) -> anyhow::Result<()> {
    let png = epuck_plot::encode_png(img).with_context(|| path.display().to_string())?;
    write_atomic(path, &png)
}

fn metric_label(m: Metric) -> &'static str {
    match m {
        Metric::C => "collisions C",
        Metric::T => "task time T (s)",
        Metric::Q => "solution quality q = (T + 8C)/2 (s)",
    }
}

/// Box plots of `metric` for one experiment: one panel per world, one box per system
/// (whiskers min…max, box q1…q3, bar = median; the same summaries as the report's tables).
pub fn box_plot(ds: &Dataset, e: Experiment, metric: Metric, path: &Path) -> anyhow::Result<()> {
    let rows = stl_rows(e);
    let panels: Vec<BoxPanel> = STL_WORLDS
        .iter()
        .map(|w| BoxPanel {
            title: (*w).to_owned(),
            boxes: rows
                .iter()
                .map(|(s, k)| BoxItem {
                    label: match k {
                        SetId::None => s.label().to_string(),
                        SetId::R1 => format!("{}1", s.label()),
                        SetId::R2 => format!("{}2", s.label()),
                    },
                    colour: system_colour(*s, *k),
                    summary: five_number(&cell_values(&ds.stl, e, *s, *k, w, metric)).map(|f| {
                        FiveNumber {
                            min: f.min,
                            q1: f.q1,
                            median: f.median,
                            q3: f.q3,
                            max: f.max,
                        }
                    }),
                })
                .collect(),
        })
        .collect();
    let mut legend: Vec<(String, RGBColor)> = Vec::new();
    for (s, k) in &rows {
        if !legend.iter().any(|(n, _)| n == system_meaning(*s)) && *k != SetId::R2 {
            legend.push((system_meaning(*s).to_owned(), system_colour(*s, *k)));
        }
    }
    let experiment = match e {
        Experiment::Nine => "nine antigens (§6.6)",
        _ => "eight antigens (§6.4)",
    };
    let title = format!("{} per run, {experiment}", metric_label(metric));
    let img = epuck_plot::box_figure(
        180 + 150 * STL_WORLDS.len() as u32 + 40 * rows.len() as u32,
        460,
        &title,
        metric_label(metric),
        &panels,
        &legend,
    )?;
    save(&img, path)
}

/// GA convergence in one world: best (solid) and mean (faint) absolute fitness per
/// generation for repeat 0 of every scheme (top), and Z_S (solid) / Z_U (dashed) (bottom).
pub fn convergence_plot(ds: &Dataset, world: &str, path: &Path) -> anyhow::Result<()> {
    let mut fitness = Vec::new();
    let mut diversity = Vec::new();
    for (i, s) in Scheme::TABLE6.iter().enumerate() {
        let h: Vec<&HistoryRow> = ds
            .history
            .iter()
            .filter(|h| h.world == world && h.scheme == *s && h.repeat == 0)
            .collect();
        if h.is_empty() {
            continue;
        }
        let col = scheme_colour(i);
        let pts = |f: &dyn Fn(&HistoryRow) -> f64| -> Vec<(f64, f64)> {
            h.iter().map(|r| (f64::from(r.generation), f(r))).collect()
        };
        fitness.push(Series {
            name: None,
            points: pts(&|r| r.mean_f),
            colour: col,
            stroke: Stroke::Faint,
        });
        fitness.push(Series {
            name: Some(format!("{} best", s.label())),
            points: pts(&|r| r.best_f),
            colour: col,
            stroke: Stroke::Solid(2),
        });
        diversity.push(Series {
            name: Some(format!("{} Z_S", s.label())),
            points: pts(&|r| r.z_s),
            colour: col,
            stroke: Stroke::Solid(2),
        });
        diversity.push(Series {
            name: None,
            points: pts(&|r| r.z_u),
            colour: col,
            stroke: Stroke::Dashed,
        });
    }
    let panels = [
        LinePanel {
            title: "absolute fitness f = T + C (eq 2): best (bold), population mean (faint)".into(),
            y_label: "f (s)".into(),
            series: fitness,
            y_range: None,
            legend: SeriesLabelPosition::UpperRight,
        },
        LinePanel {
            title: "diversity (eq 13): Z_S speed (solid), Z_U type (dashed)".into(),
            y_label: "Z (1 = all different)".into(),
            series: diversity,
            y_range: Some((0.0, 1.2)),
            legend: SeriesLabelPosition::LowerRight,
        },
    ];
    let img = epuck_plot::line_figure(
        900,
        760,
        &format!("GA convergence in {world}, repeat 0 of each population scheme (Table 6)"),
        "generation",
        &panels,
    )?;
    save(&img, path)
}

/// Write every plot the data set supports into `out`.
pub fn write_all(ds: &Dataset, out: &Path) -> anyhow::Result<()> {
    for e in [Experiment::Stl, Experiment::Nine] {
        if !ds.stl.iter().any(|r| r.experiment == e) {
            continue;
        }
        for (m, f) in [(Metric::C, "C"), (Metric::T, "T"), (Metric::Q, "q")] {
            box_plot(ds, e, m, &out.join(format!("box_{}_{f}.png", e.name())))?;
        }
    }
    for w in LTL_WORLDS {
        if ds.history.iter().any(|h| h.world == w) {
            convergence_plot(ds, w, &out.join(format!("ga_convergence_{w}.png")))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_are_distinct_per_system() {
        let all = [
            system_colour(SystemId::Sie, SetId::None),
            system_colour(SystemId::Srl, SetId::None),
            system_colour(SystemId::Uie, SetId::R1),
            system_colour(SystemId::Url, SetId::R1),
            system_colour(SystemId::Hdc, SetId::None),
        ];
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }
}
