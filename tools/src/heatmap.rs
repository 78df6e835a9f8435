//! The calibration heat maps as PNG (tick labels, the value printed in every cell, the target
//! band framed, the chosen point marked), drawn with `plotters` on an in-memory bitmap with
//! the project's one shipped font ([`epuck_plot::FONT`]) and written atomically.
//!
//! Small and self-contained so other plots can reuse [`register_font`] and the colour scale.

use std::path::Path;

use anyhow::Context;
use epuck_plot::plotters::prelude::*;

use crate::record::write_atomic;

/// The font family every plot uses ([`epuck_plot::FONT`]).
pub use epuck_plot::FONT as FONT_FAMILY;

/// Register the shipped font (see [`epuck_plot::init`]).
pub fn register_font() {
    epuck_plot::init();
}

/// One heat map: `values[row][col]`, rows drawn top to bottom, `None` = no data.
#[derive(Debug, Clone)]
pub struct HeatMap<'a> {
    /// Title above the map.
    pub title: &'a str,
    /// Name of the column variable (x axis).
    pub x_label: &'a str,
    /// Column labels.
    pub x_ticks: Vec<String>,
    /// Name of the row variable (y axis).
    pub y_label: &'a str,
    /// Row labels (top to bottom).
    pub y_ticks: Vec<String>,
    /// Cell values.
    pub values: Vec<Vec<Option<f64>>>,
    /// Colour scale `(low, high)`: low is pale, high dark; values are clamped.
    pub range: (f64, f64),
    /// Cells whose value lies in this band get a black frame (e.g. the 15–25 % target).
    pub band: Option<(f64, f64)>,
    /// Cells to mark with a thick frame (the chosen point), `(row, col)`.
    pub mark: Option<(usize, usize)>,
    /// Format of the number printed in each cell.
    pub format: fn(f64) -> String,
}

/// Colour of `t` in `[0, 1]` on a pale-yellow → orange → dark-purple scale (a sequential
/// scale readable in grey as well).
pub fn colour(t: f64) -> RGBColor {
    let stops: [(f64, [f64; 3]); 4] = [
        (0.0, [255.0, 247.0, 188.0]),
        (0.35, [254.0, 178.0, 76.0]),
        (0.7, [227.0, 74.0, 51.0]),
        (1.0, [84.0, 39.0, 143.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let k = stops.iter().rposition(|(s, _)| *s <= t).unwrap_or(0).min(2);
    let (t0, c0) = stops[k];
    let (t1, c1) = stops[k + 1];
    let u = (t - t0) / (t1 - t0);
    let ch = |i: usize| (c0[i] + (c1[i] - c0[i]) * u).round() as u8;
    RGBColor(ch(0), ch(1), ch(2))
}

impl HeatMap<'_> {
    /// Render to RGB bytes (`width × height × 3`).
    pub fn render(&self) -> anyhow::Result<(u32, u32, Vec<u8>)> {
        register_font();
        let rows = self.values.len();
        let cols = self.x_ticks.len();
        anyhow::ensure!(
            rows == self.y_ticks.len() && self.values.iter().all(|r| r.len() == cols),
            "heat map {:?}: {rows} rows × {cols} columns do not match the values",
            self.title
        );
        let (cell_w, cell_h) = (92u32, 44u32);
        let (left, top, right, bottom) = (150u32, 60u32, 110u32, 70u32);
        let w = left + cell_w * cols as u32 + right;
        let h = top + cell_h * rows as u32 + bottom;
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
            let font = |size: f64| (FONT_FAMILY, size).into_font();
            let text = |s: &str, x: i32, y: i32, size: f64, c: &RGBColor| -> anyhow::Result<()> {
                root.draw(&Text::new(s.to_string(), (x, y), font(size).color(c)))
                    .map_err(|e| anyhow::anyhow!("{e}"))
            };
            text(self.title, 10, 12, 18.0, &BLACK)?;
            let (lo, hi) = self.range;
            for (r, row) in self.values.iter().enumerate() {
                for (c, v) in row.iter().enumerate() {
                    let x0 = (left + cell_w * c as u32) as i32;
                    let y0 = (top + cell_h * r as u32) as i32;
                    let (x1, y1) = (x0 + cell_w as i32, y0 + cell_h as i32);
                    let fill = match v {
                        Some(v) if hi > lo => colour((v - lo) / (hi - lo)),
                        Some(_) => colour(0.5),
                        None => RGBColor(230, 230, 230),
                    };
                    root.draw(&Rectangle::new([(x0, y0), (x1, y1)], fill.filled()))
                        .map_err(|e| anyhow::anyhow!("{e}"))?;
                    let in_band =
                        matches!((v, self.band), (Some(v), Some((a, b))) if *v >= a && *v <= b);
                    let frame = if self.mark == Some((r, c)) {
                        3
                    } else if in_band {
                        1
                    } else {
                        0
                    };
                    for k in 0..frame {
                        root.draw(&Rectangle::new(
                            [(x0 + 1 + k, y0 + 1 + k), (x1 - 1 - k, y1 - 1 - k)],
                            BLACK.stroke_width(1),
                        ))
                        .map_err(|e| anyhow::anyhow!("{e}"))?;
                    }
                    let label = v.map_or_else(|| "–".to_string(), self.format);
                    let dark = v.is_some_and(|v| hi > lo && (v - lo) / (hi - lo) > 0.6);
                    let tc = if dark { WHITE } else { BLACK };
                    text(&label, x0 + 10, y0 + 13, 15.0, &tc)?;
                }
            }
            for (c, t) in self.x_ticks.iter().enumerate() {
                let x = (left + cell_w * c as u32) as i32 + 10;
                text(t, x, (top + cell_h * rows as u32) as i32 + 8, 14.0, &BLACK)?;
            }
            text(
                self.x_label,
                left as i32,
                (top + cell_h * rows as u32) as i32 + 36,
                15.0,
                &BLACK,
            )?;
            for (r, t) in self.y_ticks.iter().enumerate() {
                let y = (top + cell_h * r as u32) as i32 + 13;
                text(t, 70, y, 14.0, &BLACK)?;
            }
            text(self.y_label, 8, top as i32 - 22, 15.0, &BLACK)?;
            // the colour scale
            let sx = (left + cell_w * cols as u32) as i32 + 20;
            let steps = 20;
            let sh = (cell_h * rows as u32) as i32;
            for k in 0..steps {
                let t = 1.0 - k as f64 / steps as f64;
                let y0 = top as i32 + sh * k / steps;
                let y1 = top as i32 + sh * (k + 1) / steps;
                root.draw(&Rectangle::new(
                    [(sx, y0), (sx + 18, y1)],
                    colour(t).filled(),
                ))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            }
            text(&(self.format)(hi), sx + 22, top as i32 - 4, 12.0, &BLACK)?;
            text(
                &(self.format)(lo),
                sx + 22,
                top as i32 + sh - 12,
                12.0,
                &BLACK,
            )?;
            root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        Ok((w, h, buf))
    }

    /// Render and write a PNG atomically.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let (w, h, buf) = self.render()?;
        let img = image::RgbImage::from_raw(w, h, buf).context("heat map buffer size")?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .with_context(|| format!("{}: encoding PNG", path.display()))?;
        write_atomic(path, &png)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_cells_text_and_frames() {
        let map = HeatMap {
            title: "test",
            x_label: "k3",
            x_ticks: vec!["0".into(), "0.1".into()],
            y_label: "b",
            y_ticks: vec!["10".into(), "100".into()],
            values: vec![vec![Some(0.0), Some(0.2)], vec![None, Some(1.0)]],
            range: (0.0, 1.0),
            band: Some((0.15, 0.25)),
            mark: Some((1, 1)),
            format: |v| format!("{:.0} %", 100.0 * v),
        };
        let (w, h, buf) = map.render().unwrap();
        assert_eq!(buf.len(), (w * h * 3) as usize);
        let px = |x: u32, y: u32| {
            let i = ((y * w + x) * 3) as usize;
            [buf[i], buf[i + 1], buf[i + 2]]
        };
        // the top-left cell is the scale's low colour, away from its text
        let c = colour(0.0);
        assert_eq!(px(150 + 80, 60 + 40), [c.0, c.1, c.2]);
        // the marked cell is framed in black
        assert_eq!(px(150 + 92 + 1, 60 + 44 + 20), [0, 0, 0]);
        // text was drawn: the title area is not all white
        let dark = (0..300)
            .flat_map(|x| (5..30).map(move |y| (x, y)))
            .filter(|&(x, y)| px(x, y)[0] < 128)
            .count();
        assert!(dark > 20, "title not drawn ({dark} dark pixels)");
        assert!(map.render().is_ok());
    }

    #[test]
    fn mismatched_shape_is_an_error() {
        let map = HeatMap {
            title: "bad",
            x_label: "x",
            x_ticks: vec!["a".into()],
            y_label: "y",
            y_ticks: vec![],
            values: vec![vec![Some(1.0)]],
            range: (0.0, 1.0),
            band: None,
            mark: None,
            format: |v| format!("{v}"),
        };
        assert!(map.render().is_err());
    }
}
