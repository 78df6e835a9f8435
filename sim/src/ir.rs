//! The IR proximity model: sensor poses (ps0..ps7) and the calibrated Webots lookup tables.
//!
//! A reading is the table value at the ray's hit distance, linearly interpolated between
//! rows, plus Gaussian noise with σ = (the row's relative noise, also interpolated) × value,
//! rounded and clamped to 0..4095 (algorithm-notes.md Appendix A). Beyond the last row the
//! last row holds (Webots behaviour).

use serde::{Deserialize, Serialize};

/// Which calibrated Webots lookup table the IR sensors use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IrTable {
    /// The older Webots calibration (default): 2211 at 1 cm, 306 at 3 cm, so the paper's
    /// thresholds 2400 and 250 fall near 0.93 cm and 3.4 cm (algorithm-notes.md Appendix A).
    #[default]
    Old,
    /// The current Webots (R2022a) `E-puckDistanceSensor.proto` table
    /// (epuck-protocols.md §4.4): 1466 at 1 cm, 235 at 3 cm.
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
    #[inline]
    pub fn lookup(self, d: f64) -> (f64, f64) {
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

/// Sensor poses ps0..ps7 from Webots `E-puck.proto` (epuck-protocols.md §4.3), clockwise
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

/// A standard normal deviate from two uniform `u32`s (Box–Muller, cosine branch).
#[inline]
pub fn gaussian(a: u32, b: u32) -> f64 {
    // u1 in (0, 1], u2 in [0, 1).
    let u1 = (f64::from(a) + 1.0) * (1.0 / 4_294_967_296.0);
    let u2 = f64::from(b) * (1.0 / 4_294_967_296.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A reading from a noise-free value, its relative noise and a standard normal deviate.
#[inline]
pub fn reading(value: f64, rel_noise: f64, z: f64) -> u16 {
    (value + rel_noise * value * z).round().clamp(0.0, 4095.0) as u16
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn gaussian_moments() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let n = 100_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = gaussian(rng.next_u32(), rng.next_u32());
            s += z;
            s2 += z * z;
        }
        let mean = s / f64::from(n);
        let var = s2 / f64::from(n) - mean * mean;
        assert!(mean.abs() < 0.02, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
    }
}
