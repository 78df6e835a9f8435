//! A simulated body shared between the virtual robot (which drives it from the wire) and the
//! daemon's run bookkeeping (which reads its clock and asks the supervisor to re-place
//! everything between runs), with an optional time-scale factor for `--speed X`.

use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use epuck_sim::Body;

/// A [`Body`] behind an `Arc<Mutex<_>>`; every clone is the same body.
///
/// `speed` scales the time the virtual robot advances the body by: with `--speed 10` the
/// loop ticks every 19.2 ms of real time and the body advances 192 ms per tick.
#[derive(Debug)]
pub struct SharedBody<B> {
    inner: Arc<Mutex<B>>,
    speed: f64,
}

impl<B> Clone for SharedBody<B> {
    fn clone(&self) -> Self {
        SharedBody {
            inner: Arc::clone(&self.inner),
            speed: self.speed,
        }
    }
}

impl<B> SharedBody<B> {
    /// Share `body`, advancing it `speed` times faster than the time it is given.
    pub fn new(body: B, speed: f64) -> Self {
        SharedBody {
            inner: Arc::new(Mutex::new(body)),
            speed,
        }
    }

    /// Lock the body (a poisoned lock is still usable: the body has no invariants a panic
    /// elsewhere could break halfway).
    pub fn lock(&self) -> MutexGuard<'_, B> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl<B: Body> Body for SharedBody<B> {
    fn set_wheel_speeds(&mut self, left: i16, right: i16) {
        self.lock().set_wheel_speeds(left, right);
    }
    fn advance(&mut self, dt: Duration) {
        let dt = if self.speed == 1.0 {
            dt
        } else {
            dt.mul_f64(self.speed)
        };
        self.lock().advance(dt);
    }
    fn sim_time(&self) -> Duration {
        self.lock().sim_time()
    }
    fn proximity(&mut self) -> [u16; 8] {
        self.lock().proximity()
    }
    fn ambient(&mut self) -> [u16; 8] {
        self.lock().ambient()
    }
    fn camera(&mut self, width: u16, height: u16, fov_rad: f32) -> Vec<u16> {
        self.lock().camera(width, height, fov_rad)
    }
    fn camera_into(&mut self, width: u16, height: u16, fov_rad: f32, out: &mut Vec<u16>) {
        self.lock().camera_into(width, height, fov_rad, out);
    }
    fn steps(&self) -> [i32; 2] {
        self.lock().steps()
    }
    fn set_steps(&mut self, left: i32, right: i32) {
        self.lock().set_steps(left, right);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default)]
    struct Clock(Duration);

    impl Body for Clock {
        fn set_wheel_speeds(&mut self, _: i16, _: i16) {}
        fn advance(&mut self, dt: Duration) {
            self.0 += dt;
        }
        fn sim_time(&self) -> Duration {
            self.0
        }
        fn proximity(&mut self) -> [u16; 8] {
            [0; 8]
        }
        fn ambient(&mut self) -> [u16; 8] {
            [0; 8]
        }
        fn camera(&mut self, _: u16, _: u16, _: f32) -> Vec<u16> {
            Vec::new()
        }
        fn steps(&self) -> [i32; 2] {
            [0; 2]
        }
        fn set_steps(&mut self, _: i32, _: i32) {}
    }

    #[test]
    fn clones_share_one_body_and_speed_scales_time() {
        let mut a = SharedBody::new(Clock::default(), 10.0);
        let b = a.clone();
        a.advance(Duration::from_millis(192) / 10);
        assert_eq!(b.sim_time(), Duration::from_millis(192));
    }
}
