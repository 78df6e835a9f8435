//! Pictures for people: a top view of the world with the run's trajectory, the start, the
//! target, the finish line, wanderers and collision points, as an RGB image / PNG bytes.
//!
//! Legend: light walls, brown obstacles, blue markers / target, dashed brown open doors
//! (solid when closed), a red–white finish line, the trajectory in orange, the start as a green
//! disc, the final pose as a dark disc with a heading tick, wanderers as green-grey discs,
//! physical contacts as red rings and IR collisions (Vmax ≥ 2400) as magenta crosses.
//! [`render_figure`] frames the picture with axes in metres, a scale bar and that legend.

use image::{Rgb, RgbImage};

use crate::epuck::BODY_RADIUS;
use crate::geom::{Geom, V2};
use crate::scene::StaticKind;
use crate::sim::Sim;

/// Picture options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Pixels per metre.
    pub px_per_m: f64,
    /// Border around the world (m).
    pub margin: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            px_per_m: 400.0,
            margin: 0.05,
        }
    }
}

struct Canvas {
    img: RgbImage,
    ox: f64,
    oy: f64,
    k: f64,
}

impl Canvas {
    fn to_px(&self, p: V2) -> (f64, f64) {
        (
            (p.x - self.ox) * self.k,
            f64::from(self.img.height()) - (p.y - self.oy) * self.k,
        )
    }
    fn to_world(&self, x: u32, y: u32) -> V2 {
        V2::new(
            (f64::from(x) + 0.5) / self.k + self.ox,
            (f64::from(self.img.height()) - f64::from(y) - 0.5) / self.k + self.oy,
        )
    }
    /// Fill every pixel whose world point satisfies `inside`, within a world-space bounding box.
    fn fill(&mut self, lo: V2, hi: V2, colour: [u8; 3], inside: impl Fn(V2) -> bool) {
        let (x0, y1) = self.to_px(lo);
        let (x1, y0) = self.to_px(hi);
        let (w, h) = (self.img.width(), self.img.height());
        let cl = |v: f64, m: u32| (v.floor().max(0.0) as u32).min(m);
        for y in cl(y0 - 1.0, h)..cl(y1 + 1.0, h) {
            for x in cl(x0 - 1.0, w)..cl(x1 + 1.0, w) {
                if inside(self.to_world(x, y)) {
                    self.img.put_pixel(x, y, Rgb(colour));
                }
            }
        }
    }
    fn segment(&mut self, a: V2, b: V2, half_width: f64, colour: [u8; 3]) {
        let m = V2::new(half_width, half_width);
        let lo = V2::new(a.x.min(b.x), a.y.min(b.y)) - m;
        let hi = V2::new(a.x.max(b.x), a.y.max(b.y)) + m;
        self.fill(lo, hi, colour, |p| {
            (p - crate::geom::closest_on_segment(p, a, b)).norm() <= half_width
        });
    }
    fn disc(&mut self, c: V2, r: f64, colour: [u8; 3]) {
        let m = V2::new(r, r);
        self.fill(c - m, c + m, colour, |p| (p - c).norm() <= r);
    }
    fn ring(&mut self, c: V2, r: f64, w: f64, colour: [u8; 3]) {
        let m = V2::new(r + w, r + w);
        self.fill(c - m, c + m, colour, |p| ((p - c).norm() - r).abs() <= w);
    }
    fn geom(&mut self, g: &Geom, colour: [u8; 3], line: f64) {
        match *g {
            Geom::Segment { a, b } => self.segment(a, b, line, colour),
            Geom::Circle { c, r } => self.disc(c, r, colour),
            Geom::Box { c, half, .. } => {
                let r = half.norm();
                let m = V2::new(r, r);
                self.fill(c - m, c + m, colour, |p| g.signed_distance(p) <= 0.0);
            }
        }
    }
}

/// Draw the world of `sim` with its current run's trajectory.
pub fn render(sim: &Sim, opts: &RenderOptions) -> RgbImage {
    let b = sim.world().bounds();
    let k = opts.px_per_m.max(10.0);
    let (ox, oy) = (b.min[0] - opts.margin, b.min[1] - opts.margin);
    let w = ((b.max[0] - b.min[0] + 2.0 * opts.margin) * k)
        .ceil()
        .clamp(1.0, 8000.0) as u32;
    let h = ((b.max[1] - b.min[1] + 2.0 * opts.margin) * k)
        .ceil()
        .clamp(1.0, 8000.0) as u32;
    let floor = sim.world().floor_colour.map(|c| 255 - (255 - c) / 3);
    let mut cv = Canvas {
        img: RgbImage::from_pixel(w, h, Rgb([255, 255, 255])),
        ox,
        oy,
        k,
    };
    for room in &sim.world().rooms {
        let (lo, hi) = (V2::from_arr(room.min), V2::from_arr(room.max));
        cv.fill(lo, hi, floor, |p| {
            p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y
        });
    }
    let line = 2.5 / k;
    if let Some(f) = &sim.world().finish {
        let (a, bb) = (V2::from_arr(f.a), V2::from_arr(f.b));
        let len = (bb - a).norm();
        let n = (len / 0.04).ceil().max(1.0) as usize;
        for i in 0..n {
            let s0 = a + (bb - a) * (i as f64 / n as f64);
            let s1 = a + (bb - a) * ((i as f64 + 1.0) / n as f64);
            let c = if i % 2 == 0 {
                [220, 30, 30]
            } else {
                [255, 255, 255]
            };
            cv.segment(s0, s1, 0.01, c);
        }
    }
    for s in sim.statics() {
        match s.kind {
            StaticKind::Door => {
                if let Geom::Segment { a, b: bb } = s.geom {
                    if s.active {
                        cv.segment(a, bb, line * 1.5, [120, 70, 30]);
                    } else {
                        let n = 6;
                        for i in (0..n).step_by(2) {
                            let s0 = a + (bb - a) * (i as f64 / n as f64);
                            let s1 = a + (bb - a) * ((i as f64 + 1.0) / n as f64);
                            cv.segment(s0, s1, line * 0.6, [160, 110, 60]);
                        }
                    }
                }
            }
            StaticKind::Wall => cv.geom(&s.geom, s.colour.map(|c| c / 3), line),
            _ => cv.geom(&s.geom, s.colour, line * 1.5),
        }
    }
    // Trajectory.
    let tr = sim.trajectory();
    for p in tr.points.windows(2) {
        let a = V2::new(p[0].x, p[0].y);
        let bb = V2::new(p[1].x, p[1].y);
        cv.segment(a, bb, 1.5 / k, [255, 140, 0]);
    }
    let start = V2::new(tr.start.x, tr.start.y);
    cv.ring(start, BODY_RADIUS, 1.5 / k, [0, 150, 0]);
    cv.disc(start, BODY_RADIUS * 0.4, [0, 150, 0]);
    for q in sim.wanderer_poses() {
        let c = V2::new(q.x, q.y);
        cv.disc(c, BODY_RADIUS, [130, 160, 130]);
        cv.segment(
            c,
            c + V2::from_angle(q.heading) * BODY_RADIUS,
            1.5 / k,
            [40, 60, 40],
        );
    }
    let pose = sim.pose();
    let c = V2::new(pose.x, pose.y);
    cv.disc(c, BODY_RADIUS, [50, 50, 50]);
    cv.segment(
        c,
        c + V2::from_angle(pose.heading) * BODY_RADIUS,
        2.0 / k,
        [255, 255, 255],
    );
    for p in &tr.contacts {
        cv.ring(V2::from_arr(*p), 0.012, 1.5 / k, [230, 0, 0]);
    }
    for p in &tr.ir_collisions {
        let c = V2::from_arr(*p);
        let d = 0.01;
        cv.segment(c - V2::new(d, d), c + V2::new(d, d), 1.2 / k, [200, 0, 200]);
        cv.segment(
            c - V2::new(d, -d),
            c + V2::new(d, -d),
            1.2 / k,
            [200, 0, 200],
        );
    }
    cv.img
}

/// [`render`] framed for people ([`epuck_plot::map_figure`]): a title, axes in metres, a
/// scale bar and a legend of what the picture shows (only the items present).
pub fn render_figure(
    sim: &Sim,
    opts: &RenderOptions,
    title: &str,
) -> Result<RgbImage, epuck_plot::FigureError> {
    use epuck_plot::{MapLegend, Mark, RGBColor};
    let trajectory = [MapLegend {
        label: "trajectory".to_owned(),
        colour: RGBColor(255, 140, 0),
        mark: Mark::Line,
    }];
    render_figure_with(sim, opts, &render(sim, opts), title, &trajectory)
}

/// Frame `raster` — [`render`] of `sim` with `opts`, possibly drawn over (e.g. a trajectory
/// coloured by what a controller did) — like [`render_figure`]: the world's legend items,
/// then `trajectory` (what the drawing over it means), then the trajectory's marks.
pub fn render_figure_with(
    sim: &Sim,
    opts: &RenderOptions,
    raster: &RgbImage,
    title: &str,
    trajectory: &[epuck_plot::MapLegend],
) -> Result<RgbImage, epuck_plot::FigureError> {
    use epuck_plot::{MapLegend, Mark, RGBColor};
    let b = sim.world().bounds();
    let k = opts.px_per_m.max(10.0);
    let (ox, oy) = (b.min[0] - opts.margin, b.min[1] - opts.margin);
    let x = (ox, ox + f64::from(raster.width()) / k);
    let y = (oy, oy + f64::from(raster.height()) / k);
    let rgb = |c: [u8; 3]| RGBColor(c[0], c[1], c[2]);
    let mut legend = Vec::new();
    let mut item = |label: &str, colour: [u8; 3], mark: Mark| {
        legend.push(MapLegend {
            label: label.to_owned(),
            colour: rgb(colour),
            mark,
        });
    };
    let first = |kind: StaticKind| sim.statics().iter().find(|s| s.kind == kind);
    if let Some(s) = first(StaticKind::Wall) {
        item("wall", s.colour.map(|c| c / 3), Mark::Line);
    }
    if let Some(s) = first(StaticKind::Obstacle) {
        item("obstacle", s.colour, Mark::Patch);
    }
    if let Some(s) = first(StaticKind::Marker) {
        item("blue marker", s.colour, Mark::Line);
    }
    if let Some(s) = first(StaticKind::Target) {
        item("target", s.colour, Mark::Patch);
    }
    if first(StaticKind::Door).is_some() {
        item("door (dashed: open)", [120, 70, 30], Mark::Line);
    }
    if sim.world().finish.is_some() {
        item("finish line", [220, 30, 30], Mark::Line);
    }
    legend.extend(trajectory.iter().cloned());
    let mut item = |label: &str, colour: [u8; 3], mark: Mark| {
        legend.push(MapLegend {
            label: label.to_owned(),
            colour: rgb(colour),
            mark,
        });
    };
    item("start", [0, 150, 0], Mark::Ring);
    item("robot at the end", [50, 50, 50], Mark::Disc);
    if !sim.wanderer_poses().is_empty() {
        item("wandering e-puck", [130, 160, 130], Mark::Disc);
    }
    let tr = sim.trajectory();
    if !tr.contacts.is_empty() {
        item("physical contact", [230, 0, 0], Mark::Ring);
    }
    if !tr.ir_collisions.is_empty() {
        item("IR collision", [200, 0, 200], Mark::Cross);
    }
    epuck_plot::map_figure(raster, x, y, title, &legend)
}

/// Encode an image as PNG bytes.
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>, image::ImageError> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::World;

    #[test]
    fn renders_every_world() {
        for name in crate::BUILTIN_NAMES {
            let w = World::builtin(name).unwrap_or_else(|e| panic!("{e}"));
            let sim = Sim::new(&w, 1);
            let img = render(
                &sim,
                &RenderOptions {
                    px_per_m: 50.0,
                    margin: 0.05,
                },
            );
            assert!(img.width() > 10 && img.height() > 10);
            let png = encode_png(&img).unwrap_or_default();
            assert!(png.starts_with(b"\x89PNG"), "{name}");
            let fig = render_figure(
                &sim,
                &RenderOptions {
                    px_per_m: 50.0,
                    margin: 0.05,
                },
                name,
            )
            .unwrap();
            assert!(
                fig.width() > img.width() + 200,
                "axes and legend around the raster"
            );
        }
    }
}
