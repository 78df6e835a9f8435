//! Closed-form 2D geometry: the vector type, the three static shape kinds (segment, disc,
//! oriented box), ray casts and closest points.
//!
//! Everything is `f64` and branch-light; the ray casts are cross-checked against parry2d in
//! the tests (see the crate docs for why we do not call parry2d in the hot loop).

use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// A 2D vector / point in metres (x east, y north).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct V2 {
    /// East.
    pub x: f64,
    /// North.
    pub y: f64,
}

impl V2 {
    /// `(x, y)`.
    pub const fn new(x: f64, y: f64) -> V2 {
        V2 { x, y }
    }
    /// From a `[x, y]` array.
    pub const fn from_arr(a: [f64; 2]) -> V2 {
        V2 { x: a[0], y: a[1] }
    }
    /// Dot product.
    #[inline]
    pub fn dot(self, o: V2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// 2D cross product (z of the 3D cross).
    #[inline]
    pub fn cross(self, o: V2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Squared length.
    #[inline]
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }
    /// Length.
    #[inline]
    pub fn norm(self) -> f64 {
        self.norm2().sqrt()
    }
    /// Rotated by +90° (counter-clockwise).
    #[inline]
    pub fn perp(self) -> V2 {
        V2::new(-self.y, self.x)
    }
    /// Complex multiplication: `self` rotated by the unit vector `r = (cos, sin)`.
    #[inline]
    pub fn rot(self, r: V2) -> V2 {
        V2::new(self.x * r.x - self.y * r.y, self.x * r.y + self.y * r.x)
    }
    /// Rotated by the inverse of the unit vector `r`.
    #[inline]
    pub fn unrot(self, r: V2) -> V2 {
        V2::new(self.x * r.x + self.y * r.y, -self.x * r.y + self.y * r.x)
    }
    /// Unit vector at `angle` radians from +x.
    pub fn from_angle(angle: f64) -> V2 {
        let (s, c) = angle.sin_cos();
        V2::new(c, s)
    }
    /// Angle from +x in radians.
    pub fn angle(self) -> f64 {
        self.y.atan2(self.x)
    }
    /// Both components finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for V2 {
    type Output = V2;
    #[inline]
    fn add(self, o: V2) -> V2 {
        V2::new(self.x + o.x, self.y + o.y)
    }
}
impl AddAssign for V2 {
    #[inline]
    fn add_assign(&mut self, o: V2) {
        self.x += o.x;
        self.y += o.y;
    }
}
impl Sub for V2 {
    type Output = V2;
    #[inline]
    fn sub(self, o: V2) -> V2 {
        V2::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f64> for V2 {
    type Output = V2;
    #[inline]
    fn mul(self, k: f64) -> V2 {
        V2::new(self.x * k, self.y * k)
    }
}
impl Neg for V2 {
    type Output = V2;
    #[inline]
    fn neg(self) -> V2 {
        V2::new(-self.x, -self.y)
    }
}

/// A static shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Geom {
    /// A zero-thickness line segment (walls, doors, markers).
    Segment {
        /// One end.
        a: V2,
        /// The other end.
        b: V2,
    },
    /// A disc (pillars, balls, robots).
    Circle {
        /// Centre.
        c: V2,
        /// Radius.
        r: f64,
    },
    /// An oriented rectangle (boxes, the target block).
    Box {
        /// Centre.
        c: V2,
        /// Half extents along the box's own axes.
        half: V2,
        /// Orientation as a unit vector `(cos, sin)`.
        rot: V2,
    },
}

impl Geom {
    /// A bounding circle `(centre, radius)`.
    pub fn bound(&self) -> (V2, f64) {
        match *self {
            Geom::Segment { a, b } => ((a + b) * 0.5, (b - a).norm() * 0.5),
            Geom::Circle { c, r } => (c, r),
            Geom::Box { c, half, .. } => (c, half.norm()),
        }
    }

    /// Distance along the unit direction `u` from `o` to the first hit with this shape, if
    /// it is within `[0, max]`. Rays starting inside a disc or box hit at 0.
    #[inline]
    pub fn ray(&self, o: V2, u: V2, max: f64) -> Option<f64> {
        let t = match *self {
            Geom::Segment { a, b } => ray_segment(o, u, a, b),
            Geom::Circle { c, r } => ray_circle(o, u, c, r),
            Geom::Box { c, half, rot } => ray_box(o, u, c, half, rot),
        }?;
        (t <= max).then_some(t)
    }

    /// Cast the rays `(os[j], us[j])` (unit directions) and lower each `best[j]` to this
    /// shape's hit: `best[j] = t` wherever [`Geom::ray`]`(os[j], us[j], best[j])` is
    /// `Some(t)`.
    ///
    /// The same arithmetic as [`Geom::ray`] (the same bits), written as selects rather than
    /// branches: whether a sensor ray hits a shape is unpredictable, and a mispredicted
    /// branch costs more than the rest of the cast.
    // The negated comparisons mirror the branching casts' early returns, NaN included.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    #[inline]
    pub fn lower_hits(&self, os: &[V2], us: &[V2], best: &mut [f64]) {
        let rays = os.iter().zip(us).zip(best);
        match *self {
            Geom::Segment { a, b } => {
                let e = b - a;
                for ((&o, &u), best) in rays {
                    let den = u.cross(e);
                    let ao = a - o;
                    let t = ao.cross(e) / den;
                    let s = ao.cross(u) / den;
                    let hit = (den != 0.0) & (t >= 0.0) & (0.0..=1.0).contains(&s) & (t <= *best);
                    *best = if hit { t } else { *best };
                }
            }
            Geom::Circle { c, r } => {
                let r2 = r * r;
                for ((&o, &u), best) in rays {
                    let oc = c - o;
                    let b = oc.dot(u);
                    let cc = oc.norm2() - r2;
                    let disc = b * b - cc;
                    let inside = cc <= 0.0;
                    let t = if inside { 0.0 } else { b - disc.sqrt() };
                    let hit = (inside | (!(b <= 0.0) & !(disc < 0.0))) & (t <= *best);
                    *best = if hit { t } else { *best };
                }
            }
            Geom::Box { c, half, rot } => {
                for ((&o, &u), best) in rays {
                    let lo = (o - c).unrot(rot);
                    let lu = u.unrot(rot);
                    let mut tmin = f64::NEG_INFINITY;
                    let mut tmax = f64::INFINITY;
                    let mut miss = false;
                    for (p, d, h) in [(lo.x, lu.x, half.x), (lo.y, lu.y, half.y)] {
                        // Parallel to this pair of faces: a miss if outside them, else no bound.
                        let flat = d == 0.0;
                        miss |= flat & (p.abs() > h);
                        let inv = 1.0 / d;
                        let (t1, t2) = ((-h - p) * inv, (h - p) * inv);
                        let (a, b) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
                        tmin = if flat { tmin } else { tmin.max(a) };
                        tmax = if flat { tmax } else { tmax.min(b) };
                    }
                    let t = tmin.max(0.0);
                    let hit = !miss & !(tmax < t) & (t <= *best);
                    *best = if hit { t } else { *best };
                }
            }
        }
    }

    /// This shape seen from `o`, for casting many rays from there ([`FromOrigin::ray`]).
    #[inline]
    pub fn from_origin(&self, o: V2) -> FromOrigin {
        match *self {
            Geom::Segment { a, b } => FromOrigin::segment(o, a, b),
            Geom::Circle { c, r } => FromOrigin::circle(o, c, r),
            Geom::Box { c, half, rot } => FromOrigin::boxed(o, c, half, rot),
        }
    }

    /// The point of this shape closest to `p` and whether `p` lies inside it (discs and boxes).
    #[inline]
    pub fn closest(&self, p: V2) -> (V2, bool) {
        match *self {
            Geom::Segment { a, b } => (closest_on_segment(p, a, b), false),
            Geom::Circle { c, r } => {
                let d = p - c;
                let n = d.norm();
                if n > 0.0 {
                    (c + d * (r / n), n < r)
                } else {
                    (c + V2::new(r, 0.0), true)
                }
            }
            Geom::Box { c, half, rot } => {
                let l = (p - c).unrot(rot);
                let q = V2::new(l.x.clamp(-half.x, half.x), l.y.clamp(-half.y, half.y));
                if q == l {
                    // Inside: the nearest face.
                    let dx = half.x - l.x.abs();
                    let dy = half.y - l.y.abs();
                    let f = if dx < dy {
                        V2::new(half.x.copysign(l.x), l.y)
                    } else {
                        V2::new(l.x, half.y.copysign(l.y))
                    };
                    (c + f.rot(rot), true)
                } else {
                    (c + q.rot(rot), false)
                }
            }
        }
    }

    /// Distance from `p` to the shape's boundary, negative inside discs and boxes.
    pub fn signed_distance(&self, p: V2) -> f64 {
        let (q, inside) = self.closest(p);
        let d = (p - q).norm();
        if inside { -d } else { d }
    }
}

/// Closest point to `p` on the segment `a`–`b`.
#[inline]
pub fn closest_on_segment(p: V2, a: V2, b: V2) -> V2 {
    let e = b - a;
    let l2 = e.norm2();
    if l2 <= 0.0 {
        return a;
    }
    let s = ((p - a).dot(e) / l2).clamp(0.0, 1.0);
    a + e * s
}

/// A shape seen from a ray origin `o`: the terms of its ray cast that do not depend on the
/// ray's direction, computed once for a fan of rays from `o` (the camera's columns). The
/// casts below are written in these terms, so a cast from a `FromOrigin` is the same
/// arithmetic, and gives the same bits, as the direct one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FromOrigin {
    /// A segment `a`–`b`.
    Segment {
        /// `b - a`.
        e: V2,
        /// `a - o`.
        ao: V2,
        /// `(a - o) × (b - a)`.
        ao_x_e: f64,
    },
    /// A disc at `c` with radius `r`.
    Circle {
        /// `c - o`.
        oc: V2,
        /// `|c - o|² - r²`.
        cc: f64,
    },
    /// An oriented box.
    Box {
        /// `o` in the box's frame.
        lo: V2,
        /// Half extents.
        half: V2,
        /// Orientation.
        rot: V2,
    },
}

impl FromOrigin {
    #[inline(always)]
    fn segment(o: V2, a: V2, b: V2) -> FromOrigin {
        let e = b - a;
        let ao = a - o;
        FromOrigin::Segment {
            e,
            ao,
            ao_x_e: ao.cross(e),
        }
    }

    #[inline(always)]
    fn circle(o: V2, c: V2, r: f64) -> FromOrigin {
        let oc = c - o;
        FromOrigin::Circle {
            oc,
            cc: oc.norm2() - r * r,
        }
    }

    #[inline(always)]
    fn boxed(o: V2, c: V2, half: V2, rot: V2) -> FromOrigin {
        FromOrigin::Box {
            lo: (o - c).unrot(rot),
            half,
            rot,
        }
    }

    /// [`Geom::ray`] from the origin along the unit direction `u`.
    #[inline]
    pub fn ray(&self, u: V2, max: f64) -> Option<f64> {
        let t = self.cast(u)?;
        (t <= max).then_some(t)
    }

    /// The first hit along `u` at any distance.
    #[inline(always)]
    fn cast(&self, u: V2) -> Option<f64> {
        match *self {
            FromOrigin::Segment { e, ao, ao_x_e } => {
                let den = u.cross(e);
                if den == 0.0 {
                    return None;
                }
                let t = ao_x_e / den;
                let s = ao.cross(u) / den;
                (t >= 0.0 && (0.0..=1.0).contains(&s)).then_some(t)
            }
            FromOrigin::Circle { oc, cc } => {
                if cc <= 0.0 {
                    return Some(0.0);
                }
                let b = oc.dot(u);
                if b <= 0.0 {
                    return None;
                }
                let disc = b * b - cc;
                if disc < 0.0 {
                    return None;
                }
                Some(b - disc.sqrt())
            }
            FromOrigin::Box { lo, half, rot } => {
                let lu = u.unrot(rot);
                let mut tmin = f64::NEG_INFINITY;
                let mut tmax = f64::INFINITY;
                for (p, d, h) in [(lo.x, lu.x, half.x), (lo.y, lu.y, half.y)] {
                    if d == 0.0 {
                        if p.abs() > h {
                            return None;
                        }
                    } else {
                        let inv = 1.0 / d;
                        let (t1, t2) = ((-h - p) * inv, (h - p) * inv);
                        let (a, b) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
                        tmin = tmin.max(a);
                        tmax = tmax.min(b);
                    }
                }
                if tmax < tmin.max(0.0) {
                    return None;
                }
                Some(tmin.max(0.0))
            }
        }
    }
}

/// Ray `o + t u` against the segment `a`–`b` (either side).
#[inline]
pub fn ray_segment(o: V2, u: V2, a: V2, b: V2) -> Option<f64> {
    FromOrigin::segment(o, a, b).cast(u)
}

/// Ray `o + t u` (unit `u`) against the disc at `c` with radius `r`.
#[inline]
pub fn ray_circle(o: V2, u: V2, c: V2, r: f64) -> Option<f64> {
    FromOrigin::circle(o, c, r).cast(u)
}

/// Margin (m) of [`ray_may_meet_disc`]: far more than the rounding of the casts and the
/// bounding circles, far less than anything that matters.
const RAY_SKIN: f64 = 1e-9;

/// Can the ray `o + t u` (unit `u`, `0 ≤ t ≤ max`) meet the disc at `c` with radius `r`?
///
/// A conservative pre-test for the exact casts: it says `false` only when the disc lies
/// behind the origin, beyond `max` or beside the ray's line by more than [`RAY_SKIN`], so
/// no shape inside the disc (a bounding circle) can be hit at a distance of at most `max`.
/// Written as rejections so that a NaN falls through to the exact cast.
#[inline]
pub fn ray_may_meet_disc(o: V2, u: V2, c: V2, r: f64, max: f64) -> bool {
    let rel = c - o;
    let along = rel.dot(u);
    let r = r + RAY_SKIN;
    !(along < -r || along > max + r || rel.cross(u).abs() > r)
}

/// Ray `o + t u` against an oriented box (slab test in the box frame).
#[inline]
pub fn ray_box(o: V2, u: V2, c: V2, half: V2, rot: V2) -> Option<f64> {
    FromOrigin::boxed(o, c, half, rot).cast(u)
}

/// Does the moving point `p0 → p1` cross the segment `a`–`b`?
pub fn segments_cross(p0: V2, p1: V2, a: V2, b: V2) -> bool {
    let d = p1 - p0;
    let e = b - a;
    let den = d.cross(e);
    if den == 0.0 {
        return false;
    }
    let ap = a - p0;
    let t = ap.cross(e) / den;
    let s = ap.cross(d) / den;
    (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry2d::math::{Pose, Vector};
    use parry2d::query::{Ray, RayCast};
    use parry2d::shape::{Ball, Cuboid, Segment};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn v(p: V2) -> Vector {
        Vector::new(p.x as f32, p.y as f32)
    }

    /// Our closed-form casts agree with parry2d's on random rays and shapes.
    #[test]
    fn ray_casts_agree_with_parry2d() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut hits = 0;
        for _ in 0..20_000 {
            let mut r = |lo: f64, hi: f64| rng.random_range(lo..hi);
            let o = V2::new(r(-1.0, 1.0), r(-1.0, 1.0));
            let u = V2::from_angle(r(-3.2, 3.2));
            let c = V2::new(r(-0.5, 0.5), r(-0.5, 0.5));
            let a = V2::new(r(-0.5, 0.5), r(-0.5, 0.5));
            let ang = r(-3.2, 3.2);
            let half = V2::new(r(0.01, 0.3), r(0.01, 0.3));
            let rad = r(0.01, 0.3);
            let ray = Ray::new(v(o), v(u));
            let shapes = [
                Geom::Segment { a, b: c },
                Geom::Circle { c, r: rad },
                Geom::Box {
                    c,
                    half,
                    rot: V2::from_angle(ang),
                },
            ];
            for g in shapes {
                let ours = g.ray(o, u, 10.0);
                let theirs = match g {
                    Geom::Segment { a, b } => {
                        Segment::new(v(a), v(b)).cast_local_ray(&ray, 10.0, true)
                    }
                    Geom::Circle { c, r } => Ball::new(r as f32).cast_ray(
                        &Pose::translation(c.x as f32, c.y as f32),
                        &ray,
                        10.0,
                        true,
                    ),
                    Geom::Box { c, half, .. } => Cuboid::new(v(half)).cast_ray(
                        &Pose::new(v(c), ang as f32),
                        &ray,
                        10.0,
                        true,
                    ),
                };
                match (ours, theirs) {
                    (Some(x), Some(y)) => {
                        hits += 1;
                        assert!(
                            (x - f64::from(y)).abs() < 1e-4 || grazing(&g, o, u),
                            "{g:?} {x} {y}"
                        );
                    }
                    (None, None) => {}
                    // Grazing rays may disagree between f64 and parry's f32.
                    (a, b) => assert!(
                        grazing(&g, o, u),
                        "{g:?} from {o:?} dir {u:?}: ours {a:?} parry {b:?}"
                    ),
                }
            }
        }
        assert!(hits > 5_000, "{hits}");
    }

    /// A segment, a circle, a rotated box and an axis-aligned one (the casts' parallel cases)
    /// around the origin, drawn with `r(lo, hi)`.
    fn random_shapes(r: &mut impl FnMut(f64, f64) -> f64) -> [Geom; 4] {
        let c = V2::new(r(-0.5, 0.5), r(-0.5, 0.5));
        let a = V2::new(r(-0.5, 0.5), r(-0.5, 0.5));
        [
            Geom::Segment { a, b: c },
            Geom::Circle { c, r: r(0.01, 0.3) },
            Geom::Box {
                c,
                half: V2::new(r(0.01, 0.3), r(0.01, 0.3)),
                rot: V2::from_angle(r(-3.2, 3.2)),
            },
            Geom::Box {
                c,
                half: V2::new(0.1, 0.2),
                rot: V2::new(1.0, 0.0),
            },
        ]
    }

    /// A cast from a [`FromOrigin`] gives exactly the bits of the direct cast.
    #[test]
    fn casts_from_an_origin_are_the_direct_casts() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..20_000 {
            let mut r = |lo: f64, hi: f64| rng.random_range(lo..hi);
            let shapes = random_shapes(&mut r);
            let o = V2::new(r(-1.0, 1.0), r(-1.0, 1.0));
            let max = r(0.0, 2.0);
            for g in shapes {
                let from = g.from_origin(o);
                for u in [
                    V2::from_angle(r(-3.2, 3.2)),
                    V2::new(1.0, 0.0),
                    V2::new(0.0, -1.0),
                ] {
                    let (x, y) = (g.ray(o, u, max), from.ray(u, max));
                    assert_eq!(
                        x.map(f64::to_bits),
                        y.map(f64::to_bits),
                        "{g:?} {o:?} {u:?}"
                    );
                }
            }
        }
    }

    /// [`Geom::lower_hits`] lowers exactly where [`Geom::ray`] hits, to the same bits.
    #[test]
    fn lowered_hits_are_the_casts() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for _ in 0..5_000 {
            let mut r = |lo: f64, hi: f64| rng.random_range(lo..hi);
            let shapes = random_shapes(&mut r);
            let mut os = [V2::default(); 8];
            let mut us = [V2::default(); 8];
            let mut best = [0.0; 8];
            for j in 0..8 {
                os[j] = V2::new(r(-1.0, 1.0), r(-1.0, 1.0));
                // Axis-aligned directions too (the casts' parallel cases).
                us[j] = match j {
                    0 => V2::new(1.0, 0.0),
                    1 => V2::new(0.0, -1.0),
                    _ => V2::from_angle(r(-3.2, 3.2)),
                };
                best[j] = r(0.0, 2.0);
            }
            for g in shapes {
                let mut lowered = best;
                g.lower_hits(&os, &us, &mut lowered);
                for j in 0..8 {
                    let want = g.ray(os[j], us[j], best[j]).unwrap_or(best[j]);
                    assert_eq!(lowered[j].to_bits(), want.to_bits(), "{g:?} {j}");
                }
            }
        }
    }

    fn grazing(g: &Geom, o: V2, u: V2) -> bool {
        // Distance from the ray's line to the shape's silhouette edge is tiny.
        match *g {
            Geom::Segment { a, b } => {
                let da = (a - o).cross(u).abs();
                let db = (b - o).cross(u).abs();
                da < 1e-4
                    || db < 1e-4
                    || u.cross((b - a) * (1.0 / (b - a).norm())).abs() < 0.05
                    || (a - o).dot(u).abs() < 1e-4
                    || (b - o).dot(u).abs() < 1e-4
            }
            Geom::Circle { c, r } => {
                ((c - o).cross(u).abs() - r).abs() < 1e-4 || ((c - o).norm() - r).abs() < 1e-4
            }
            Geom::Box { c, half, rot } => {
                let corners = [
                    V2::new(half.x, half.y),
                    V2::new(-half.x, half.y),
                    V2::new(half.x, -half.y),
                    V2::new(-half.x, -half.y),
                ];
                corners
                    .iter()
                    .any(|k| (c + k.rot(rot) - o).cross(u).abs() < 1e-4)
                    || g.signed_distance(o).abs() < 1e-4
            }
        }
    }

    #[test]
    fn closest_points() {
        let b = Geom::Box {
            c: V2::new(0.0, 0.0),
            half: V2::new(1.0, 0.5),
            rot: V2::new(1.0, 0.0),
        };
        assert_eq!(b.closest(V2::new(2.0, 0.0)), (V2::new(1.0, 0.0), false));
        assert_eq!(b.closest(V2::new(0.1, 0.4)), (V2::new(0.1, 0.5), true));
        assert!((b.signed_distance(V2::new(0.0, 1.5)) - 1.0).abs() < 1e-12);
        let s = Geom::Segment {
            a: V2::new(0.0, 0.0),
            b: V2::new(1.0, 0.0),
        };
        assert_eq!(s.closest(V2::new(0.5, 0.3)).0, V2::new(0.5, 0.0));
        assert_eq!(s.closest(V2::new(-1.0, 0.3)).0, V2::new(0.0, 0.0));
        assert!(segments_cross(
            V2::new(0.5, -0.1),
            V2::new(0.5, 0.1),
            V2::new(0.0, 0.0),
            V2::new(1.0, 0.0)
        ));
    }
}
