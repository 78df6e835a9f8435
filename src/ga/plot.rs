//! The convergence plot: best, mean and assessed absolute fitness (top panel) and the
//! diversity scores `Z_U`, `Z_S` (eq 13, bottom panel) per generation, drawn by the shared
//! plotting crate ([`epuck_plot`]).

use std::path::Path;

use epuck_plot::plotters::chart::SeriesLabelPosition;
use epuck_plot::{LinePanel, RGBColor, RgbImage, Series, Stroke};

use super::error::GaError;
use super::record::GenerationRecord;

const W: u32 = 900;
const H: u32 = 680;

/// Colour of the best fitness line.
pub const BEST: RGBColor = RGBColor(200, 30, 30);
/// Colour of the mean fitness line.
pub const MEAN: RGBColor = RGBColor(30, 80, 200);
/// Colour of the assessed robots' fitness (the convergence test's `f`).
pub const ASSESSED: RGBColor = RGBColor(120, 120, 120);
/// Colour of `Z_U`.
pub const ZU: RGBColor = RGBColor(20, 150, 60);
/// Colour of `Z_S`.
pub const ZS: RGBColor = RGBColor(230, 130, 0);

fn series(
    name: &str,
    history: &[GenerationRecord],
    colour: RGBColor,
    stroke: Stroke,
    f: impl Fn(&GenerationRecord) -> f64,
) -> Series {
    Series {
        name: Some(name.to_owned()),
        points: history
            .iter()
            .map(|r| (f64::from(r.generation), f(r)))
            .collect(),
        colour,
        stroke,
    }
}

/// Draw the convergence plot of a run's history under `title`.
pub fn convergence_image(
    history: &[GenerationRecord],
    title: &str,
) -> Result<RgbImage, epuck_plot::FigureError> {
    let fitness = LinePanel {
        title: "absolute fitness f = T + ρC (eq 2; lower is better)".into(),
        y_label: "f (s)".into(),
        series: vec![
            series(
                "mean of the population",
                history,
                MEAN,
                Stroke::Solid(2),
                |r| r.mean_f,
            ),
            series(
                "assessed robots (convergence test)",
                history,
                ASSESSED,
                Stroke::Dashed,
                |r| r.assessed.f,
            ),
            series("best", history, BEST, Stroke::Solid(3), |r| r.best.f),
        ],
        y_range: None,
        legend: SeriesLabelPosition::UpperRight,
    };
    let zmax = history
        .iter()
        .flat_map(|r| [r.z_u, r.z_s])
        .filter(|v| v.is_finite())
        .fold(1.2f64, f64::max);
    let diversity = LinePanel {
        title: "antibody diversity (eq 13)".into(),
        y_label: "Z (1 = all different)".into(),
        series: vec![
            series("Z_U (type)", history, ZU, Stroke::Solid(2), |r| r.z_u),
            series("Z_S (speed)", history, ZS, Stroke::Solid(2), |r| r.z_s),
        ],
        y_range: Some((0.0, zmax)),
        legend: SeriesLabelPosition::UpperRight,
    };
    epuck_plot::line_figure(W, H, title, "generation", &[fitness, diversity])
}

/// Draw the plot and write it as PNG to `path` atomically (temp file in the same directory,
/// then rename).
pub fn write_convergence_png(
    path: &Path,
    history: &[GenerationRecord],
    title: &str,
) -> Result<(), GaError> {
    let err = |why: String| GaError::Checkpoint {
        path: path.display().to_string(),
        why,
    };
    let img = convergence_image(history, title).map_err(|e| err(e.to_string()))?;
    let png = epuck_plot::encode_png(&img).map_err(|e| err(e.to_string()))?;
    crate::atomic::write(path, &png).map_err(|e| err(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ga::stopping::Assessed;

    #[test]
    fn draws_lines_in_their_colours() {
        let rec = |g: u32, f: f64| GenerationRecord {
            generation: g,
            assessed: Assessed { t: f, c: 0.0, f },
            best: Assessed {
                t: f * 0.8,
                c: 0.0,
                f: f * 0.8,
            },
            mean_f: f * 1.5,
            quality: f / 2.0,
            z_u: 0.5,
            z_s: 0.9,
            finished: 3,
            sim_s: 100.0,
            stop: None,
        };
        let h: Vec<GenerationRecord> = (0..8)
            .map(|g| rec(g, 2000.0 - 200.0 * f64::from(g)))
            .collect();
        let img = convergence_image(&h, "world1, 5 × 10, seed 42").unwrap();
        let count = |c: RGBColor| img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count();
        for c in [BEST, MEAN, ASSESSED, ZU, ZS] {
            assert!(count(c) > 60, "{c:?}: {}", count(c));
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.png");
        write_convergence_png(&path, &h, "X").unwrap();
        let back = image::open(&path).unwrap();
        assert_eq!(back.width(), W);
        // One generation only still draws.
        convergence_image(&h[..1], "one").unwrap();
        convergence_image(&[], "none").unwrap();
    }
}
