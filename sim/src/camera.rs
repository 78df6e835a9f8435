//! The camera model (paper §4.2: a 15×3 image over 0.3 rad, read only when no obstacle is
//! near): a pinhole camera `camera_x` ahead of the centre at `camera_height`, one ray per
//! column against the statics and the other robots, each row coloured by whether its
//! elevation meets the floor, the hit object (up to its height) or the sky. In a flat world
//! every row shares the column's scan line, so a 15×3 image costs 15 rays. Only shapes whose
//! bounding circle meets the view wedge are tested, nearest first, and a column stops at
//! the first shape that cannot beat its hit.

use crate::config::SimConfig;
use crate::epuck::{BODY_RADIUS, EPUCK_COLOUR, rgb565};
use crate::geom::{V2, ray_circle};
use crate::scene::Scene;

/// The camera's reused buffers and caches.
#[derive(Debug, Clone, Default)]
pub(crate) struct Camera {
    /// `(width, fov bits, column directions)`.
    dirs: (u16, u32, Vec<V2>),
    /// `(width, height, fov bits, (slope, floor distance) per row)`.
    rows: (u16, u16, u32, Vec<(f64, f64)>),
    /// Candidate shapes `(lower bound on the distance, static index)`.
    cand: Vec<(f64, u32)>,
    /// `(fov bits, left edge, right edge)`: the view wedge's edges as unit vectors.
    edges: (Option<u32>, V2, V2),
}

impl Camera {
    /// The column directions (camera frame) for `width` columns over `fov`, cached.
    fn dirs(&mut self, width: u16, fov: f32) -> Vec<V2> {
        let key = (width, fov.to_bits());
        if (self.dirs.0, self.dirs.1) != key {
            let t = (f64::from(fov) / 2.0).tan();
            let dirs = (0..width)
                .map(|i| {
                    // Column 0 is the left edge: positive angles (counter-clockwise).
                    let ndc = 1.0 - (2.0 * f64::from(i) + 1.0) / f64::from(width);
                    V2::from_angle((ndc * t).atan())
                })
                .collect();
            self.dirs = (width, fov.to_bits(), dirs);
        }
        std::mem::take(&mut self.dirs.2)
    }

    /// A `width × height` RGB565 image of `scene` seen by robot 0's camera over `fov`.
    pub(crate) fn image(
        &mut self,
        scene: &Scene,
        cfg: &SimConfig,
        floor: u16,
        sky: u16,
        (width, height, fov): (u16, u16, f32),
    ) -> Vec<u16> {
        let n = usize::from(width) * usize::from(height);
        if n == 0 {
            return Vec::new();
        }
        let dirs = self.dirs(width, fov);
        let rb = &scene.robots[0];
        let (p, h) = (rb.p, rb.h);
        let o = p + h * cfg.camera_x;
        let half = f64::from(fov) / 2.0;
        // Cull to the view wedge (conservative, with each shape's bounding circle).
        let mut cand = std::mem::take(&mut self.cand);
        cand.clear();
        let wedge = half < 1.5;
        if self.edges.0 != Some(fov.to_bits()) {
            self.edges = (
                Some(fov.to_bits()),
                V2::from_angle(half),
                V2::from_angle(-half),
            );
        }
        let nl = self.edges.1.rot(h).perp(); // inward normal of the left edge is -perp
        let nr = self.edges.2.rot(h).perp();
        for (k, s) in scene.statics.iter().enumerate() {
            if !(s.visible && s.active) {
                continue;
            }
            let rel = s.bc - o;
            if wedge && (rel.dot(h) < -s.br || rel.dot(nl) > s.br || rel.dot(nr) < -s.br) {
                continue;
            }
            cand.push((s.geom.signed_distance(o).max(0.0), k as u32));
        }
        // Nearest first, so each column stops at the first shape that cannot beat its hit.
        cand.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let range = cfg.camera_range;
        let rkey = (width, height, fov.to_bits());
        if (self.rows.0, self.rows.1, self.rows.2) != rkey {
            // Elevation slope of each row's centre (pinhole, square pixels).
            let tanv = half.tan() * f64::from(height) / f64::from(width);
            let cam_h = cfg.camera_height;
            let slopes = (0..height)
                .map(|r| {
                    let slope = (1.0 - (2.0 * f64::from(r) + 1.0) / f64::from(height)) * tanv;
                    // Forward distance at which this row meets the floor.
                    let floor_at = if slope < 0.0 {
                        cam_h / -slope
                    } else {
                        f64::INFINITY
                    };
                    (slope, floor_at)
                })
                .collect();
            self.rows = (width, height, fov.to_bits(), slopes);
        }
        let slopes = std::mem::take(&mut self.rows.3);
        let cam_h = cfg.camera_height;
        let mut img = vec![0u16; n];
        for (c, d) in dirs.iter().enumerate() {
            let u = d.rot(h);
            let mut best = range;
            let mut hit: Option<(u16, f64)> = None;
            for &(dmin, k) in &cand {
                if dmin >= best {
                    break;
                }
                let s = &scene.statics[k as usize];
                // A column whose line passes beside the shape's bounding circle cannot hit
                // it (conservative by a nanometre, so the hits are the same).
                if (s.bc - o).cross(u).abs() > s.br + 1e-9 {
                    continue;
                }
                if let Some(t) = s.geom.ray(o, u, best) {
                    best = t;
                    hit = Some((s.colour565, s.height));
                }
            }
            for q in &scene.robots[1..] {
                if let Some(t) = ray_circle(o, u, q.p, BODY_RADIUS)
                    && t < best
                {
                    best = t;
                    hit = Some((rgb565(EPUCK_COLOUR), 0.05));
                }
            }
            let fwd = best * d.x;
            for (row, &(slope, floor_at)) in slopes.iter().enumerate() {
                let px = if floor_at < fwd {
                    floor
                } else {
                    match hit {
                        Some((col, ht)) if cam_h + fwd * slope <= ht => col,
                        _ if slope < 0.0 => floor,
                        _ => sky,
                    }
                };
                img[row * usize::from(width) + c] = px;
            }
        }
        self.cand = cand;
        self.dirs.2 = dirs;
        self.rows.3 = slopes;
        img
    }
}
