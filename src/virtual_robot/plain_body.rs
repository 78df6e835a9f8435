//! A small deterministic stand-in body: a differential-drive e-puck in a square arena with
//! one red target post, no noise. Used by tests and the bench so that the link can be tested
//! without the simulator; `epuckd virtual-robot --world` uses the real simulator.

use std::f32::consts::PI;
use std::time::Duration;

use epuck_sim::Body;

/// Metres per wheel step (41 mm wheel, 1000 steps per turn; docs/protocols.md §4.1).
const STEP_M: f64 = 0.041 * std::f64::consts::PI / 1000.0;
/// Wheel separation in metres.
const AXLE_M: f64 = 0.053;
/// Body radius in metres.
const RADIUS_M: f32 = 0.037;
/// IR sensor yaws ps0..ps7 in radians (+ = left; §4.3).
const IR_YAW_DEG: [f32; 8] = [-17.2, -45.9, -90.0, -151.5, 151.2, 90.0, 45.8, 17.1];
/// IR range: beyond this distance from the body surface the reading is 0.
const IR_RANGE_M: f32 = 0.07;

/// The stand-in body (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PlainBody {
    /// Arena half-size in metres (walls at ±half).
    pub half: f32,
    /// Pose: x, y (m), heading (rad).
    pub pose: (f64, f64, f64),
    /// Target post position (m); the camera sees it red, everything else grey.
    pub target: (f32, f32),
    speeds: [i16; 2],
    steps: [f64; 2],
    time: Duration,
    ambient_level: u16,
}

impl Default for PlainBody {
    fn default() -> Self {
        PlainBody::new()
    }
}

impl PlainBody {
    /// A robot at the centre of a 1 m × 1 m arena facing +x, with the target post ahead.
    pub fn new() -> PlainBody {
        PlainBody {
            half: 0.5,
            pose: (0.0, 0.0, 0.0),
            target: (0.4, 0.0),
            speeds: [0, 0],
            steps: [0.0, 0.0],
            time: Duration::ZERO,
            ambient_level: 3900,
        }
    }

    /// Place the robot.
    pub fn with_pose(mut self, x: f64, y: f64, heading: f64) -> PlainBody {
        self.pose = (x, y, heading);
        self
    }

    /// The wheel speeds last set.
    pub fn wheel_speeds(&self) -> [i16; 2] {
        self.speeds
    }

    /// Distance from (x, y) along `dir` to the arena wall.
    fn ray_to_wall(&self, x: f32, y: f32, dir: f32) -> f32 {
        let (dx, dy) = (dir.cos(), dir.sin());
        let mut t = f32::INFINITY;
        for (p, d) in [(x, dx), (y, dy)] {
            if d > 1e-6 {
                t = t.min((self.half - p) / d);
            } else if d < -1e-6 {
                t = t.min((-self.half - p) / d);
            }
        }
        t.max(0.0)
    }
}

impl Body for PlainBody {
    fn set_wheel_speeds(&mut self, left: i16, right: i16) {
        self.speeds = [left, right];
    }

    fn advance(&mut self, dt: Duration) {
        let s = dt.as_secs_f64();
        let l = f64::from(self.speeds[0]) * s;
        let r = f64::from(self.speeds[1]) * s;
        self.steps[0] += l;
        self.steps[1] += r;
        let (x, y, th) = self.pose;
        let d = (l + r) / 2.0 * STEP_M;
        let dth = (r - l) * STEP_M / AXLE_M;
        let mid = th + dth / 2.0;
        let lim = f64::from(self.half - RADIUS_M);
        self.pose = (
            (x + d * mid.cos()).clamp(-lim, lim),
            (y + d * mid.sin()).clamp(-lim, lim),
            (th + dth).rem_euclid(2.0 * std::f64::consts::PI),
        );
        self.time += dt;
    }

    fn sim_time(&self) -> Duration {
        self.time
    }

    fn proximity(&mut self) -> [u16; 8] {
        let (x, y, th) = (self.pose.0 as f32, self.pose.1 as f32, self.pose.2 as f32);
        std::array::from_fn(|i| {
            let dir = th + IR_YAW_DEG[i].to_radians();
            let d = self.ray_to_wall(x, y, dir) - RADIUS_M;
            if d >= IR_RANGE_M {
                0
            } else {
                let f = 1.0 - d.max(0.0) / IR_RANGE_M;
                (4095.0 * f * f).round() as u16
            }
        })
    }

    fn ambient(&mut self) -> [u16; 8] {
        [self.ambient_level; 8]
    }

    fn camera(&mut self, width: u16, height: u16, fov_rad: f32) -> Vec<u16> {
        const RED: u16 = 0xF800;
        const GREY: u16 = 0x8410;
        let (x, y, th) = (self.pose.0 as f32, self.pose.1 as f32, self.pose.2 as f32);
        let bearing = (self.target.1 - y).atan2(self.target.0 - x) - th;
        let bearing = (bearing + PI).rem_euclid(2.0 * PI) - PI;
        let dist = ((self.target.0 - x).powi(2) + (self.target.1 - y).powi(2)).sqrt();
        // The post is 2 cm wide.
        let half_width = (0.01 / dist.max(0.01)).atan();
        let mut px = Vec::with_capacity(usize::from(width) * usize::from(height));
        for _ in 0..height {
            for i in 0..width {
                // Column i looks at angle +fov/2 (left) .. -fov/2 (right).
                let a = fov_rad * (0.5 - (f32::from(i) + 0.5) / f32::from(width.max(1)));
                px.push(
                    if (a - bearing).abs()
                        <= half_width.max(fov_rad / f32::from(width.max(1)) / 2.0)
                    {
                        RED
                    } else {
                        GREY
                    },
                );
            }
        }
        px
    }

    fn steps(&self) -> [i32; 2] {
        [self.steps[0].round() as i32, self.steps[1].round() as i32]
    }

    fn set_steps(&mut self, left: i32, right: i32) {
        self.steps = [f64::from(left), f64::from(right)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drives_and_counts_steps() {
        let mut b = PlainBody::new();
        b.set_wheel_speeds(500, 500);
        b.advance(Duration::from_millis(200));
        assert_eq!(b.steps(), [100, 100]);
        assert!(b.pose.0 > 0.0);
        assert_eq!(b.sim_time(), Duration::from_millis(200));
    }

    #[test]
    fn sees_wall_and_target() {
        let mut b = PlainBody::new().with_pose(0.45 - 0.0, 0.0, 0.0);
        let p = b.proximity();
        assert!(p[0] > 0 && p[7] > 0, "{p:?}");
        assert_eq!(p[3], 0);
        let mut b = PlainBody::new();
        let img = b.camera(15, 3, 0.3);
        assert_eq!(img.len(), 45);
        assert_eq!(img[7], 0xF800, "target dead ahead in the middle column");
        assert_eq!(img[0], 0x8410);
    }
}
