//! Contacts of the kinematic backend: exact push-out. After each 24 ms substep a body is
//! projected out of every shape it penetrates (closest point, up to 8 passes); if that
//! fails (a wedge) it stays where it was, which was free. Each robot keeps a neighbour list
//! (the solid statics within reach, rebuilt after 10 cm of travel) and a lower bound on its
//! gap to them, so far from walls a substep is one subtraction. Robots do not push each
//! other: each moves against the others as obstacles.

use crate::epuck::{BODY_RADIUS, CONTACT_EPS};
use crate::geom::V2;
use crate::scene::Scene;

/// Penetration tolerance of the push-out (m).
pub(crate) const PEN_TOL: f64 = 1e-9;
/// How far a robot may move before its neighbour list is rebuilt (m).
const NBR_MARGIN: f64 = 0.1;
/// Radius around the robot centre that the IR and contacts can reach (m).
const NBR_REACH: f64 = 0.11;
/// Margin (m) of the bounding-circle shortcuts: they skip a shape only when it is clear by
/// far more than rounding, so the results are those of testing every shape.
const SKIN: f64 = 1e-9;
/// Squared centre distance beyond which two robots certainly do not overlap.
const APART2: f64 = (2.0 * BODY_RADIUS) * (2.0 * BODY_RADIUS) * (1.0 + 1e-6);
/// The cap on a robot's gap bound: shapes beyond the neighbour list are at least this far.
pub(crate) const GAP_CAP: f64 = NBR_REACH - BODY_RADIUS;

impl Scene {
    #[inline]
    pub(crate) fn refresh_nbr(&mut self, i: usize) {
        let c = self.robots[i].p;
        if (c - self.robots[i].nbr_centre).norm2() > NBR_MARGIN * NBR_MARGIN {
            self.rebuild_nbr(i);
        }
    }

    #[cold]
    pub(crate) fn rebuild_nbr(&mut self, i: usize) {
        let c = self.robots[i].p;
        let reach = NBR_REACH + NBR_MARGIN;
        let mut list = std::mem::take(&mut self.robots[i].nbr);
        list.clear();
        for (k, s) in self.statics.iter().enumerate() {
            if s.solid
                && !s.moving
                && (s.bc - c).norm() - s.br <= reach
                && s.geom.signed_distance(c) <= reach
            {
                list.push(k as u32);
            }
        }
        let r = &mut self.robots[i];
        r.nbr = list;
        r.nbr_centre = c;
    }

    /// Resolve robot `i` at `p` against solid statics and other robots; `None` if it cannot
    /// be made free of penetration.
    pub(crate) fn resolve(&self, i: usize, mut p: V2, prev: V2, statics: bool) -> Option<V2> {
        let r = BODY_RADIUS;
        let nbr: &[u32] = if statics { &self.robots[i].nbr } else { &[] };
        for _ in 0..8 {
            let mut pushed = false;
            for &k in nbr {
                let s = &self.statics[k as usize];
                if !s.active {
                    continue;
                }
                // Beyond its bounding circle by more than the radius, a shape cannot push.
                let clear = s.br + r + SKIN;
                if (s.bc - p).norm2() > clear * clear {
                    continue;
                }
                let (q, inside) = s.geom.closest(p);
                let d = p - q;
                let dist = d.norm();
                if inside {
                    if dist == 0.0 {
                        return None;
                    }
                    p = q + (q - p) * (r / dist);
                    pushed = true;
                } else if dist < r - PEN_TOL {
                    let n = if dist > 0.0 {
                        d * (1.0 / dist)
                    } else {
                        let e = prev - q;
                        let n = e.norm();
                        if n == 0.0 {
                            return None;
                        }
                        e * (1.0 / n)
                    };
                    p = q + n * r;
                    pushed = true;
                }
            }
            for (j, o) in self.robots.iter().enumerate() {
                if j == i {
                    continue;
                }
                let d = p - o.p;
                let n2 = d.norm2();
                // Clearly apart (by far more than rounding): no push, no square root.
                if n2 > APART2 {
                    continue;
                }
                let dist = n2.sqrt();
                if dist < 2.0 * r - PEN_TOL {
                    if dist == 0.0 {
                        return None;
                    }
                    p = o.p + d * (2.0 * r / dist);
                    pushed = true;
                }
            }
            if !pushed {
                return Some(p);
            }
        }
        None
    }

    /// Recompute robot `i`'s exact gap to the solid statics (capped at [`GAP_CAP`]).
    pub(crate) fn recompute_gap(&mut self, i: usize) {
        self.refresh_nbr(i);
        let p = self.robots[i].p;
        let mut best = GAP_CAP;
        for &k in &self.robots[i].nbr {
            let s = &self.statics[k as usize];
            // A shape whose bounding circle is farther than the best gap cannot lower it.
            let clear = best + BODY_RADIUS + s.br + SKIN;
            if s.active && (s.bc - p).norm2() <= clear * clear {
                best = best.min(s.geom.signed_distance(p) - BODY_RADIUS);
            }
        }
        self.robots[i].gap = best;
    }

    /// Does robot `i` touch another robot (a gap between the bodies at or below `eps`)?
    pub(crate) fn robot_touches(&self, i: usize, eps: f64) -> bool {
        let p = self.robots[i].p;
        // Beyond this centre distance (by far more than rounding), no need for the root.
        let far = (2.0 * BODY_RADIUS + eps) * (1.0 + 1e-6);
        self.robots.iter().enumerate().any(|(j, o)| {
            let n2 = (o.p - p).norm2();
            j != i && n2 <= far * far && n2.sqrt() - 2.0 * BODY_RADIUS <= eps
        })
    }

    /// One kinematic substep of robot `i`: along its arc, then pushed out of whatever it
    /// entered (or left where it was if that fails).
    pub(crate) fn move_robot(&mut self, i: usize) {
        let rb = &mut self.robots[i];
        rb.count_steps();
        if !rb.arc.moving {
            return;
        }
        let prev = rb.p;
        let (np, nh) = rb.arc.step(prev, rb.h);
        rb.h = nh;
        rb.p = np;
        // Far from every static shape, only other robots can be in the way; the gap bound
        // says when the exact push-out against statics is needed (same result either way).
        let far = rb.gap > rb.arc.chord + 2.0 * CONTACT_EPS;
        if far {
            let chord = self.robots[i].arc.chord;
            // Clear of every other robot by more than rounding, the push-out would return
            // `np` at its first pass: no need to call it.
            let clear = || {
                self.robots
                    .iter()
                    .enumerate()
                    .all(|(j, o)| j == i || (np - o.p).norm2() > APART2)
            };
            let (p, moved) = if self.robots.len() == 1 || clear() {
                (np, chord)
            } else {
                let p = self.resolve(i, np, prev, false).unwrap_or(prev);
                (p, if p == np { chord } else { (p - prev).norm() })
            };
            let moved = moved * (1.0 + 1e-9) + 1e-12;
            if moved + CONTACT_EPS < self.robots[i].gap {
                let rb = &mut self.robots[i];
                rb.p = p;
                rb.gap -= moved;
                return;
            }
        }
        self.refresh_nbr(i);
        let p = self.resolve(i, np, prev, true).unwrap_or(prev);
        self.robots[i].p = p;
        self.recompute_gap(i);
    }

    /// Gap between a body at `p` and the nearest movable object (rapier backend).
    pub(crate) fn mover_gap(&self, p: V2) -> f64 {
        self.movers
            .iter()
            .map(|&k| self.statics[k].geom.signed_distance(p) - BODY_RADIUS)
            .fold(f64::INFINITY, f64::min)
    }
}
