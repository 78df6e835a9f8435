//! The advanced-sercom / asercom2 command set, shared by the PC side (the codec) and
//! the robot-side parser model: command bytes, each command's argument and reply lengths per
//! robot generation, the image buffers and the stop (docs/protocols.md §1.2–1.6, §2.2).

use bytes::{BufMut, BytesMut};

use super::super::epuck2::{ACTUATORS_LEN, Actuators, SENSORS_LEN_SERIAL};
use crate::frame::RobotModel;

/// Binary command bytes (`-'X'` as a signed char, §1.4 and §2.2).
pub mod cmd {
    /// `-'D'` set speed (4 argument bytes).
    pub const SET_SPEED: u8 = 0xBC;
    /// `-'E'` get the commanded speeds (4-byte reply).
    pub const GET_SPEED: u8 = 0xBB;
    /// `-'N'` proximity (16-byte reply).
    pub const PROXIMITY: u8 = 0xB2;
    /// `-'O'` ambient light (16-byte reply).
    pub const AMBIENT: u8 = 0xB1;
    /// `-'Q'` step counters (4-byte reply).
    pub const STEPS: u8 = 0xAF;
    /// `-'P'` preset the step counters (4 argument bytes).
    pub const SET_STEPS: u8 = 0xB0;
    /// `-'L'` one LED (2 argument bytes).
    pub const LED: u8 = 0xB4;
    /// `-'I'` camera image (3-byte header + pixels).
    pub const IMAGE: u8 = 0xB7;
    /// `-'a'` raw accelerometer (6 bytes).
    pub const ACCEL_RAW: u8 = 0x9F;
    /// `-'A'` accelerometer, spherical (12 bytes).
    pub const ACCEL_SPHERICAL: u8 = 0xBF;
    /// `-'b'` battery (2 bytes).
    pub const BATTERY: u8 = 0x9E;
    /// `-'g'` gyro (6 bytes).
    pub const GYRO: u8 = 0x99;
    /// `-'M'` floor sensors (10 bytes e-puck1, 8 e-puck2).
    pub const FLOOR: u8 = 0xB3;
    /// `-'u'` microphone volumes (6 bytes).
    pub const MIC_VOLUME: u8 = 0x8B;
    /// `-'U'` microphone buffer: switched off in the firmware (no reply).
    pub const MIC_BUFFER: u8 = 0xAB;
    /// `-'t'` temperature (1 byte).
    pub const TEMPERATURE: u8 = 0x8C;
    /// `-'W'` I2C write (3 argument bytes).
    pub const I2C_WRITE: u8 = 0xA9;
    /// `-'w'` RGB-panel extension (35 argument bytes).
    pub const RGB_PANEL: u8 = 0x89;
    /// e-puck2 `-0x08` get all sensors (103-byte reply).
    pub const ALL_SENSORS: u8 = 0xF8;
    /// e-puck2 `-0x09` set all actuators (19 argument bytes).
    pub const ALL_ACTUATORS: u8 = 0xF7;
    /// e-puck2 `-0x0A` RGB LEDs (12 argument bytes).
    pub const RGB_LEDS: u8 = 0xF6;
    /// e-puck2 `-0x0B` button (1 byte).
    pub const BUTTON: u8 = 0xF5;
    /// e-puck2 `-0x0C` 4 microphones (8 bytes).
    pub const MICS: u8 = 0xF4;
    /// e-puck2 `-0x0D` time-of-flight distance (2 bytes).
    pub const TOF: u8 = 0xF3;
    /// e-puck2 `-0x0E` micro-SD state (1 byte).
    pub const SD_STATE: u8 = 0xF2;
    /// e-puck2 `-0x0F` magnetometer enable (1 argument, 1-byte reply).
    pub const MAG_ENABLE: u8 = 0xF1;
    /// e-puck2 `-0x10` proximity sampling mode (1 argument, 1-byte reply).
    pub const PROX_MODE: u8 = 0xF0;
    /// e-puck2 `-0x11` time-of-flight enable (1 argument, 1-byte reply).
    pub const TOF_ENABLE: u8 = 0xEF;
    /// e-puck2 `-'Y'` I2C read (2 arguments, 1-byte reply).
    pub const I2C_READ: u8 = 0xA7;
}

/// e-puck1 image buffer the PC side plans for: the dsPIC firmware's 3,456 bytes, smaller
/// than the 4,139 of the e-puck2 firmware's port (§1.5).
pub const EPUCK1_IMAGE_BUFFER: usize = 3456;
/// e-puck2 image limit (the buffer less the 3-byte header, §2.2).
pub const EPUCK2_IMAGE_BUFFER: usize = 4136;
/// Zeros that open the stop from any parser state: enough to complete the longest argument
/// list (35 bytes of `-'w'`) and end the batch (docs/protocols.md §1.2, §5.2 item 3).
pub const RESYNC_ZEROS: usize = 40;
/// The stop as an ASCII line, sent after the resync's `\r` (§5.2 item 3): on a parser that
/// was idle the `\r` opens ASCII mode and this line is the first thing executed; on a parser
/// that was inside a line the `\r` ends that line and this one follows. A binary stop in its
/// place would be swallowed by the line the `\r` opens.
pub const STOP_LINE: &[u8] = b"D,0,0\r";
/// Longest reply line the PC side accepts before calling the stream garbage.
pub const MAX_LINE: usize = 512;

/// One binary command (§1.4, §2.2).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BinCommand {
    /// `-'D'`: wheel speeds, steps/s.
    SetSpeed {
        /// Left wheel.
        left: i16,
        /// Right wheel.
        right: i16,
    },
    /// `-'E'`.
    GetSpeed,
    /// `-'N'`.
    Proximity,
    /// `-'O'`.
    Ambient,
    /// `-'Q'`.
    Steps,
    /// `-'P'`.
    SetSteps {
        /// Left counter.
        left: i16,
        /// Right counter.
        right: i16,
    },
    /// `-'L'`: LED `led` (0–7 ring, 8 body, 9 front, other = all ring), `value` 0 off, 1 on,
    /// ≥ 2 toggle.
    Led {
        /// LED number.
        led: u8,
        /// Value.
        value: u8,
    },
    /// `-'I'`.
    Image,
    /// `-'a'`.
    AccelRaw,
    /// `-'A'`.
    AccelSpherical,
    /// `-'b'`.
    Battery,
    /// `-'g'`.
    Gyro,
    /// `-'M'`.
    Floor,
    /// `-'u'`.
    MicVolume,
    /// `-'U'`: known to both parsers, but its microphone buffer is switched off there: it
    /// answers nothing.
    MicBuffer,
    /// `-'t'`.
    Temperature,
    /// `-'W'`.
    I2cWrite {
        /// I2C module.
        module: u8,
        /// Register.
        register: u8,
        /// Value.
        value: u8,
    },
    /// `-'w'`: 35 bytes for the RGB-panel extension.
    RgbPanel([u8; 35]),
    /// e-puck2 `0xF8`.
    GetAllSensors,
    /// e-puck2 `0xF7`.
    SetAllActuators(Actuators),
    /// e-puck2 `0xF6`: (R,G,B) × LED2, LED4, LED6, LED8.
    RgbLeds([u8; 12]),
    /// e-puck2 `0xF5`.
    Button,
    /// e-puck2 `0xF4`.
    Mics,
    /// e-puck2 `0xF3`.
    Tof,
    /// e-puck2 `0xF2`.
    SdState,
    /// e-puck2 `0xF1`.
    MagnetometerEnable(u8),
    /// e-puck2 `0xF0`.
    ProximityMode(u8),
    /// e-puck2 `0xEF`.
    TofEnable(u8),
    /// e-puck2 `0xA7`.
    I2cRead {
        /// I2C module.
        module: u8,
        /// Register.
        register: u8,
    },
    /// A byte the firmware does not know: no arguments, no reply, silently skipped.
    Unknown(u8),
}

fn is_epuck2_only(byte: u8) -> bool {
    matches!(
        byte,
        cmd::ALL_SENSORS
            | cmd::ALL_ACTUATORS
            | cmd::RGB_LEDS
            | cmd::BUTTON
            | cmd::MICS
            | cmd::TOF
            | cmd::SD_STATE
            | cmd::MAG_ENABLE
            | cmd::PROX_MODE
            | cmd::TOF_ENABLE
            | cmd::I2C_READ
    )
}

/// Number of argument bytes after command byte `byte` on `model`, or `None` when the
/// firmware does not know the byte (then it has no arguments and no reply).
pub fn args_len(model: RobotModel, byte: u8) -> Option<usize> {
    if model == RobotModel::Epuck1 && is_epuck2_only(byte) {
        return None;
    }
    Some(match byte {
        cmd::SET_SPEED | cmd::SET_STEPS => 4,
        cmd::LED | cmd::I2C_READ => 2,
        cmd::I2C_WRITE => 3,
        cmd::RGB_PANEL => 35,
        cmd::ALL_ACTUATORS => ACTUATORS_LEN,
        cmd::RGB_LEDS => 12,
        cmd::MAG_ENABLE | cmd::PROX_MODE | cmd::TOF_ENABLE => 1,
        cmd::GET_SPEED
        | cmd::PROXIMITY
        | cmd::AMBIENT
        | cmd::STEPS
        | cmd::IMAGE
        | cmd::ACCEL_RAW
        | cmd::ACCEL_SPHERICAL
        | cmd::BATTERY
        | cmd::GYRO
        | cmd::FLOOR
        | cmd::MIC_VOLUME
        | cmd::MIC_BUFFER
        | cmd::TEMPERATURE
        | cmd::ALL_SENSORS
        | cmd::BUTTON
        | cmd::MICS
        | cmd::TOF
        | cmd::SD_STATE => 0,
        _ => return None,
    })
}

/// Fixed reply length of command byte `byte` on `model` (`None` for the image, whose size
/// comes from the camera setting).
pub fn reply_len(model: RobotModel, byte: u8) -> Option<usize> {
    if args_len(model, byte).is_none() {
        return Some(0);
    }
    Some(match byte {
        cmd::GET_SPEED | cmd::STEPS => 4,
        cmd::PROXIMITY | cmd::AMBIENT => 16,
        cmd::IMAGE => return None,
        cmd::ACCEL_RAW | cmd::GYRO | cmd::MIC_VOLUME => 6,
        cmd::ACCEL_SPHERICAL => 12,
        cmd::BATTERY | cmd::TOF => 2,
        cmd::FLOOR => match model {
            RobotModel::Epuck1 => 10,
            RobotModel::Epuck2 => 8,
        },
        cmd::TEMPERATURE
        | cmd::BUTTON
        | cmd::SD_STATE
        | cmd::MAG_ENABLE
        | cmd::PROX_MODE
        | cmd::TOF_ENABLE
        | cmd::I2C_READ => 1,
        cmd::ALL_SENSORS => SENSORS_LEN_SERIAL,
        cmd::MICS => 8,
        _ => 0,
    })
}

impl BinCommand {
    /// The command byte on the wire.
    pub fn byte(&self) -> u8 {
        use BinCommand as C;
        match self {
            C::SetSpeed { .. } => cmd::SET_SPEED,
            C::GetSpeed => cmd::GET_SPEED,
            C::Proximity => cmd::PROXIMITY,
            C::Ambient => cmd::AMBIENT,
            C::Steps => cmd::STEPS,
            C::SetSteps { .. } => cmd::SET_STEPS,
            C::Led { .. } => cmd::LED,
            C::Image => cmd::IMAGE,
            C::AccelRaw => cmd::ACCEL_RAW,
            C::AccelSpherical => cmd::ACCEL_SPHERICAL,
            C::Battery => cmd::BATTERY,
            C::Gyro => cmd::GYRO,
            C::Floor => cmd::FLOOR,
            C::MicVolume => cmd::MIC_VOLUME,
            C::MicBuffer => cmd::MIC_BUFFER,
            C::Temperature => cmd::TEMPERATURE,
            C::I2cWrite { .. } => cmd::I2C_WRITE,
            C::RgbPanel(_) => cmd::RGB_PANEL,
            C::GetAllSensors => cmd::ALL_SENSORS,
            C::SetAllActuators(_) => cmd::ALL_ACTUATORS,
            C::RgbLeds(_) => cmd::RGB_LEDS,
            C::Button => cmd::BUTTON,
            C::Mics => cmd::MICS,
            C::Tof => cmd::TOF,
            C::SdState => cmd::SD_STATE,
            C::MagnetometerEnable(_) => cmd::MAG_ENABLE,
            C::ProximityMode(_) => cmd::PROX_MODE,
            C::TofEnable(_) => cmd::TOF_ENABLE,
            C::I2cRead { .. } => cmd::I2C_READ,
            C::Unknown(b) => *b,
        }
    }

    /// Append the command byte and its arguments.
    pub fn write(&self, dst: &mut BytesMut) {
        use BinCommand as C;
        dst.put_u8(self.byte());
        match self {
            C::SetSpeed { left, right } | C::SetSteps { left, right } => {
                dst.put_i16_le(*left);
                dst.put_i16_le(*right);
            }
            C::Led { led, value } => dst.put_slice(&[*led, *value]),
            C::I2cWrite {
                module,
                register,
                value,
            } => dst.put_slice(&[*module, *register, *value]),
            C::RgbPanel(b) => dst.put_slice(b),
            C::SetAllActuators(a) => dst.put_slice(&a.to_bytes()),
            C::RgbLeds(b) => dst.put_slice(b),
            C::MagnetometerEnable(v) | C::ProximityMode(v) | C::TofEnable(v) => dst.put_u8(*v),
            C::I2cRead { module, register } => dst.put_slice(&[*module, *register]),
            _ => {}
        }
    }

    /// Parse one command at the start of `buf` (whose first byte is ≥ 0x80) as `model`'s
    /// firmware does. Returns the command and the bytes it used, or `None` if its
    /// arguments have not all arrived yet.
    pub fn parse(model: RobotModel, buf: &[u8]) -> Option<(BinCommand, usize)> {
        use BinCommand as C;
        let byte = *buf.first()?;
        let Some(n) = args_len(model, byte) else {
            return Some((C::Unknown(byte), 1));
        };
        if buf.len() < 1 + n {
            return None;
        }
        let a = &buf[1..=n];
        let i16_at = |o: usize| i16::from_le_bytes([a[o], a[o + 1]]);
        let c = match byte {
            cmd::SET_SPEED => C::SetSpeed {
                left: i16_at(0),
                right: i16_at(2),
            },
            cmd::SET_STEPS => C::SetSteps {
                left: i16_at(0),
                right: i16_at(2),
            },
            cmd::GET_SPEED => C::GetSpeed,
            cmd::PROXIMITY => C::Proximity,
            cmd::AMBIENT => C::Ambient,
            cmd::STEPS => C::Steps,
            cmd::LED => C::Led {
                led: a[0],
                value: a[1],
            },
            cmd::IMAGE => C::Image,
            cmd::ACCEL_RAW => C::AccelRaw,
            cmd::ACCEL_SPHERICAL => C::AccelSpherical,
            cmd::BATTERY => C::Battery,
            cmd::GYRO => C::Gyro,
            cmd::FLOOR => C::Floor,
            cmd::MIC_VOLUME => C::MicVolume,
            cmd::MIC_BUFFER => C::MicBuffer,
            cmd::TEMPERATURE => C::Temperature,
            cmd::I2C_WRITE => C::I2cWrite {
                module: a[0],
                register: a[1],
                value: a[2],
            },
            cmd::RGB_PANEL => {
                let mut b = [0u8; 35];
                b.copy_from_slice(a);
                C::RgbPanel(b)
            }
            cmd::ALL_SENSORS => C::GetAllSensors,
            cmd::ALL_ACTUATORS => {
                let mut b = [0u8; ACTUATORS_LEN];
                b.copy_from_slice(a);
                C::SetAllActuators(Actuators::from_bytes(&b))
            }
            cmd::RGB_LEDS => {
                let mut b = [0u8; 12];
                b.copy_from_slice(a);
                C::RgbLeds(b)
            }
            cmd::BUTTON => C::Button,
            cmd::MICS => C::Mics,
            cmd::TOF => C::Tof,
            cmd::SD_STATE => C::SdState,
            cmd::MAG_ENABLE => C::MagnetometerEnable(a[0]),
            cmd::PROX_MODE => C::ProximityMode(a[0]),
            cmd::TOF_ENABLE => C::TofEnable(a[0]),
            cmd::I2C_READ => C::I2cRead {
                module: a[0],
                register: a[1],
            },
            other => C::Unknown(other),
        };
        Some((c, 1 + n))
    }
}
