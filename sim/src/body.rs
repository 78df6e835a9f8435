//! The small interface between a simulated (or stand-in) e-puck body and the virtual robot
//! firmware that speaks the wire protocols on top of it.

use std::time::Duration;

/// A physical (simulated) e-puck as its firmware sees it.
///
/// Units are the firmware's: wheel speeds in steps/s (1000 steps per wheel turn), IR and
/// ambient as 0..4095, the camera as big-endian-agnostic RGB565 values.
pub trait Body {
    /// Set the wheel speeds in steps/s. The caller has already clamped them to the model
    /// limit (±1000 e-puck1, ±1100 e-puck2). They hold until the next call.
    fn set_wheel_speeds(&mut self, left: i16, right: i16);

    /// Advance simulated time by `dt`, moving the robot (and the rest of the world).
    fn advance(&mut self, dt: Duration);

    /// Simulated time since the start of the current run.
    fn sim_time(&self) -> Duration;

    /// The 8 IR proximity readings ps0..ps7 now (0..4095, larger = closer), with sensor noise.
    fn proximity(&mut self) -> [u16; 8];

    /// The 8 ambient-light readings now (0 bright .. 4095 dark).
    fn ambient(&mut self) -> [u16; 8];

    /// A camera image now: `width × height` RGB565 pixels (as `u16`, `RRRRRGGGGGGBBBBB`),
    /// row-major, covering a horizontal field of view of `fov_rad` centred on the heading.
    fn camera(&mut self, width: u16, height: u16, fov_rad: f32) -> Vec<u16>;

    /// [`Self::camera`] into `out` (cleared first), so that a caller taking an image every
    /// cycle can reuse one buffer. The default copies [`Self::camera`]'s image.
    fn camera_into(&mut self, width: u16, height: u16, fov_rad: f32, out: &mut Vec<u16>) {
        out.clear();
        out.extend(self.camera(width, height, fov_rad));
    }

    /// Left and right step counters (full width; the firmware reports the low 16 bits).
    fn steps(&self) -> [i32; 2];

    /// Preset the step counters (`-'P'`).
    fn set_steps(&mut self, left: i32, right: i32);
}
