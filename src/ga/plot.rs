//! The convergence plot: best and mean absolute fitness (top panel) and the diversity scores
//! `Z_U`, `Z_S` (bottom panel) per generation, drawn with the `image` crate and a built-in
//! 3 × 5 pixel font (no font files needed).

use std::path::Path;

use image::{ImageFormat, Rgb, RgbImage};

use super::GaError;
use super::engine::GenerationRecord;

const W: u32 = 900;
const H: u32 = 620;
const LEFT: i32 = 70;
const RIGHT: i32 = 20;
const SCALE: i32 = 2; // font pixel size

/// Colour of the best fitness line.
pub const BEST: Rgb<u8> = Rgb([200, 30, 30]);
/// Colour of the mean fitness line.
pub const MEAN: Rgb<u8> = Rgb([30, 80, 200]);
/// Colour of the assessed robots' fitness (the convergence test's `f`).
pub const ASSESSED: Rgb<u8> = Rgb([120, 120, 120]);
/// Colour of `Z_U`.
pub const ZU: Rgb<u8> = Rgb([20, 150, 60]);
/// Colour of `Z_S`.
pub const ZS: Rgb<u8> = Rgb([230, 130, 0]);
const AXIS: Rgb<u8> = Rgb([0, 0, 0]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);

/// 3 × 5 glyphs, one row per entry, bit 2 = left column.
fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_uppercase() {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [7, 4, 4, 4, 7],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [7, 4, 5, 5, 7],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'J' => [1, 1, 1, 5, 7],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [7, 5, 5, 5, 7],
        'P' => [7, 5, 7, 4, 4],
        'Q' => [7, 5, 5, 7, 1],
        'R' => [6, 5, 6, 5, 5],
        'S' => [7, 4, 7, 1, 7],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 7, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        'Z' => [7, 1, 2, 4, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        '+' => [0, 2, 7, 2, 0],
        '_' => [0, 0, 0, 0, 7],
        '=' => [0, 7, 0, 7, 0],
        '/' => [1, 1, 2, 4, 4],
        ':' => [0, 2, 0, 2, 0],
        '(' => [1, 2, 2, 2, 1],
        ')' => [4, 2, 2, 2, 4],
        ',' => [0, 0, 0, 2, 4],
        '%' => [5, 1, 2, 4, 5],
        _ => [0; 5],
    }
}

fn put(img: &mut RgbImage, x: i32, y: i32, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn text(img: &mut RgbImage, x: i32, y: i32, s: &str, c: Rgb<u8>) {
    for (k, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        let ox = x + k as i32 * 4 * SCALE;
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dy in 0..SCALE {
                        for dx in 0..SCALE {
                            put(img, ox + col * SCALE + dx, y + row as i32 * SCALE + dy, c);
                        }
                    }
                }
            }
        }
    }
}

fn text_width(s: &str) -> i32 {
    s.chars().count() as i32 * 4 * SCALE
}

fn line(img: &mut RgbImage, (x0, y0): (i32, i32), (x1, y1): (i32, i32), c: Rgb<u8>) {
    // Bresenham, drawn 2 px thick.
    let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
    let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
    let (mut x, mut y, mut err) = (x0, y0, dx + dy);
    loop {
        put(img, x, y, c);
        put(img, x, y + 1, c);
        put(img, x + 1, y, c);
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

/// A "nice" axis maximum ≥ `v` and its tick step.
fn nice_max(v: f64) -> (f64, f64) {
    let v = if v.is_finite() && v > 0.0 { v } else { 1.0 };
    let mag = 10f64.powf(v.log10().floor());
    for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
        if m * mag >= v {
            let step = m * mag / 5.0;
            return (m * mag, step);
        }
    }
    (10.0 * mag, 2.0 * mag)
}

fn fmt_tick(v: f64) -> String {
    if v.fract().abs() < 1e-9 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

struct Panel {
    top: i32,
    bottom: i32,
    ymax: f64,
    n: usize,
}

impl Panel {
    fn x(&self, g: usize) -> i32 {
        let span = (W as i32 - LEFT - RIGHT) as f64;
        LEFT + (g as f64 / (self.n.max(2) - 1) as f64 * span).round() as i32
    }
    fn y(&self, v: f64) -> i32 {
        let v = v.clamp(0.0, self.ymax);
        self.bottom - (v / self.ymax * f64::from(self.bottom - self.top)).round() as i32
    }
}

fn draw_panel(img: &mut RgbImage, p: &Panel, step: f64, label: &str, series: &[(&[f64], Rgb<u8>)]) {
    // Grid and y ticks.
    let mut v = 0.0;
    while v <= p.ymax + 1e-9 {
        let y = p.y(v);
        for x in LEFT..(W as i32 - RIGHT) {
            put(img, x, y, GRID);
        }
        let t = fmt_tick(v);
        text(img, LEFT - 6 - text_width(&t), y - 5, &t, AXIS);
        v += step;
    }
    // x ticks every few generations.
    let every = (p.n / 10).max(1);
    for g in (0..p.n).step_by(every) {
        let x = p.x(g);
        for y in p.top..p.bottom {
            put(img, x, y, GRID);
        }
        let t = g.to_string();
        text(img, x - text_width(&t) / 2, p.bottom + 6, &t, AXIS);
    }
    // Axes.
    for x in LEFT..(W as i32 - RIGHT) {
        put(img, x, p.bottom, AXIS);
    }
    for y in p.top..=p.bottom {
        put(img, LEFT, y, AXIS);
    }
    text(img, LEFT + 8, p.top - 16, label, AXIS);
    for (values, colour) in series {
        for (g, w) in values.windows(2).enumerate() {
            line(img, (p.x(g), p.y(w[0])), (p.x(g + 1), p.y(w[1])), *colour);
        }
        if values.len() == 1 {
            let (x, y) = (p.x(0), p.y(values[0]));
            line(img, (x - 3, y), (x + 3, y), *colour);
        }
    }
}

/// Draw the convergence plot of a run's history. `title` is printed on top (in capitals).
pub fn convergence_image(history: &[GenerationRecord], title: &str) -> RgbImage {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let n = history.len();
    let best: Vec<f64> = history.iter().map(|r| r.best.f).collect();
    let mean: Vec<f64> = history.iter().map(|r| r.mean_f).collect();
    let assessed: Vec<f64> = history.iter().map(|r| r.assessed.f).collect();
    let zu: Vec<f64> = history.iter().map(|r| r.z_u).collect();
    let zs: Vec<f64> = history.iter().map(|r| r.z_s).collect();

    text(&mut img, LEFT, 10, title, AXIS);
    let fmax = mean
        .iter()
        .chain(&best)
        .chain(&assessed)
        .fold(0.0f64, |m, v| m.max(*v));
    let (ymax, step) = nice_max(fmax);
    let top = Panel {
        top: 60,
        bottom: 360,
        ymax,
        n,
    };
    draw_panel(
        &mut img,
        &top,
        step,
        "FITNESS F = T + C",
        &[(&mean, MEAN), (&assessed, ASSESSED), (&best, BEST)],
    );
    let zmax = zu.iter().chain(&zs).fold(1.2f64, |m, v| m.max(*v));
    let (zmax, zstep) = if zmax <= 1.2 {
        (1.2, 0.2)
    } else {
        nice_max(zmax)
    };
    let bottom = Panel {
        top: 420,
        bottom: 580,
        ymax: zmax,
        n,
    };
    draw_panel(
        &mut img,
        &bottom,
        zstep,
        "DIVERSITY (EQ 13)",
        &[(&zu, ZU), (&zs, ZS)],
    );
    text(&mut img, W as i32 / 2 - 40, 600, "GENERATION", AXIS);

    // Legend.
    let legend = [
        ("BEST", BEST),
        ("MEAN", MEAN),
        ("ASSESSED", ASSESSED),
        ("Z_U", ZU),
        ("Z_S", ZS),
    ];
    let mut x = W as i32 - RIGHT - 470;
    for (name, colour) in legend {
        line(&mut img, (x, 36), (x + 20, 36), colour);
        text(&mut img, x + 26, 31, name, colour);
        x += 34 + text_width(name) + 14;
    }
    img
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
    let img = convergence_image(history, title);
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), ImageFormat::Png)
        .map_err(|e| err(e.to_string()))?;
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
        let img = convergence_image(&h, "WORLD1 5X10 SEED 42");
        let count = |c: Rgb<u8>| img.pixels().filter(|p| **p == c).count();
        for c in [BEST, MEAN, ASSESSED, ZU, ZS] {
            assert!(count(c) > 100, "{c:?}: {}", count(c));
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.png");
        write_convergence_png(&path, &h, "X").unwrap();
        let back = image::open(&path).unwrap();
        assert_eq!(back.width(), W);
        // One generation only still draws.
        let _ = convergence_image(&h[..1], "ONE");
        let _ = convergence_image(&[], "NONE");
    }
}
