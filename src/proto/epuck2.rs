//! The two e-puck2 blocks shared by asercom2 (`0xF7`/`0xF8`, docs/protocols.md §2.3–2.4) and
//! the WiFi protocol (§3.3–3.4): the 19-byte actuator block and the 103/104-byte sensor block.

use crate::frame::{Epuck2Extras, RobotModel, WheelCommand};

/// Size of the actuator block (`0xF7` arguments, WiFi command bytes 2..=20).
pub const ACTUATORS_LEN: usize = 19;
/// Size of the asercom2 `0xF8` reply (§2.3).
pub const SENSORS_LEN_SERIAL: usize = 103;
/// Size of the WiFi `0x02` payload (§3.4): the serial block plus the button and a reserved byte.
pub const SENSORS_LEN_WIFI: usize = 104;

/// The e-puck2 "set all actuators" block (docs/protocols.md §2.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Actuators {
    /// bit0 calibrate IR, bit1 on-board obstacle avoidance, bit2 speeds are step presets.
    pub settings: u8,
    /// Left speed (steps/s) or step preset.
    pub left: i16,
    /// Right speed (steps/s) or step preset.
    pub right: i16,
    /// bit0 LED1, bit1 LED3, bit2 LED5, bit3 LED7, bit4 body, bit5 front.
    pub leds: u8,
    /// RGB of LED2, LED4, LED6, LED8, each 0..=100.
    pub rgb: [[u8; 3]; 4],
    /// Sound bitmask (bit5 = stop).
    pub sound: u8,
}

impl Actuators {
    /// Settings bit 2: bytes 1–4 preset the step counters instead of setting speeds.
    pub const SETTINGS_STEPS: u8 = 0b100;

    /// The block for one wheel command: speeds clamped to the model's limit; ring LEDs
    /// 0, 2, 4, 6 map to the red LED1/3/5/7 and 1, 3, 5, 7 to the RGB LEDs (lit red).
    pub fn from_command(cmd: WheelCommand, model: RobotModel) -> Actuators {
        let c = cmd.clamped(model);
        let mut leds = 0u8;
        let mut rgb = [[0u8; 3]; 4];
        for (i, slot) in rgb.iter_mut().enumerate() {
            if c.leds & (1 << (2 * i)) != 0 {
                leds |= 1 << i;
            }
            if c.leds & (1 << (2 * i + 1)) != 0 {
                *slot = [100, 0, 0];
            }
        }
        Actuators {
            settings: 0,
            left: c.left,
            right: c.right,
            leds,
            rgb,
            sound: 0,
        }
    }

    /// The ring-LED bitmask of [`WheelCommand::leds`] this block lights (inverse of
    /// [`Self::from_command`]; an RGB LED counts as on when any channel is non-zero).
    pub fn ring_leds(&self) -> u8 {
        let mut m = 0u8;
        for i in 0..4 {
            if self.leds & (1 << i) != 0 {
                m |= 1 << (2 * i);
            }
            if self.rgb[i] != [0, 0, 0] {
                m |= 1 << (2 * i + 1);
            }
        }
        m
    }

    /// Serialise to the 19 wire bytes.
    pub fn to_bytes(&self) -> [u8; ACTUATORS_LEN] {
        let mut b = [0u8; ACTUATORS_LEN];
        b[0] = self.settings;
        b[1..3].copy_from_slice(&self.left.to_le_bytes());
        b[3..5].copy_from_slice(&self.right.to_le_bytes());
        b[5] = self.leds;
        for (i, c) in self.rgb.iter().enumerate() {
            b[6 + 3 * i..9 + 3 * i].copy_from_slice(c);
        }
        b[18] = self.sound;
        b
    }

    /// Parse the 19 wire bytes.
    pub fn from_bytes(b: &[u8; ACTUATORS_LEN]) -> Actuators {
        let mut rgb = [[0u8; 3]; 4];
        for (i, c) in rgb.iter_mut().enumerate() {
            c.copy_from_slice(&b[6 + 3 * i..9 + 3 * i]);
        }
        Actuators {
            settings: b[0],
            left: i16::from_le_bytes([b[1], b[2]]),
            right: i16::from_le_bytes([b[3], b[4]]),
            leds: b[5],
            rgb,
            sound: b[18],
        }
    }
}

/// The e-puck2 "get all sensors" block (asercom2 `0xF8` reply, WiFi `0x02` payload; §3.4).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AllSensors {
    /// Proximity 0..7 (offset 37).
    pub proximity: [u16; 8],
    /// Ambient 0..7 (offset 53).
    pub ambient: [u16; 8],
    /// Step counters, low 16 bits (offset 79).
    pub steps: [i16; 2],
    /// Everything else the robot reports.
    pub extras: Epuck2Extras,
}

fn i16_at(b: &[u8], o: usize) -> i16 {
    i16::from_le_bytes([b[o], b[o + 1]])
}
fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}
fn f32_at(b: &[u8], o: usize) -> f32 {
    f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

impl AllSensors {
    /// Parse a 103-byte (serial) or 104-byte (WiFi, with the button at 102) block.
    /// Returns `None` for any other length.
    pub fn from_bytes(b: &[u8]) -> Option<AllSensors> {
        if b.len() != SENSORS_LEN_SERIAL && b.len() != SENSORS_LEN_WIFI {
            return None;
        }
        let mut s = AllSensors::default();
        let e = &mut s.extras;
        for i in 0..3 {
            e.acc[i] = i16_at(b, 2 * i);
            e.acc_spherical[i] = f32_at(b, 6 + 4 * i);
            e.gyro[i] = i16_at(b, 18 + 2 * i);
            e.magnetometer[i] = f32_at(b, 24 + 4 * i);
            e.ground_prox[i] = i16_at(b, 90 + 2 * i);
            e.ground_ambient[i] = i16_at(b, 96 + 2 * i);
            e.rc5[i] = b[86 + i];
        }
        e.temperature = b[36];
        for i in 0..8 {
            s.proximity[i] = u16_at(b, 37 + 2 * i);
            s.ambient[i] = u16_at(b, 53 + 2 * i);
        }
        e.tof_mm = u16_at(b, 69);
        for i in 0..4 {
            e.mic[i] = u16_at(b, 71 + 2 * i);
        }
        s.steps = [i16_at(b, 79), i16_at(b, 81)];
        e.battery_raw = u16_at(b, 83);
        e.sd_state = b[85];
        e.selector = b[89];
        e.button = if b.len() == SENSORS_LEN_WIFI {
            b[102]
        } else {
            0
        };
        Some(s)
    }

    /// Serialise to `len` bytes (103 serial, 104 WiFi); the button goes to byte 102 only on
    /// WiFi. Other lengths are treated as 104.
    pub fn to_bytes(&self, len: usize) -> Vec<u8> {
        let len = if len == SENSORS_LEN_SERIAL {
            SENSORS_LEN_SERIAL
        } else {
            SENSORS_LEN_WIFI
        };
        let mut b = vec![0u8; len];
        let e = &self.extras;
        for i in 0..3 {
            b[2 * i..2 * i + 2].copy_from_slice(&e.acc[i].to_le_bytes());
            b[6 + 4 * i..10 + 4 * i].copy_from_slice(&e.acc_spherical[i].to_le_bytes());
            b[18 + 2 * i..20 + 2 * i].copy_from_slice(&e.gyro[i].to_le_bytes());
            b[24 + 4 * i..28 + 4 * i].copy_from_slice(&e.magnetometer[i].to_le_bytes());
            b[90 + 2 * i..92 + 2 * i].copy_from_slice(&e.ground_prox[i].to_le_bytes());
            b[96 + 2 * i..98 + 2 * i].copy_from_slice(&e.ground_ambient[i].to_le_bytes());
            b[86 + i] = e.rc5[i];
        }
        b[36] = e.temperature;
        for i in 0..8 {
            b[37 + 2 * i..39 + 2 * i].copy_from_slice(&self.proximity[i].to_le_bytes());
            b[53 + 2 * i..55 + 2 * i].copy_from_slice(&self.ambient[i].to_le_bytes());
        }
        b[69..71].copy_from_slice(&e.tof_mm.to_le_bytes());
        for i in 0..4 {
            b[71 + 2 * i..73 + 2 * i].copy_from_slice(&e.mic[i].to_le_bytes());
        }
        b[79..81].copy_from_slice(&self.steps[0].to_le_bytes());
        b[81..83].copy_from_slice(&self.steps[1].to_le_bytes());
        b[83..85].copy_from_slice(&e.battery_raw.to_le_bytes());
        b[85] = e.sd_state;
        b[89] = e.selector;
        if len == SENSORS_LEN_WIFI {
            b[102] = e.button;
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actuator_layout_matches_reference() {
        let a = Actuators {
            settings: 0,
            left: 300,
            right: -300,
            leds: 0b10_0001,
            rgb: [[1, 2, 3], [4, 5, 6], [7, 8, 9], [10, 11, 12]],
            sound: 0x20,
        };
        let b = a.to_bytes();
        assert_eq!(&b[..6], &[0x00, 0x2C, 0x01, 0xD4, 0xFE, 0x21]);
        assert_eq!(b[6], 1);
        assert_eq!(b[17], 12);
        assert_eq!(b[18], 0x20);
        assert_eq!(Actuators::from_bytes(&b), a);
    }

    #[test]
    fn ring_leds_round_trip() {
        for m in 0..=255u8 {
            let a = Actuators::from_command(
                WheelCommand {
                    left: 0,
                    right: 0,
                    leds: m,
                },
                RobotModel::Epuck2,
            );
            assert_eq!(a.ring_leds(), m);
        }
    }

    #[test]
    fn sensors_offsets() {
        let mut s = AllSensors::default();
        s.proximity[0] = 0x0102;
        s.ambient[7] = 0x0A0B;
        s.steps = [-2, 7];
        s.extras.button = 1;
        s.extras.selector = 15;
        let b = s.to_bytes(SENSORS_LEN_WIFI);
        assert_eq!(b.len(), 104);
        assert_eq!(&b[37..39], &[0x02, 0x01]);
        assert_eq!(&b[67..69], &[0x0B, 0x0A]);
        assert_eq!(&b[79..83], &[0xFE, 0xFF, 0x07, 0x00]);
        assert_eq!(b[89], 15);
        assert_eq!(b[102], 1);
        assert_eq!(AllSensors::from_bytes(&b), Some(s));
        let serial = s.to_bytes(SENSORS_LEN_SERIAL);
        assert_eq!(serial.len(), 103);
        assert_eq!(
            AllSensors::from_bytes(&serial).map(|x| x.extras.button),
            Some(0)
        );
    }
}
