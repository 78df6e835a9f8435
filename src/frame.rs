//! The robot-independent data that crosses every boundary: one sensor frame in, one wheel
//! command out, per 192 ms control cycle.
//!
//! Every wire protocol (e-puck1 advanced sercom, e-puck2 asercom2, e-puck2 WiFi) decodes into
//! [`SensorFrame`] and encodes from [`WheelCommand`]; the learning core consumes frames and
//! produces commands; the simulator's body is read into frames by the virtual robot. Nothing
//! here does I/O.

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// Which robot generation is on the other end of the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RobotModel {
    /// e-puck1 (dsPIC30F6014A), advanced sercom; wheel speed clamp ±1000 steps/s.
    #[default]
    Epuck1,
    /// e-puck2 (STM32F407 + ESP32), asercom2 over BT/USB or the WiFi protocol; clamp ±1100.
    Epuck2,
}

impl RobotModel {
    /// Firmware wheel-speed limit in steps/s (docs/protocols.md §1.6, §2.2).
    pub const fn speed_limit(self) -> i16 {
        match self {
            RobotModel::Epuck1 => 1000,
            RobotModel::Epuck2 => 1100,
        }
    }

    /// Clamp a wheel speed to this model's firmware limit.
    pub fn clamp_speed(self, v: i32) -> i16 {
        let lim = i32::from(self.speed_limit());
        v.clamp(-lim, lim) as i16
    }
}

/// A camera image as RGB888, row-major, decoded from the robot's RGB565 (or greyscale).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CameraImage {
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// `width * height` pixels, row-major, `[r, g, b]`.
    pub rgb: Vec<[u8; 3]>,
}

impl CameraImage {
    /// Decode one big-endian RGB565 pixel (docs/protocols.md §1.5): byte 0 = `RRRRRGGG`,
    /// byte 1 = `GGGBBBBB`.
    pub const fn rgb565_to_rgb888(b0: u8, b1: u8) -> [u8; 3] {
        [
            b0 & 0xF8,
            ((b0 & 0x07) << 5) | ((b1 & 0xE0) >> 3),
            (b1 & 0x1F) << 3,
        ]
    }

    /// Encode one pixel as big-endian RGB565 (the inverse of [`Self::rgb565_to_rgb888`] on
    /// the 565 grid).
    pub const fn rgb888_to_rgb565(p: [u8; 3]) -> [u8; 2] {
        let [r, g, b] = p;
        [(r & 0xF8) | (g >> 5), ((g & 0x1C) << 3) | (b >> 3)]
    }

    /// Pixel at column `x`, row `y`, if inside the image.
    pub fn pixel(&self, x: u16, y: u16) -> Option<[u8; 3]> {
        if x < self.width && y < self.height {
            self.rgb
                .get(usize::from(y) * usize::from(self.width) + usize::from(x))
                .copied()
        } else {
            None
        }
    }
}

/// What the controller wants read in one exchange.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SensorRequest {
    /// The 8 IR proximity values (always wanted by the paper's controllers).
    pub proximity: bool,
    /// The 8 ambient-light values.
    pub ambient: bool,
    /// A camera image.
    pub camera: bool,
    /// The wheel step counters.
    pub steps: bool,
}

impl SensorRequest {
    /// Proximity only.
    pub const PROXIMITY: SensorRequest = SensorRequest {
        proximity: true,
        ambient: false,
        camera: false,
        steps: false,
    };
    /// Proximity and the camera.
    pub const PROXIMITY_CAMERA: SensorRequest = SensorRequest {
        proximity: true,
        ambient: false,
        camera: true,
        steps: false,
    };
    /// The camera only (follow-up request when the IR showed no obstacle).
    pub const CAMERA: SensorRequest = SensorRequest {
        proximity: false,
        ambient: false,
        camera: true,
        steps: false,
    };
}

/// Extra e-puck2 readings (asercom2 `0xF8` / WiFi `0x02` payload, docs/protocols.md §3.4).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Epuck2Extras {
    /// Raw accelerometer x, y, z.
    pub acc: [i16; 3],
    /// Acceleration magnitude, orientation (deg), inclination (deg).
    pub acc_spherical: [f32; 3],
    /// Raw gyro x, y, z.
    pub gyro: [i16; 3],
    /// Magnetometer x, y, z in µT.
    pub magnetometer: [f32; 3],
    /// Temperature in °C.
    pub temperature: u8,
    /// Time-of-flight distance in mm.
    pub tof_mm: u16,
    /// Microphone volumes 0..3.
    pub mic: [u16; 4],
    /// Battery raw ADC (V = raw / 819.2).
    pub battery_raw: u16,
    /// micro-SD state (1 = usable).
    pub sd_state: u8,
    /// TV remote (RC5): check, address, data.
    pub rc5: [u8; 3],
    /// Selector position 0..15.
    pub selector: u8,
    /// Ground proximity 0..2.
    pub ground_prox: [i16; 3],
    /// Ground ambient 0..2.
    pub ground_ambient: [i16; 3],
    /// Button (WiFi only; 0 over BT/USB).
    pub button: u8,
}

/// One decoded sensor reading, the same for every robot model and link.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SensorFrame {
    /// IR proximity ps0..ps7 (clockwise from front-right), 0..4095, larger = closer.
    pub proximity: [u16; 8],
    /// Ambient light a0..a7 when requested (0 bright .. 4095 dark).
    pub ambient: Option<[u16; 8]>,
    /// Camera image when requested.
    pub image: Option<CameraImage>,
    /// When the image was captured, on the session's monotonic clock.
    pub image_captured_at: Option<Duration>,
    /// Left and right step counters, unwrapped from the firmware's 16 bits.
    pub steps: Option<[i64; 2]>,
    /// The extra e-puck2 readings, when the robot reports them.
    pub epuck2: Option<Epuck2Extras>,
}

/// The one actuator command per control cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct WheelCommand {
    /// Left wheel speed, steps/s (positive = forward). Clamped to the model limit on encode.
    pub left: i16,
    /// Right wheel speed, steps/s.
    pub right: i16,
    /// Ring LEDs 0..7 as a bitmask (bit n = LED n on).
    pub leds: u8,
}

impl WheelCommand {
    /// Both wheels stopped, LEDs off: the last thing the robot must receive.
    pub const STOP: WheelCommand = WheelCommand {
        left: 0,
        right: 0,
        leds: 0,
    };

    /// A command with the given speeds and no LEDs.
    pub const fn speeds(left: i16, right: i16) -> WheelCommand {
        WheelCommand {
            left,
            right,
            leds: 0,
        }
    }

    /// This command with both speeds clamped to the model's limit.
    pub fn clamped(self, model: RobotModel) -> WheelCommand {
        WheelCommand {
            left: model.clamp_speed(i32::from(self.left)),
            right: model.clamp_speed(i32::from(self.right)),
            leds: self.leds,
        }
    }

    /// True when both wheels are at rest.
    pub const fn is_stop(&self) -> bool {
        self.left == 0 && self.right == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb565_round_trip_on_the_grid() {
        for b0 in 0..=255u8 {
            for b1 in [0u8, 0x1F, 0xE0, 0xFF, 0x5A] {
                let p = CameraImage::rgb565_to_rgb888(b0, b1);
                assert_eq!(CameraImage::rgb888_to_rgb565(p), [b0, b1]);
            }
        }
        // pure blue, pure red
        assert_eq!(CameraImage::rgb565_to_rgb888(0x00, 0x1F), [0, 0, 248]);
        assert_eq!(CameraImage::rgb565_to_rgb888(0xF8, 0x00), [248, 0, 0]);
    }

    #[test]
    fn clamp_per_model() {
        let c = WheelCommand::speeds(1500, -1500);
        assert_eq!(
            c.clamped(RobotModel::Epuck1),
            WheelCommand::speeds(1000, -1000)
        );
        assert_eq!(
            c.clamped(RobotModel::Epuck2),
            WheelCommand::speeds(1100, -1100)
        );
    }
}
