//! Differential-drive kinematics: for constant wheel speeds the e-puck moves on an exact
//! circular arc (v = r(ωl+ωr)/2, ω = r(ωr−ωl)/L). The per-substep displacement and rotation
//! are computed once when the speeds change, so a substep needs no trigonometry; the heading
//! stays a unit vector `(cos, sin)` by one Newton step of renormalisation.

use crate::epuck::{AXLE, SUBSTEP_S, WHEEL_RADIUS};
use crate::geom::V2;

/// One substep's motion in the robot frame for the current wheel speeds.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Arc {
    /// Forward displacement (m).
    pub(crate) dx: f64,
    /// Leftward displacement (m).
    pub(crate) dy: f64,
    /// Rotation (rad; read by the rapier backend's traction).
    #[cfg_attr(not(feature = "rapier"), allow(dead_code))]
    pub(crate) dth: f64,
    /// Rotation as a unit vector `(cos dth, sin dth)`.
    pub(crate) rot: V2,
    /// Length of the displacement (m).
    pub(crate) chord: f64,
    /// Either wheel turns.
    pub(crate) moving: bool,
}

impl Arc {
    /// Standing still.
    pub(crate) const STILL: Arc = Arc {
        dx: 0.0,
        dy: 0.0,
        dth: 0.0,
        rot: V2::new(1.0, 0.0),
        chord: 0.0,
        moving: false,
    };

    /// The substep arc for (clamped) wheel speeds `l`, `r` in units of `rad_per_unit` rad/s.
    pub(crate) fn new(l: i16, r: i16, rad_per_unit: f64) -> Arc {
        let k = rad_per_unit * WHEEL_RADIUS;
        let (vl, vr) = (f64::from(l) * k, f64::from(r) * k);
        let v = (vl + vr) / 2.0;
        let w = (vr - vl) / AXLE;
        let dth = w * SUBSTEP_S;
        let (s, c) = dth.sin_cos();
        let (dx, dy) = if w == 0.0 {
            (v * SUBSTEP_S, 0.0)
        } else {
            (v / w * s, v / w * (1.0 - c))
        };
        Arc {
            dx,
            dy,
            dth,
            rot: V2::new(c, s),
            chord: dx.hypot(dy),
            moving: l != 0 || r != 0,
        }
    }

    /// Where a body at `p` with heading `h` is one substep later: `(position, heading)`.
    #[inline]
    pub(crate) fn step(&self, p: V2, h: V2) -> (V2, V2) {
        let np = p + h * self.dx + h.perp() * self.dy;
        let nh = h.rot(self.rot);
        (np, nh * (1.5 - 0.5 * nh.norm2()))
    }
}

/// Slots of an [`ArcCache`] (a power of two).
const ARC_SLOTS: usize = 64;

/// The arcs of recently used wheel speeds, so that a controller switching among a few speed
/// pairs pays for the trigonometry once per pair: a direct-mapped cache of [`Arc::new`]'s
/// results (a hit is a copy of the very value `Arc::new` returned, so the same bits).
#[derive(Debug, Clone)]
pub(crate) struct ArcCache {
    slots: Vec<Option<ArcEntry>>,
}

/// One cached arc: its key `(left, right, rad_per_unit bits)` and value.
type ArcEntry = ((i16, i16, u64), Arc);

impl Default for ArcCache {
    fn default() -> ArcCache {
        ArcCache {
            slots: vec![None; ARC_SLOTS],
        }
    }
}

impl ArcCache {
    /// [`Arc::new`]`(l, r, rad_per_unit)`, from the cache when it holds it.
    #[inline]
    pub(crate) fn get(&mut self, l: i16, r: i16, rad_per_unit: f64) -> Arc {
        let key = (l, r, rad_per_unit.to_bits());
        // Any mixing will do; the index only decides which pairs evict each other.
        let h = usize::from(l as u16).wrapping_mul(31) ^ usize::from(r as u16).wrapping_mul(17);
        let slot = &mut self.slots[(h ^ (h >> 6)) % ARC_SLOTS];
        match slot {
            Some((k, arc)) if *k == key => *arc,
            _ => {
                let arc = Arc::new(l, r, rad_per_unit);
                *slot = Some((key, arc));
                arc
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bits(a: &Arc) -> [u64; 6] {
        [a.dx, a.dy, a.dth, a.rot.x, a.rot.y, a.chord].map(f64::to_bits)
    }

    /// The cache returns exactly `Arc::new`'s arc, for repeated, colliding and new pairs
    /// and for another unit.
    #[test]
    fn cached_arcs_are_the_computed_ones() {
        let mut cache = ArcCache::default();
        let mut x = 12345u32;
        for n in 0..20_000 {
            x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            // Few pairs (hits), then any pair (collisions and misses).
            let (l, r) = if n < 10_000 {
                (
                    ((x >> 8) % 5) as i16 * 100 - 200,
                    ((x >> 16) % 5) as i16 * 100 - 200,
                )
            } else {
                ((x >> 4) as i16 % 1100, (x >> 18) as i16 % 1100)
            };
            let unit = if n % 3 == 0 { 0.00628 } else { 0.00683 };
            let (a, b) = (cache.get(l, r, unit), Arc::new(l, r, unit));
            assert_eq!(bits(&a), bits(&b), "{l} {r} {unit}");
            assert_eq!(a.moving, b.moving);
        }
    }
}
