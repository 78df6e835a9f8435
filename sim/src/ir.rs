//! The IR proximity model (paper §4.1): sensor poses ps0..ps7 (Webots `E-puck.proto`), the
//! calibrated Webots-derived lookup tables, the sensor noise and the ray casts.
//!
//! A reading is the table value at the ray's hit distance, linearly interpolated between
//! rows, plus Gaussian noise with σ = (the row's relative noise, also interpolated) × value,
//! rounded and clamped to 0..4095 (docs/algorithm.md Appendix A). Beyond the last row the
//! last row holds (Webots behaviour). Each sensor casts one ray (or several spread over its
//! aperture, averaged) against the robot's neighbour list, the movable objects and the other
//! robots; the noise is addressed by simulated time (`IrNoise`).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::epuck::{BODY_RADIUS, CONTACT_EPS, SUBSTEPS_PER_TICK};
use crate::geom::{V2, ray_circle, ray_may_meet_disc};
use crate::scene::Scene;

/// Which calibrated Webots lookup table the IR sensors use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IrTable {
    /// The older Webots calibration (default): 2211 at 1 cm, 306 at 3 cm, so the paper's
    /// thresholds 2400 and 250 fall near 0.93 cm and 3.4 cm (docs/algorithm.md Appendix A).
    #[default]
    Old,
    /// The current Webots (R2022a) `E-puckDistanceSensor.proto` table
    /// (docs/protocols.md §4.4): 1466 at 1 cm, 235 at 3 cm.
    New,
}

/// Rows `(distance m, value, relative noise)` of the older calibration.
pub const TABLE_OLD: [(f64, f64, f64); 9] = [
    (0.000, 4095.0, 0.005),
    (0.005, 3474.0, 0.037),
    (0.010, 2211.0, 0.071),
    (0.020, 676.0, 0.105),
    (0.030, 306.0, 0.125),
    (0.040, 164.0, 0.206),
    (0.050, 90.0, 0.269),
    (0.060, 56.0, 0.438),
    (0.070, 34.0, 0.704),
];

/// Rows `(distance m, value, relative noise)` of the current Webots table.
pub const TABLE_NEW: [(f64, f64, f64); 10] = [
    (0.000, 4095.0, 0.002),
    (0.005, 2133.33, 0.003),
    (0.010, 1465.73, 0.007),
    (0.015, 601.46, 0.0406),
    (0.020, 383.84, 0.01472),
    (0.030, 234.93, 0.0241),
    (0.040, 158.03, 0.0287),
    (0.050, 120.0, 0.04225),
    (0.060, 104.09, 0.03065),
    (0.070, 67.19, 0.04897),
];

impl IrTable {
    /// The table's rows `(distance m, value, relative noise)`.
    pub fn rows(self) -> &'static [(f64, f64, f64)] {
        match self {
            IrTable::Old => &TABLE_OLD,
            IrTable::New => &TABLE_NEW,
        }
    }

    /// The sensing range: the last row's distance.
    pub fn range(self) -> f64 {
        let rows = self.rows();
        rows[rows.len() - 1].0
    }

    /// Noise-free value and relative noise at distance `d` (m), interpolated.
    ///
    /// Both tables' rows lie on a 5 mm grid, so the table is resampled once on that grid and
    /// looked up by index: the same piecewise-linear function, without a search.
    #[inline]
    pub fn lookup(self, d: f64) -> (f64, f64) {
        lookup_grid(self.grid(), d)
    }

    /// The table resampled on the 5 mm grid (see [`Self::lookup`]).
    #[inline]
    fn grid(self) -> &'static [(f64, f64)] {
        match self {
            IrTable::Old => &GRID_OLD,
            IrTable::New => &GRID_NEW,
        }
    }

    /// [`Self::lookup`] by searching the rows (the reference the grid is built from).
    pub fn lookup_rows(self, d: f64) -> (f64, f64) {
        let rows = self.rows();
        if d <= rows[0].0 {
            return (rows[0].1, rows[0].2);
        }
        for w in rows.windows(2) {
            let (d0, v0, n0) = w[0];
            let (d1, v1, n1) = w[1];
            if d <= d1 {
                let f = (d - d0) / (d1 - d0);
                return (v0 + f * (v1 - v0), n0 + f * (n1 - n0));
            }
        }
        let last = rows[rows.len() - 1];
        (last.1, last.2)
    }

    /// The distance (m) at which the noise-free reading equals `value` (inverse of
    /// [`Self::lookup`] on the monotone table); `None` outside the table's values.
    pub fn distance_of(self, value: f64) -> Option<f64> {
        self.rows().windows(2).find_map(|w| {
            let (d0, v0, _) = w[0];
            let (d1, v1, _) = w[1];
            (value <= v0 && value >= v1).then(|| d0 + (v0 - value) / (v0 - v1) * (d1 - d0))
        })
    }
}

const GRID_STEP: f64 = 0.005;

/// [`IrTable::lookup`] on the table's resampled `grid`.
#[inline]
fn lookup_grid(grid: &[(f64, f64)], d: f64) -> (f64, f64) {
    let x = d * (1.0 / GRID_STEP);
    if x <= 0.0 {
        return grid[0];
    }
    let i = x as usize;
    if i + 1 >= grid.len() {
        return grid[grid.len() - 1];
    }
    let f = x - i as f64;
    let (v0, n0) = grid[i];
    let (v1, n1) = grid[i + 1];
    (v0 + f * (v1 - v0), n0 + f * (n1 - n0))
}

fn grid(table: IrTable) -> Vec<(f64, f64)> {
    let n = (table.range() / GRID_STEP).round() as usize;
    (0..=n)
        .map(|i| table.lookup_rows(i as f64 * GRID_STEP))
        .collect()
}

static GRID_OLD: std::sync::LazyLock<Vec<(f64, f64)>> =
    std::sync::LazyLock::new(|| grid(IrTable::Old));
static GRID_NEW: std::sync::LazyLock<Vec<(f64, f64)>> =
    std::sync::LazyLock::new(|| grid(IrTable::New));

/// One IR sensor's pose in the robot frame (x forward, y left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrPose {
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Pointing yaw in degrees, + = left.
    pub yaw_deg: f64,
}

/// Sensor poses ps0..ps7 from Webots `E-puck.proto` (docs/protocols.md §4.3), clockwise
/// from the front right.
pub const IR_POSES: [IrPose; 8] = [
    IrPose {
        x: 0.030,
        y: -0.010,
        yaw_deg: -17.2,
    },
    IrPose {
        x: 0.022,
        y: -0.025,
        yaw_deg: -45.9,
    },
    IrPose {
        x: 0.000,
        y: -0.031,
        yaw_deg: -90.0,
    },
    IrPose {
        x: -0.030,
        y: -0.015,
        yaw_deg: -151.5,
    },
    IrPose {
        x: -0.030,
        y: 0.015,
        yaw_deg: 151.2,
    },
    IrPose {
        x: 0.000,
        y: 0.031,
        yaw_deg: 90.0,
    },
    IrPose {
        x: 0.022,
        y: 0.025,
        yaw_deg: 45.8,
    },
    IrPose {
        x: 0.030,
        y: 0.010,
        yaw_deg: 17.1,
    },
];

/// A standard normal deviate from one uniform `u32`, by the inverse normal CDF (Acklam's
/// rational approximation, relative error < 1.2e-9). Only the tails (4.9 % of draws) need a
/// logarithm, which keeps the noise cheap and exactly reproducible.
#[inline]
pub fn gaussian(u: u32) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const LOW: f64 = 0.02425;
    // p in (0, 1), never 0 or 1.
    let p = (f64::from(u) + 0.5) * (1.0 / 4_294_967_296.0);
    if p < LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

/// A reading from a noise-free value, its relative noise and a standard normal deviate.
#[inline]
pub fn reading(value: f64, rel_noise: f64, z: f64) -> u16 {
    // Round half up; `as` saturates, the clamp keeps the firmware's range.
    ((value + rel_noise * value * z).clamp(0.0, 4095.0) + 0.5) as u16
}

/// No IR sensor sits farther than this from the robot's centre (m; ps3/ps4 at 33.5 mm).
const IR_ORIGIN_RADIUS: f64 = 0.034;
/// How far beyond the body surface an IR ray can reach (sensor radius ≤ 0.034 + 0.07 range).
pub(crate) const IR_REACH: f64 = IR_ORIGIN_RADIUS + 0.07 - BODY_RADIUS;
/// Neighbour lists up to this long are filtered to the shapes in reach before the rays.
const NEAR_CAP: usize = 32;
/// The rays are cast this many at a time.
const RAY_BLOCK: usize = 8;

/// The sensor rays in the robot frame: `(origin, direction)` for each of ps0..ps7 and each
/// of its `rays` rays, spread evenly over `aperture` (rad) when there is more than one.
pub(crate) fn ray_dirs(rays: usize, aperture: f64) -> Vec<(V2, V2)> {
    let mut dirs = Vec::with_capacity(8 * rays);
    for pose in IR_POSES {
        for k in 0..rays {
            let off = if rays == 1 {
                0.0
            } else {
                aperture * ((k as f64 + 0.5) / rays as f64 - 0.5)
            };
            dirs.push((
                V2::new(pose.x, pose.y),
                V2::from_angle(pose.yaw_deg.to_radians() + off),
            ));
        }
    }
    dirs
}

/// The IR noise generator of one run: 8 standard normal deviates per reading, addressed by
/// simulated time so that reading the sensors more or less often never shifts them.
#[derive(Debug, Clone)]
pub(crate) struct IrNoise {
    rng: ChaCha8Rng,
    /// The stream of the control-tick readings; reads between ticks use the next one.
    stream: u64,
    /// Where the generator stands after the last draw `(stream, word)`, so that sequential
    /// draws need not ask it.
    at: Option<(u64, u128)>,
}

impl IrNoise {
    /// Noise from `rng` (already on the run's noise stream).
    pub(crate) fn new(rng: ChaCha8Rng) -> IrNoise {
        let stream = rng.get_stream();
        IrNoise {
            rng,
            stream,
            at: None,
        }
    }

    /// The deviates of a reading after `substeps` substeps: 8 words at the control tick's
    /// slot (sequential ticks never seek) or, between ticks, at the substep's slot of a
    /// separate stream.
    pub(crate) fn draw(&mut self, substeps: u64) -> [f64; 8] {
        let rng = &mut self.rng;
        let (stream, pos) = if substeps.is_multiple_of(SUBSTEPS_PER_TICK) {
            (self.stream, u128::from(substeps / SUBSTEPS_PER_TICK) * 8)
        } else {
            (self.stream + 1, u128::from(substeps) * 8)
        };
        if self.at != Some((stream, pos)) {
            if rng.get_stream() != stream {
                rng.set_stream(stream);
            }
            if rng.get_word_pos() != pos {
                rng.set_word_pos(pos);
            }
        }
        let mut zs = [0.0f64; 8];
        for z in &mut zs {
            *z = gaussian(rng.next_u32());
        }
        self.at = Some((stream, pos + 8));
        zs
    }
}

impl Scene {
    /// IR readings of robot `i` (its neighbour list up to date) with the table `table`, the
    /// rays `dirs` (`rays` per sensor, averaged) and the deviates `zs` (zeros: no noise).
    pub(crate) fn ir(
        &self,
        i: usize,
        table: IrTable,
        dirs: &[(V2, V2)],
        rays: usize,
        zs: &[f64; 8],
    ) -> [u16; 8] {
        let range = table.range();
        let grid = table.grid();
        // What a ray that hits nothing within the range reads.
        let (v_miss, n_miss) = lookup_grid(grid, range);
        let rb = &self.robots[i];
        let (p, h) = (rb.p, rb.h);
        let mut out = [0u16; 8];
        let nbr: &[u32] = if rb.gap > IR_REACH { &[] } else { &rb.nbr };
        let robots_near = self
            .robots
            .iter()
            .enumerate()
            .any(|(j, q)| j != i && (q.p - p).norm2() < (IR_REACH + 2.0 * BODY_RADIUS).powi(2));
        let movers_near = self.movers.iter().any(|&k| {
            self.statics[k].geom.signed_distance(p) < IR_REACH + BODY_RADIUS + CONTACT_EPS
        });
        // Only shapes within the sensor ring's radius plus the range of the centre can be
        // hit (a conservative test: any other shape's rays return nothing), so the rays need
        // not test the rest of the neighbour list.
        let reach = IR_ORIGIN_RADIUS + range + 1e-6;
        let mut near = [0u32; NEAR_CAP];
        let mut n_near = 0;
        let listed = !nbr.is_empty();
        let nbr: &[u32] = if nbr.len() <= NEAR_CAP {
            for &k in nbr {
                let st = &self.statics[k as usize];
                let bound = reach + st.br;
                if st.active
                    && (st.bc - p).norm2() <= bound * bound
                    && st.geom.signed_distance(p) <= reach
                {
                    near[n_near] = k;
                    n_near += 1;
                }
            }
            &near[..n_near]
        } else {
            nbr
        };
        // With one ray per sensor a miss reads the last row exactly as below; with several,
        // the average of equal values is only taken on the full path (rounding).
        if (!listed || (rays == 1 && nbr.is_empty())) && !robots_near && !movers_near {
            // Nothing within reach: every sensor reads the table's last row.
            for (s, z) in zs.iter().enumerate() {
                out[s] = reading(v_miss, n_miss, *z);
            }
            return out;
        }
        // The rays in blocks of 8 (one block with one ray per sensor), shape by shape: each
        // ray's hit is the nearest of the shapes' (a minimum, so the order does not matter).
        let mut value = [0.0f64; 8];
        let mut rel = [0.0f64; 8];
        for (b, block) in dirs.chunks(RAY_BLOCK).enumerate() {
            let m = block.len();
            let mut os = [V2::default(); RAY_BLOCK];
            let mut us = [V2::default(); RAY_BLOCK];
            for (j, &(pos, dir)) in block.iter().enumerate() {
                os[j] = p + pos.rot(h);
                us[j] = dir.rot(h);
            }
            let mut best = [range; RAY_BLOCK];
            for &k in nbr {
                let st = &self.statics[k as usize];
                if st.active {
                    st.geom.lower_hits(&os[..m], &us[..m], &mut best[..m]);
                }
            }
            for &k in &self.movers {
                self.statics[k]
                    .geom
                    .lower_hits(&os[..m], &us[..m], &mut best[..m]);
            }
            for j in 0..m {
                let (o, u) = (os[j], us[j]);
                // A robot beyond `robots_near`'s distance is hit, if at all, beyond the range.
                if robots_near {
                    for (r, q) in self.robots.iter().enumerate() {
                        if r != i
                            && ray_may_meet_disc(o, u, q.p, BODY_RADIUS, best[j])
                            && let Some(t) = ray_circle(o, u, q.p, BODY_RADIUS)
                        {
                            best[j] = best[j].min(t);
                        }
                    }
                }
                let (v, n) = if best[j] == range {
                    (v_miss, n_miss)
                } else {
                    lookup_grid(grid, best[j])
                };
                // Sensor by sensor, its rays in order (the same sums).
                // (No integer division for the usual one ray per sensor.)
                let s = if rays == 1 {
                    b * RAY_BLOCK + j
                } else {
                    (b * RAY_BLOCK + j) / rays
                };
                value[s] += v;
                rel[s] += n;
            }
        }
        let inv = 1.0 / rays as f64;
        for (s, z) in zs.iter().enumerate() {
            out[s] = reading(value[s] * inv, rel[s] * inv, *z);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reach tests assume every sensor within `IR_ORIGIN_RADIUS` of the centre and the
    /// tables' range 7 cm.
    #[test]
    fn sensors_lie_within_the_origin_radius() {
        for pose in IR_POSES {
            assert!(pose.x.hypot(pose.y) < IR_ORIGIN_RADIUS, "{pose:?}");
        }
        for table in [IrTable::Old, IrTable::New] {
            assert_eq!(table.range(), 0.07);
        }
    }

    #[test]
    fn table_rows_and_thresholds() {
        assert_eq!(IrTable::Old.lookup(0.01).0, 2211.0);
        assert_eq!(IrTable::Old.lookup(0.03).0, 306.0);
        assert_eq!(IrTable::Old.lookup(0.2).0, 34.0);
        assert!((IrTable::Old.lookup(0.015).0 - (2211.0 + 676.0) / 2.0).abs() < 1e-9);
        // The paper's thresholds: 2400 ≈ 1 cm, 250 ≈ 3 cm (old table: 0.93 cm, 3.4 cm).
        let d2400 = IrTable::Old.distance_of(2400.0).unwrap_or(0.0);
        let d250 = IrTable::Old.distance_of(250.0).unwrap_or(0.0);
        assert!((d2400 - 0.00925).abs() < 0.0002, "{d2400}");
        assert!((d250 - 0.0339).abs() < 0.0003, "{d250}");
        let d140 = IrTable::Old.distance_of(140.0).unwrap_or(0.0);
        assert!((d140 - 0.043).abs() < 0.0005, "{d140}");
        assert_eq!(IrTable::New.lookup(0.005).0, 2133.33);
        assert!((IrTable::New.distance_of(2400.0).unwrap_or(0.0) - 0.0043).abs() < 0.0002);
    }

    #[test]
    fn grid_lookup_matches_the_rows() {
        for t in [IrTable::Old, IrTable::New] {
            for k in 0..=1000 {
                let d = f64::from(k) * 0.0001;
                let (a, b) = (t.lookup(d), t.lookup_rows(d));
                assert!((a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-12, "{d}");
            }
        }
    }

    #[test]
    fn gaussian_moments() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let n = 100_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = gaussian(rng.next_u32());
            s += z;
            s2 += z * z;
        }
        let mean = s / f64::from(n);
        let var = s2 / f64::from(n) - mean * mean;
        assert!(mean.abs() < 0.02, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
        // Known quantiles.
        assert!(gaussian(u32::MAX / 2).abs() < 1e-8);
        let p975 = (0.975 * 4_294_967_296.0 - 0.5) as u32;
        assert!(
            (gaussian(p975) - 1.959_964).abs() < 1e-5,
            "{}",
            gaussian(p975)
        );
        let p01 = (0.01 * 4_294_967_296.0 - 0.5) as u32;
        assert!(
            (gaussian(p01) + 2.326_348).abs() < 1e-5,
            "{}",
            gaussian(p01)
        );
    }
}
