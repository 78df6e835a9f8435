//! PNG plots drawn with the `image` crate and no font dependency: box plots of ˢC, ˢT, ˢq per
//! system and world, and GA convergence per world. Axis numbers and box labels use a tiny
//! built-in 3×5 pixel font; the full legends are in the report's captions.

use std::path::Path;

use anyhow::Context;
use image::{Rgb, RgbImage};

use crate::plan::{Experiment, STL_WORLDS, Scheme, SetId, SystemId, stl_rows};
use crate::record::write_atomic;
use crate::report::{Dataset, Metric, cell_values};
use crate::stats::five_number;

const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);

/// Colour of a (system, set) box.
fn system_colour(s: SystemId, set: SetId) -> Rgb<u8> {
    match (s, set) {
        (SystemId::Sie, _) => Rgb([46, 160, 67]),
        (SystemId::Srl, _) => Rgb([31, 119, 180]),
        (SystemId::Uie, SetId::R2) => Rgb([255, 187, 120]),
        (SystemId::Uie, _) => Rgb([255, 127, 14]),
        (SystemId::Url, SetId::R2) => Rgb([240, 120, 120]),
        (SystemId::Url, _) => Rgb([214, 39, 40]),
        (SystemId::Hdc, _) => Rgb([127, 127, 127]),
        (SystemId::HdcTrack, _) => Rgb([190, 190, 190]),
    }
}

/// Colour of a population scheme's line (25 red, 40 orange, 50 yellow, 5x5 blue, 5x8 cyan,
/// 5x10 green).
fn scheme_colour(i: usize) -> Rgb<u8> {
    [
        Rgb([214, 39, 40]),
        Rgb([255, 127, 14]),
        Rgb([200, 170, 0]),
        Rgb([31, 119, 180]),
        Rgb([23, 190, 207]),
        Rgb([46, 160, 67]),
    ][i % 6]
}

/// 3×5 glyphs, one row per 3 bits (MSB left), top to bottom.
fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_uppercase() {
        '0' | 'O' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        ':' => [0, 2, 0, 2, 0],
        '/' => [1, 1, 2, 4, 4],
        '%' => [5, 1, 2, 4, 5],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [3, 4, 4, 4, 3],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [3, 4, 5, 5, 3],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'P' => [6, 5, 6, 4, 4],
        'Q' => [2, 5, 5, 6, 3],
        'R' => [6, 5, 6, 5, 5],
        'S' => [3, 4, 2, 1, 6],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 7, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        'Z' => [7, 1, 2, 4, 7],
        _ => [0; 5],
    }
}

/// A drawing surface.
struct Canvas {
    img: RgbImage,
}

impl Canvas {
    fn new(w: u32, h: u32) -> Canvas {
        Canvas {
            img: RgbImage::from_pixel(w, h, WHITE),
        }
    }

    fn put(&mut self, x: i64, y: i64, c: Rgb<u8>) {
        if x >= 0 && y >= 0 && (x as u32) < self.img.width() && (y as u32) < self.img.height() {
            self.img.put_pixel(x as u32, y as u32, c);
        }
    }

    fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.put(x, y, c);
            }
        }
    }

    fn outline(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
        self.line(x0, y0, x1, y0, c);
        self.line(x1, y0, x1, y1, c);
        self.line(x1, y1, x0, y1, c);
        self.line(x0, y1, x0, y0, c);
    }

    /// Bresenham line.
    fn line(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        loop {
            self.put(x, y, c);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Text at scale 2 (6 × 10 px per glyph, 8 px advance); `(x, y)` is the top left.
    fn text(&mut self, x: i64, y: i64, s: &str, c: Rgb<u8>) {
        for (i, ch) in s.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        let px = x + i as i64 * 8 + col * 2;
                        let py = y + row as i64 * 2;
                        self.rect(px, py, px + 1, py + 1, c);
                    }
                }
            }
        }
    }

    fn text_width(s: &str) -> i64 {
        s.chars().count() as i64 * 8 - 2
    }

    fn save(&self, path: &Path) -> anyhow::Result<()> {
        let mut bytes = Vec::new();
        self.img
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .with_context(|| format!("cannot encode {}", path.display()))?;
        write_atomic(path, &bytes)
    }
}

/// A "nice" tick step for a range of `span` with about `n` ticks.
fn nice_step(span: f64, n: f64) -> f64 {
    if span <= 0.0 || !span.is_finite() {
        return 1.0;
    }
    let raw = span / n;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let nf = if f < 1.5 {
        1.0
    } else if f < 3.0 {
        2.0
    } else if f < 7.0 {
        5.0
    } else {
        10.0
    };
    nf * mag
}

fn tick_label(v: f64) -> String {
    if v.abs() >= 10.0 || v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// Box plots of `metric` for one experiment: one panel per world, one box per system.
pub fn box_plot(ds: &Dataset, e: Experiment, metric: Metric, path: &Path) -> anyhow::Result<()> {
    let rows = stl_rows(e);
    let data: Vec<Vec<Vec<f64>>> = STL_WORLDS
        .iter()
        .map(|w| {
            rows.iter()
                .map(|(s, k)| cell_values(&ds.stl, e, *s, *k, w, metric))
                .collect()
        })
        .collect();
    let ymax = data
        .iter()
        .flatten()
        .flatten()
        .fold(0.0f64, |a, b| a.max(*b))
        .max(1.0);
    let step = nice_step(ymax, 6.0);
    let ytop = (ymax / step).ceil() * step;
    let (left, right, top, bottom) = (64i64, 12i64, 30i64, 44i64);
    let box_w = 32i64;
    let gap = 14i64;
    let panel_w = rows.len() as i64 * (box_w + gap) + gap;
    let plot_h = 300i64;
    let width = left + STL_WORLDS.len() as i64 * (panel_w + 10) + right;
    let height = top + plot_h + bottom;
    let mut c = Canvas::new(width as u32, height as u32);
    let ypix = |v: f64| top + plot_h - ((v / ytop) * plot_h as f64).round() as i64;
    // Grid and y labels.
    let mut v = 0.0;
    while v <= ytop + 1e-9 {
        let y = ypix(v);
        c.line(left, y, width - right, y, GRID);
        let l = tick_label(v);
        c.text(left - 6 - Canvas::text_width(&l), y - 5, &l, BLACK);
        v += step;
    }
    c.text(4, 6, metric_name(metric), BLACK);
    for (wi, w) in STL_WORLDS.iter().enumerate() {
        let x0 = left + wi as i64 * (panel_w + 10);
        c.outline(x0, top, x0 + panel_w, top + plot_h, BLACK);
        c.text(
            x0 + (panel_w - Canvas::text_width(w)) / 2,
            10,
            &w.to_uppercase(),
            BLACK,
        );
        for (bi, (s, k)) in rows.iter().enumerate() {
            let bx = x0 + gap + bi as i64 * (box_w + gap);
            let col = system_colour(*s, *k);
            let label = match k {
                SetId::None => s.label().to_string(),
                SetId::R1 => format!("{}1", s.label()),
                SetId::R2 => format!("{}2", s.label()),
            };
            c.text(
                bx + (box_w - Canvas::text_width(&label)) / 2,
                top + plot_h + 8,
                &label,
                BLACK,
            );
            let Some(f) = five_number(&data[wi][bi]) else {
                continue;
            };
            let mid = bx + box_w / 2;
            c.line(mid, ypix(f.min), mid, ypix(f.q1), BLACK);
            c.line(mid, ypix(f.q3), mid, ypix(f.max), BLACK);
            c.line(mid - 6, ypix(f.min), mid + 6, ypix(f.min), BLACK);
            c.line(mid - 6, ypix(f.max), mid + 6, ypix(f.max), BLACK);
            c.rect(bx, ypix(f.q3), bx + box_w, ypix(f.q1), col);
            c.outline(bx, ypix(f.q3), bx + box_w, ypix(f.q1), BLACK);
            c.rect(
                bx,
                ypix(f.median) - 1,
                bx + box_w,
                ypix(f.median) + 1,
                BLACK,
            );
        }
    }
    c.save(path)
}

fn metric_name(m: Metric) -> &'static str {
    match m {
        Metric::C => "C",
        Metric::T => "T S",
        Metric::Q => "Q",
    }
}

/// GA convergence in one world: best (solid) and mean (faint) absolute fitness per
/// generation for repeat 0 of every scheme (top), and Z_S (solid) / Z_U (dotted) (bottom).
pub fn convergence_plot(ds: &Dataset, world: &str, path: &Path) -> anyhow::Result<()> {
    let series: Vec<(usize, Vec<&crate::record::HistoryRow>)> = Scheme::TABLE6
        .iter()
        .enumerate()
        .map(|(i, s)| {
            (
                i,
                ds.history
                    .iter()
                    .filter(|h| h.world == world && h.scheme == *s && h.repeat == 0)
                    .collect(),
            )
        })
        .collect();
    let gmax = series
        .iter()
        .flat_map(|(_, v)| v.iter().map(|h| h.generation))
        .max()
        .unwrap_or(1)
        .max(1);
    let fmax = series
        .iter()
        .flat_map(|(_, v)| v.iter().map(|h| h.mean_f.max(h.best_f)))
        .filter(|x| x.is_finite())
        .fold(1.0f64, f64::max);
    let (left, right, top, gapy, ph) = (64i64, 16i64, 24i64, 36i64, 220i64);
    let pw = 560i64;
    let width = left + pw + right;
    let height = top + ph + gapy + ph + 34;
    let mut c = Canvas::new(width as u32, height as u32);
    let xpix = |g: u32| left + (f64::from(g) / f64::from(gmax) * pw as f64).round() as i64;
    let fstep = nice_step(fmax, 5.0);
    let ftop = (fmax / fstep).ceil() * fstep;
    let fy = |f: f64| top + ph - ((f / ftop).clamp(0.0, 1.0) * ph as f64).round() as i64;
    let top2 = top + ph + gapy;
    let zy = |z: f64| top2 + ph - ((z / 1.2).clamp(0.0, 1.0) * ph as f64).round() as i64;
    // Axes and grids.
    let mut v = 0.0;
    while v <= ftop + 1e-9 {
        c.line(left, fy(v), left + pw, fy(v), GRID);
        let l = tick_label(v);
        c.text(left - 6 - Canvas::text_width(&l), fy(v) - 5, &l, BLACK);
        v += fstep;
    }
    for z in [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2] {
        c.line(left, zy(z), left + pw, zy(z), GRID);
        let l = format!("{:.0}", z * 100.0);
        c.text(left - 6 - Canvas::text_width(&l), zy(z) - 5, &l, BLACK);
    }
    let gstep = nice_step(f64::from(gmax), 8.0).max(1.0) as u32;
    let mut g = 0;
    while g <= gmax {
        let l = g.to_string();
        c.text(
            xpix(g) - Canvas::text_width(&l) / 2,
            top2 + ph + 8,
            &l,
            BLACK,
        );
        g += gstep;
    }
    c.outline(left, top, left + pw, top + ph, BLACK);
    c.outline(left, top2, left + pw, top2 + ph, BLACK);
    c.text(left, 6, &format!("{} FITNESS", world.to_uppercase()), BLACK);
    c.text(left, top + ph + 14, "DIVERSITY Z %", BLACK);
    c.text(
        left + pw - Canvas::text_width("GENERATION"),
        top2 + ph + 20,
        "GENERATION",
        BLACK,
    );
    for (i, v) in &series {
        let col = scheme_colour(*i);
        let faint = Rgb([
            (col.0[0] as u16 * 2 / 5 + 153) as u8,
            (col.0[1] as u16 * 2 / 5 + 153) as u8,
            (col.0[2] as u16 * 2 / 5 + 153) as u8,
        ]);
        for w in v.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (xa, xb) = (xpix(a.generation), xpix(b.generation));
            c.line(xa, fy(a.mean_f), xb, fy(b.mean_f), faint);
            c.line(xa, fy(a.best_f), xb, fy(b.best_f), col);
            c.line(xa, fy(a.best_f) + 1, xb, fy(b.best_f) + 1, col);
            c.line(xa, zy(a.z_s), xb, zy(b.z_s), col);
            c.line(xa, zy(a.z_s) + 1, xb, zy(b.z_s) + 1, col);
            // Dotted Z_U.
            let n = (xb - xa).max(1);
            for k in (0..=n).step_by(4) {
                let t = k as f64 / n as f64;
                let z = a.z_u + t * (b.z_u - a.z_u);
                c.rect(xa + k, zy(z), xa + k + 1, zy(z) + 1, col);
            }
        }
    }
    c.save(path)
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
    for w in crate::plan::LTL_WORLDS {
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
    fn nice_steps() {
        assert_eq!(nice_step(4000.0, 6.0), 500.0);
        assert_eq!(nice_step(100.0, 6.0), 20.0);
        assert_eq!(nice_step(0.0, 6.0), 1.0);
    }

    #[test]
    fn text_draws_pixels() {
        let mut c = Canvas::new(40, 20);
        c.text(1, 1, "SIE", BLACK);
        let dark = c.img.pixels().filter(|p| **p == BLACK).count();
        // S has 7 lit cells, I 9, E 10; each is 2 × 2 px.
        assert_eq!(dark, (7 + 9 + 10) * 4);
    }
}
