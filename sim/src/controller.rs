//! A tiny built-in wander / avoid / go-to-blue controller: the wandering dummies' brain, and
//! the driver of the bench and of `epuckd sim render`. Not the paper's controllers (those
//! live in `epuckd`).

use std::time::Duration;

use rand::{Rng, RngExt};
use serde::Serialize;

use crate::body::Body;
use crate::epuck::CONTROL_PERIOD;

/// IR value above which something is "near" (the paper's 250, §4.1).
pub const NEAR: u16 = 250;
/// IR value above which it is a collision (the paper's 2400).
pub const COLLISION: u16 = 2400;

/// Braitenberg-style wander and avoid, steering to blue when it sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct WanderAvoid {
    /// Cruise speed (steps/s).
    pub speed: i16,
    bias: f64,
    ticks_left: u32,
    escape: u32,
    escape_dir: i16,
    seen: Option<(f64, u32)>,
}

impl WanderAvoid {
    /// A controller cruising at `speed` steps/s.
    pub fn new(speed: i16) -> WanderAvoid {
        WanderAvoid {
            speed,
            bias: 0.0,
            ticks_left: 0,
            escape: 0,
            escape_dir: 1,
            seen: None,
        }
    }

    /// One 192 ms control step: IR readings and the blue blob's horizontal offset (−1 left ..
    /// +1 right, `None` if no blue seen) → wheel speeds (left, right).
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        prox: &[u16; 8],
        blue: Option<f64>,
        rng: &mut R,
    ) -> (i16, i16) {
        let s = f64::from(self.speed);
        // Remember blue for a second: the camera is not read while an obstacle is near.
        let blue = match (blue, self.seen) {
            (Some(x), _) => {
                self.seen = Some((x, 15));
                Some(x)
            }
            (None, Some((x, n))) if n > 0 => {
                self.seen = Some((x, n - 1));
                Some(x)
            }
            _ => {
                self.seen = None;
                None
            }
        };
        let right = prox[0].max(prox[1]).max(prox[2]);
        let left = prox[5].max(prox[6]).max(prox[7]);
        let front = prox[0].max(prox[7]).max(prox[1]).max(prox[6]);
        if self.escape > 0 {
            self.escape -= 1;
            let t = (s * 0.8) as i16 * self.escape_dir;
            return (-t, t);
        }
        if front >= COLLISION {
            // Back out with a turn away from the closer side.
            self.escape = 3;
            self.escape_dir = if right > left { 1 } else { -1 };
            return ((-s * 0.6) as i16, (-s * 0.6) as i16);
        }
        if let Some(x) = blue
            && prox[0].max(prox[7]) < NEAR
        {
            // Heading for blue with a clear front: squeeze past side obstacles (doors).
            let x = x.clamp(-1.0, 1.0);
            let side = (f64::from(left) - f64::from(right)) / f64::from(COLLISION);
            let x = (x + side).clamp(-1.0, 1.0);
            return ((s * (1.0 + 0.6 * x)) as i16, (s * (1.0 - 0.6 * x)) as i16);
        }
        if right.max(left) >= NEAR {
            // Turn away from the nearer side, slowing down the closer it is.
            let k = (f64::from(right.max(left)) / f64::from(COLLISION)).min(1.0);
            let fwd = s * (1.0 - 0.8 * k);
            let turn = s * (0.3 + 0.7 * k);
            return if right >= left {
                ((fwd - turn) as i16, (fwd + turn) as i16)
            } else {
                ((fwd + turn) as i16, (fwd - turn) as i16)
            };
        }
        if let Some(x) = blue {
            let x = x.clamp(-1.0, 1.0);
            return ((s * (1.0 + 0.6 * x)) as i16, (s * (1.0 - 0.6 * x)) as i16);
        }
        if self.ticks_left == 0 {
            self.ticks_left = rng.random_range(5..25);
            self.bias = rng.random_range(-0.35..0.35);
        }
        self.ticks_left -= 1;
        (
            (s * (1.0 - self.bias)) as i16,
            (s * (1.0 + self.bias)) as i16,
        )
    }
}

/// Is this RGB565 pixel blue (the blob finder's colour)?
#[inline]
pub fn is_blue(px: u16) -> bool {
    let r = px >> 11;
    let g = (px >> 5) & 0x3F;
    let b = px & 0x1F;
    b >= 20 && r < 10 && g < 24
}

/// Horizontal offset of the blue pixels' centroid in the middle row of a `width`-wide RGB565
/// image: −1 (left edge) .. +1 (right edge), `None` if no pixel there is blue.
pub fn blue_offset(pixels: &[u16], width: u16) -> Option<f64> {
    let w = usize::from(width.max(1));
    let rows = pixels.len() / w;
    let mid = pixels.get(rows / 2 * w..(rows / 2 + 1) * w).unwrap_or(&[]);
    let (mut n, mut sum) = (0usize, 0usize);
    for (x, &px) in mid.iter().enumerate() {
        if is_blue(px) {
            n += 1;
            sum += x;
        }
    }
    (n > 0).then(|| (sum as f64 / n as f64 + 0.5) / w as f64 * 2.0 - 1.0)
}

/// How a [`drive`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DriveEnd {
    /// Crossed the finish line.
    Finished,
    /// Reached the target.
    TargetReached,
    /// Ran out of time.
    TimeUp,
}

/// A simulated body whose supervisor knows when the mission is over ([`crate::Sim`]).
pub trait Mission {
    /// The robot crossed the finish line this run.
    fn finished(&self) -> bool;
    /// The robot reached the target this run.
    fn target_reached(&self) -> bool;
}

/// Drive the mission robot with `ctrl` in the paper's 192 ms cycle (IR every cycle, the
/// 15×3 / 0.3 rad camera only when no obstacle is near, §4.2) for up to `limit` of
/// simulated time, or until the finish line or target. Returns how it ended and the number
/// of control cycles.
pub fn drive<S: Body + Mission + ?Sized, R: Rng + ?Sized>(
    sim: &mut S,
    ctrl: &mut WanderAvoid,
    rng: &mut R,
    limit: Duration,
) -> (DriveEnd, u64) {
    let mut cycles = 0;
    let mut img = Vec::new();
    loop {
        if sim.finished() {
            return (DriveEnd::Finished, cycles);
        }
        if sim.target_reached() {
            return (DriveEnd::TargetReached, cycles);
        }
        if sim.sim_time() >= limit {
            return (DriveEnd::TimeUp, cycles);
        }
        let prox = sim.proximity();
        let near = prox.iter().any(|&v| v >= NEAR);
        let blue = if near {
            None
        } else {
            sim.camera_into(15, 3, 0.3, &mut img);
            blue_offset(&img, 15)
        };
        let (l, r) = ctrl.step(&prox, blue, rng);
        sim.set_wheel_speeds(l, r);
        sim.advance(CONTROL_PERIOD);
        cycles += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rgb565;

    #[test]
    fn blue_offsets() {
        let b = rgb565([0, 0, 255]);
        let g = rgb565([200, 200, 200]);
        let mut img = vec![g; 15 * 3];
        assert_eq!(blue_offset(&img, 15), None);
        img[15 + 7] = b;
        assert_eq!(blue_offset(&img, 15), Some(0.0));
        img[15 + 7] = g;
        img[15] = b;
        assert!(blue_offset(&img, 15).is_some_and(|x| x < -0.9));
    }
}
