//! The simulated e-puck's fixed model: body and wheel dimensions (Webots' `E-puck.proto`,
//! docs/protocols.md §4.1), the fixed 24 ms substep inside the paper's 192 ms control period
//! (§4.2), the two wheel-speed units (§3), the pose type and the camera's pixel format.
//!
//! This module sits at the bottom of the crate: the world, the controller, the sensors and
//! the stepper all read these constants, and it reads nothing of theirs.

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// The e-puck's body radius (m), Webots' bounding cylinder (docs/protocols.md §4.1).
pub const BODY_RADIUS: f64 = 0.037;
/// Wheel radius (m).
pub const WHEEL_RADIUS: f64 = 0.0205;
/// Wheel separation (m).
pub const AXLE: f64 = 0.053;
/// The fixed physics substep: 24 ms, so one 192 ms control period is exactly 8 substeps.
pub const SUBSTEP: Duration = Duration::from_millis(SUBSTEP_MS as u64);
/// The substep in milliseconds (the step counters integrate in milli-steps).
pub(crate) const SUBSTEP_MS: i64 = 24;
/// The paper's control period (§4.2): 192 ms.
pub const CONTROL_PERIOD: Duration = Duration::from_millis(192);
/// The substep in nanoseconds (the exact clock).
pub(crate) const SUBSTEP_NS: u64 = SUBSTEP_MS as u64 * 1_000_000;
/// The substep in seconds.
pub(crate) const SUBSTEP_S: f64 = SUBSTEP_MS as f64 / 1000.0;
/// Substeps per control period.
pub const SUBSTEPS_PER_TICK: u64 = 8;
/// Rad/s per speed unit for real e-puck steps/s: 2π / 1000.
pub const RAD_PER_STEP: f64 = std::f64::consts::TAU / 1000.0;
/// Rad/s per speed unit in the paper's Webots setup (§3): 0.00683.
pub const RAD_PER_WEBOTS_UNIT: f64 = 0.00683;
/// A gap at or below this (m) counts as physical contact.
pub const CONTACT_EPS: f64 = 1e-4;
/// E-puck colour for the camera.
pub const EPUCK_COLOUR: [u8; 3] = [60, 130, 70];

/// Speed unit of [`crate::Body::set_wheel_speeds`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpeedUnit {
    /// Real e-puck steps/s: 1000 steps per wheel turn (6.283 rad/s at 1000).
    #[default]
    Steps,
    /// The paper's Webots unit (§3): 0.00683 rad/s (6.83 rad/s at 1000).
    Webots,
}

impl SpeedUnit {
    /// Wheel angular speed (rad/s) per unit.
    pub fn rad_per_unit(self) -> f64 {
        match self {
            SpeedUnit::Steps => RAD_PER_STEP,
            SpeedUnit::Webots => RAD_PER_WEBOTS_UNIT,
        }
    }
}

/// A robot pose.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Pose {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading (rad, counter-clockwise from east).
    pub heading: f64,
}

/// `[r, g, b]` → RGB565 (`RRRRRGGGGGGBBBBB`).
pub const fn rgb565(c: [u8; 3]) -> u16 {
    ((c[0] as u16 >> 3) << 11) | ((c[1] as u16 >> 2) << 5) | (c[2] as u16 >> 3)
}
