//! The camera model (paper §4.2: a 15×3 image over 0.3 rad, read only when no obstacle is
//! near): a pinhole camera `camera_x` ahead of the centre at `camera_height`, one ray per
//! column against the statics and the other robots, each row coloured by whether its
//! elevation meets the floor, the hit object (up to its height) or the sky. In a flat world
//! every row shares the column's scan line, so a 15×3 image costs 15 rays. Only shapes whose
//! bounding circle meets the view wedge are tested, nearest first, each against all columns
//! at once (its ray-independent terms computed once, [`crate::geom::FromOrigin`]); a column
//! skips every shape from the first that cannot beat its hit.

use crate::config::SimConfig;
use crate::epuck::{BODY_RADIUS, EPUCK_COLOUR, rgb565};
use crate::geom::{FromOrigin, V2, ray_circle};
use crate::scene::Scene;

/// The camera's reused buffers and caches.
#[derive(Debug, Clone, Default)]
pub(crate) struct Camera {
    /// `(width, fov bits, column directions)`.
    dirs: (u16, u32, Vec<V2>),
    /// `(width, height, fov bits, (slope, floor distance) per row)`.
    rows: (u16, u16, u32, Vec<(f64, f64)>),
    /// Candidate shapes `(lower bound on the distance as a [`total_key`], static index)`,
    /// nearest first.
    cand: Vec<(i64, u32)>,
    /// `(fov bits, left edge, right edge)`: the view wedge's edges as unit vectors.
    edges: (Option<u32>, V2, V2),
    /// The columns of the image being taken.
    cols: Vec<Column>,
}

/// One image column's ray in the world frame and its nearest hit.
#[derive(Debug, Clone, Copy)]
struct Column {
    /// Direction.
    u: V2,
    /// Distance to the nearest hit (the range if none).
    best: f64,
    /// The hit's colour (0 without a hit).
    colour: u16,
    /// The hit's height (-∞ without a hit, so that no row sees it).
    height: f64,
}

/// The view bounds are tested against the wedge this many at a time.
const WEDGE_BLOCK: usize = 32;

/// `x` as an integer in [`f64::total_cmp`]'s order (sorting by it is the same sort, with
/// cheaper comparisons); [`from_total_key`] undoes it.
fn total_key(x: f64) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

/// The `f64` of a [`total_key`] (the map is its own inverse).
fn from_total_key(key: i64) -> f64 {
    f64::from_bits((key ^ (((key >> 63) as u64) >> 1) as i64) as u64)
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

    /// The active visible statics whose bounding circle meets the view wedge from `o`
    /// (heading `h`, half-angle `half`; conservative), into `self.cand` nearest first.
    fn gather(&mut self, scene: &Scene, o: V2, h: V2, (half, fov_bits): (f64, u32)) {
        let wedge = half < 1.5;
        if self.edges.0 != Some(fov_bits) {
            self.edges = (Some(fov_bits), V2::from_angle(half), V2::from_angle(-half));
        }
        let nl = self.edges.1.rot(h).perp(); // inward normal of the left edge is -perp
        let nr = self.edges.2.rot(h).perp();
        // Branch-free (`|`, not `||`): the same answer without a jump per edge.
        let outside = |c: V2, r: f64| {
            let rel = c - o;
            wedge & ((rel.dot(h) < -r) | (rel.dot(nl) > r) | (rel.dot(nr) < -r))
        };
        let cand = &mut self.cand;
        cand.clear();
        // First the shapes in the wedge, then their distances in a loop of their own (no
        // jump depends on a distance there, so the divisions and roots of successive shapes
        // overlap), then sorted nearest first, ties by index (the order does not depend on
        // the order the shapes are found in), so the columns meet the shapes nearest first.
        // There are a handful.
        // The wedge test a block at a time into flags (a loop over plain arrays without
        // jumps), then the candidates from the flags.
        let view = &scene.view;
        let mut start = 0;
        while start < view.k.len() {
            let end = (start + WEDGE_BLOCK).min(view.k.len());
            let mut out = [false; WEDGE_BLOCK];
            let bounds = (view.x[start..end].iter())
                .zip(&view.y[start..end])
                .zip(&view.r[start..end]);
            for (flag, ((&x, &y), &r)) in out.iter_mut().zip(bounds) {
                *flag = outside(V2::new(x, y), r);
            }
            for (&flag, &k) in out.iter().zip(&view.k[start..end]) {
                if !flag && scene.statics[k as usize].active {
                    cand.push((0, k));
                }
            }
            start = end;
        }
        for &k in &scene.movers {
            let s = &scene.statics[k];
            if s.visible && s.active && !outside(s.bc, s.br) {
                cand.push((0, k as u32));
            }
        }
        for item in cand.iter_mut() {
            let s = &scene.statics[item.1 as usize];
            item.0 = total_key(s.geom.signed_distance(o).max(0.0));
        }
        // The keys are unique (the index breaks ties), so any sort gives this order.
        cand.sort_unstable();
    }

    /// Cast the columns `dirs` (camera frame) from `o` with heading `h` against the
    /// candidates, into `self.cols`.
    ///
    /// Shape by shape, nearest first, against every column: a column skips a shape that
    /// cannot beat its hit, which is exactly where a column-by-column scan of the sorted
    /// shapes would stop (the order is by distance and a column's best only falls), and
    /// once no column can be beaten the remaining shapes are skipped by all.
    fn cast(&mut self, scene: &Scene, o: V2, h: V2, dirs: &[V2], range: f64) {
        let cols = &mut self.cols;
        cols.clear();
        cols.extend(dirs.iter().map(|d| Column {
            u: d.rot(h),
            best: range,
            colour: 0,
            height: f64::NEG_INFINITY,
        }));
        let mut worst = range;
        for &(key, k) in &self.cand {
            let dmin = from_total_key(key);
            if dmin >= worst {
                break;
            }
            let s = &scene.statics[k as usize];
            let rel = s.bc - o;
            // A column whose line passes beside the shape's bounding circle cannot hit it
            // (conservative by a nanometre, so the hits are the same).
            let reach = s.br + 1e-9;
            let from: FromOrigin = s.geom.from_origin(o);
            let hit = (s.colour565, s.height);
            // One loop per shape kind, so the cast's kind is not dispatched per column.
            let hit_any = match from {
                FromOrigin::Segment { .. } => lower_cols(cols, dmin, rel, reach, hit, &from),
                FromOrigin::Circle { .. } => lower_cols(cols, dmin, rel, reach, hit, &from),
                FromOrigin::Box { .. } => lower_cols(cols, dmin, rel, reach, hit, &from),
            };
            if hit_any {
                worst = cols.iter().fold(f64::NEG_INFINITY, |m, c| m.max(c.best));
            }
        }
        // The other robots hide what is behind them.
        for col in cols.iter_mut() {
            for q in &scene.robots[1..] {
                if let Some(t) = ray_circle(o, col.u, q.p, BODY_RADIUS)
                    && t < col.best
                {
                    col.best = t;
                    col.colour = rgb565(EPUCK_COLOUR);
                    col.height = 0.05;
                }
            }
        }
    }

    /// A `width × height` RGB565 image of `scene` seen by robot 0's camera over `fov`, into
    /// `out` (cleared first; its allocation is reused).
    pub(crate) fn image(
        &mut self,
        scene: &Scene,
        cfg: &SimConfig,
        floor: u16,
        sky: u16,
        (width, height, fov): (u16, u16, f32),
        out: &mut Vec<u16>,
    ) {
        out.clear();
        let n = usize::from(width) * usize::from(height);
        if n == 0 {
            return;
        }
        let dirs = self.dirs(width, fov);
        let rb = &scene.robots[0];
        let (p, h) = (rb.p, rb.h);
        let o = p + h * cfg.camera_x;
        let half = f64::from(fov) / 2.0;
        self.gather(scene, o, h, (half, fov.to_bits()));
        self.cast(scene, o, h, &dirs, cfg.camera_range);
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
        let cam_h = cfg.camera_height;
        // Per column: the forward distance of the hit, its colour and height (-∞ without a
        // hit, so that no row sees it).
        for (col, d) in self.cols.iter_mut().zip(&dirs) {
            col.best *= d.x;
        }
        out.reserve(n);
        for &(slope, floor_at) in &self.rows.3 {
            // What a row sees where neither the floor before the hit nor the hit is.
            let beyond = if slope < 0.0 { floor } else { sky };
            out.extend(self.cols.iter().map(|col| {
                let fwd = col.best;
                if floor_at < fwd {
                    floor
                } else if cam_h + fwd * slope <= col.height {
                    col.colour
                } else {
                    beyond
                }
            }));
        }
        self.dirs.2 = dirs;
    }
}

/// Lower every column of `cols` that the shape `from` hits nearer than its best to that hit,
/// with the shape's `(colour, height)`; whether any was. A column is skipped when the
/// shape's lower bound `dmin` cannot beat its best, or when its line passes beside the
/// shape's bounding circle (centre `rel` from the origin, radius `reach`).
#[inline(always)]
fn lower_cols(
    cols: &mut [Column],
    dmin: f64,
    rel: V2,
    reach: f64,
    (colour, height): (u16, f64),
    from: &FromOrigin,
) -> bool {
    let mut hit_any = false;
    for col in cols.iter_mut() {
        if dmin >= col.best || rel.cross(col.u).abs() > reach {
            continue;
        }
        if let Some(t) = from.ray(col.u, col.best) {
            col.best = t;
            col.colour = colour;
            col.height = height;
            hit_any = true;
        }
    }
    hit_any
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::Physics;
    use crate::scene::{Robot, fixed_statics};
    use crate::world::World;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The candidates are exactly the active visible statics whose bounding circle a plain
    /// scan finds in the wedge (more of them than one block of the test), nearest first.
    #[test]
    fn candidates_are_a_plain_scan_of_the_wedge() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for name in ["world1", "world2"] {
            let world = World::builtin(name).expect("a built-in world");
            let mut scene = Scene {
                statics: fixed_statics(&world, Physics::Kinematic).0,
                robots: vec![Robot::new(V2::default(), 0.0)],
                ..Scene::default()
            };
            // Some doors closed, some open.
            for s in scene.statics.iter_mut().step_by(3) {
                s.active = !s.active;
            }
            scene.index_statics();
            assert!(scene.view.k.len() > WEDGE_BLOCK, "{name}");
            let mut cam = Camera::default();
            for _ in 0..2000 {
                let o = V2::new(rng.random_range(-0.5..3.5), rng.random_range(-0.5..1.5));
                let h = V2::from_angle(rng.random_range(-3.2..3.2));
                let half = rng.random_range(0.05..1.6);
                cam.edges.0 = None;
                cam.gather(&scene, o, h, (half, half.to_bits() as u32));
                let (l, r) = (V2::from_angle(half), V2::from_angle(-half));
                let (nl, nr) = (l.rot(h).perp(), r.rot(h).perp());
                let mut want: Vec<(i64, u32)> = (scene.statics.iter().enumerate())
                    .filter(|(_, s)| {
                        let rel = s.bc - o;
                        let (r, c) = (s.br, half < 1.5);
                        let out = c && (rel.dot(h) < -r || rel.dot(nl) > r || rel.dot(nr) < -r);
                        s.visible && s.active && !s.moving && !out
                    })
                    .map(|(k, s)| (total_key(s.geom.signed_distance(o).max(0.0)), k as u32))
                    .collect();
                want.sort();
                assert_eq!(cam.cand, want, "{name} {o:?} {h:?} {half}");
            }
        }
    }
}
