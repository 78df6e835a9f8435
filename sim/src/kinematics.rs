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
