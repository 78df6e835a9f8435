//! e-puck1 advanced sercom and e-puck2 asercom2 over a serial byte stream
//! (docs/protocols.md §1.2–1.6, §2).
//!
//! Framing (§1.2): a byte ≥ 0x80 starts a *binary* batch — commands with fixed-size
//! arguments, ended by 0x00, answered after the 0x00 by the concatenation of fixed-size reply
//! blocks in command order. A byte 0x01–0x7F starts an *ASCII* line ended by `\r` or `\n`,
//! answered at once by lines starting with the lowercase command letter.
//!
//! * [`SercomCodec`] is the PC side: it encodes [`SercomRequest`]s and, because replies carry
//!   no framing, remembers what each request will be answered with, so that it can cut the
//!   byte stream into [`SercomReply`]s.
//! * The robot side — the firmware's parser — is modelled byte for byte by
//!   [`crate::virtual_robot::SercomFirmware`]; replies are built there.

use std::collections::VecDeque;

use bytes::{Buf, BufMut, BytesMut};
use tokio_util::codec::{Decoder, Encoder};

use super::ProtoError;
use super::camera::{self, CameraGeometry};
use super::epuck2::{ACTUATORS_LEN, Actuators, AllSensors, SENSORS_LEN_SERIAL};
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

/// What one command contributes to the batch reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Expect {
    /// `len` bytes answering command `command`.
    Fixed { command: u8, len: usize },
    /// A `-'I'` image: 3-byte header, then pixels.
    Image,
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

/// A camera image as it comes off the wire (`-'I'` reply, §1.5).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawImage {
    /// [`camera::MODE_GREY`] or [`camera::MODE_RGB565`].
    pub mode: u8,
    /// Width in pixels (the header carries only its low byte).
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// Row-major pixel bytes (RGB565 big-endian or grey).
    pub pixels: Vec<u8>,
}

impl RawImage {
    /// Decode to RGB888.
    pub fn to_image(&self) -> crate::frame::CameraImage {
        camera::decode_pixels(self.mode, self.width, self.height, &self.pixels)
    }
}

/// One block of a binary reply, in request order.
#[derive(Debug, Clone, PartialEq)]
pub enum ReplyBlock {
    /// `-'E'`: last commanded left, right.
    Speed([i16; 2]),
    /// `-'N'`: 8 calibrated proximity values.
    Proximity([u16; 8]),
    /// `-'O'`: 8 ambient values.
    Ambient([u16; 8]),
    /// `-'Q'`: step counters, 16 bits.
    Steps([i16; 2]),
    /// `-'I'`.
    Image(RawImage),
    /// e-puck2 `0xF8`.
    AllSensors(Box<AllSensors>),
    /// Any other command's reply bytes.
    Raw {
        /// Command byte.
        command: u8,
        /// Reply bytes.
        bytes: Vec<u8>,
    },
}

impl ReplyBlock {
    /// Append the wire bytes of this block (the robot side's reply encoder).
    pub fn write(&self, dst: &mut Vec<u8>) {
        match self {
            ReplyBlock::Speed(v) | ReplyBlock::Steps(v) => {
                for x in v {
                    dst.extend_from_slice(&x.to_le_bytes());
                }
            }
            ReplyBlock::Proximity(v) | ReplyBlock::Ambient(v) => {
                for x in v {
                    dst.extend_from_slice(&x.to_le_bytes());
                }
            }
            ReplyBlock::Image(img) => {
                dst.extend_from_slice(&[img.mode, img.width as u8, img.height as u8]);
                dst.extend_from_slice(&img.pixels);
            }
            ReplyBlock::AllSensors(s) => dst.extend_from_slice(&s.to_bytes(SENSORS_LEN_SERIAL)),
            ReplyBlock::Raw { bytes, .. } => dst.extend_from_slice(bytes),
        }
    }
}

/// What the PC sends.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SercomRequest {
    /// Binary commands; `terminate` appends the 0x00 that makes the robot send the replies.
    /// Unterminated commands still run at once (the control cycle of [`crate::controller`]); their replies join the
    /// next terminated batch.
    Binary {
        /// The commands, in order.
        commands: Vec<BinCommand>,
        /// Append 0x00.
        terminate: bool,
    },
    /// One ASCII command line without terminator (e.g. `"J,1,15,3,15"`); the codec adds a
    /// single `\r` (§5.2 item 2) and ends any open binary batch first.
    Line {
        /// The command text.
        text: String,
        /// Reply lines to wait for (2 for `V`, 0 for `R` on e-puck2).
        reply_lines: usize,
    },
    /// The stop from any parser state (docs/protocols.md §1.2, §5.2 item 3): [`RESYNC_ZEROS`]
    /// zeros (complete a half-sent binary command and end its batch), one `\r` (end a half
    /// line, or open ASCII mode on an idle parser), [`STOP_LINE`]; on an e-puck2 also the
    /// `0xF7` all-actuators stop as a terminated batch (LEDs and sound off). The parser is
    /// idle and the wheels at 0 afterwards. Forgets every pending reply: the robot answers
    /// the stop line and whatever half line it ended, so the caller drains the input.
    Resync,
}

/// One decoded reply.
#[derive(Debug, Clone, PartialEq)]
pub enum SercomReply {
    /// The blocks of one binary batch, in command order.
    Binary(Vec<ReplyBlock>),
    /// The lines answering one ASCII command, without `\r\n`.
    Lines(Vec<String>),
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Pending {
    Binary(Vec<Expect>),
    Lines(usize),
}

/// PC side of advanced sercom / asercom2 (see the module doc).
#[derive(Debug, Clone)]
pub struct SercomCodec {
    model: RobotModel,
    camera: CameraGeometry,
    open: Vec<Expect>,
    pending: VecDeque<Pending>,
    offset: u64,
    /// Reject proximity/ambient values above 4095 as garbage.
    strict: bool,
    fell_back: bool,
}

impl SercomCodec {
    /// A codec for `model`, with the firmware's default camera setting.
    pub fn new(model: RobotModel) -> SercomCodec {
        SercomCodec {
            model,
            camera: CameraGeometry::DEFAULT,
            open: Vec::new(),
            pending: VecDeque::new(),
            offset: 0,
            strict: true,
            fell_back: false,
        }
    }

    /// The robot model this codec speaks to.
    pub fn model(&self) -> RobotModel {
        self.model
    }

    /// Tell the decoder what camera setting the robot has (after `J`), so that it knows the
    /// image size (the header holds only the low byte of the width).
    pub fn set_camera(&mut self, g: CameraGeometry) {
        self.camera = g;
        self.fell_back = false;
    }

    /// The camera setting the decoder assumes.
    pub fn camera(&self) -> CameraGeometry {
        self.camera
    }

    /// True once an image header showed the firmware's 40 × 40 fallback instead of the
    /// configured geometry.
    pub fn camera_fell_back(&self) -> bool {
        self.fell_back
    }

    /// Accept any proximity/ambient value (by default values above 4095, impossible for the
    /// 12-bit ADC, are reported as garbage).
    pub fn set_strict(&mut self, strict: bool) {
        self.strict = strict;
    }

    /// Forget every expected reply (after a resync or a reconnect).
    pub fn reset(&mut self) {
        self.open.clear();
        self.pending.clear();
    }

    /// Expect `n` more reply lines without sending anything (to skip stray lines).
    pub fn expect_lines(&mut self, n: usize) {
        if n > 0 {
            self.pending.push_back(Pending::Lines(n));
        }
    }

    /// True when no reply is expected (nothing sent, or everything answered).
    pub fn is_idle(&self) -> bool {
        self.pending.is_empty()
    }

    /// True when binary commands were sent without their 0x00 yet.
    pub fn batch_open(&self) -> bool {
        !self.open.is_empty()
    }

    /// Total bytes decoded so far (the stream offset used in error messages).
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Append commands to the open batch (and terminate it if asked): the allocation-free
    /// core of `Encoder<SercomRequest>`.
    pub fn encode_commands(
        &mut self,
        commands: &[BinCommand],
        terminate: bool,
        dst: &mut BytesMut,
    ) {
        for c in commands {
            c.write(dst);
            let b = c.byte();
            match reply_len(self.model, b) {
                None => self.open.push(Expect::Image),
                Some(0) => {}
                Some(len) => self.open.push(Expect::Fixed { command: b, len }),
            }
        }
        if terminate {
            dst.put_u8(0);
            self.close_batch();
        } else if !commands.is_empty() && self.open.is_empty() {
            // Mark the batch as open even when nothing in it answers, so that a following
            // line ends it with a 0x00.
            self.open.push(Expect::Fixed { command: 0, len: 0 });
        }
    }

    fn close_batch(&mut self) {
        let items: Vec<Expect> = self
            .open
            .drain(..)
            .filter(|e| !matches!(e, Expect::Fixed { len: 0, .. }))
            .collect();
        if !items.is_empty() {
            self.pending.push_back(Pending::Binary(items));
        }
    }

    fn decode_binary(
        &mut self,
        items: &[Expect],
        src: &mut BytesMut,
    ) -> Result<Option<SercomReply>, ProtoError> {
        // First pass: is everything there?
        let mut need = 0usize;
        let mut images = Vec::new();
        for e in items {
            match *e {
                Expect::Fixed { len, .. } => need += len,
                Expect::Image => {
                    if src.len() < need + 3 {
                        src.reserve(need + 3 - src.len());
                        return Ok(None);
                    }
                    let (mode, w, h) = (src[need], src[need + 1], src[need + 2]);
                    let g = self.image_geometry(mode, w, h, need)?;
                    need += 3 + g.pixel_bytes();
                    images.push(g);
                }
            }
        }
        if src.len() < need {
            src.reserve(need - src.len());
            return Ok(None);
        }
        let mut blocks = Vec::with_capacity(items.len());
        let mut images = images.into_iter();
        for e in items {
            let at = self.offset;
            match *e {
                Expect::Fixed { command, len } => {
                    let b = src.split_to(len);
                    self.offset += len as u64;
                    blocks.push(self.block(command, &b, at)?);
                }
                Expect::Image => {
                    let g = images.next().unwrap_or_default();
                    src.advance(3);
                    let px = src.split_to(g.pixel_bytes());
                    self.offset += 3 + px.len() as u64;
                    blocks.push(ReplyBlock::Image(RawImage {
                        mode: g.mode,
                        width: g.width,
                        height: g.height,
                        pixels: px.to_vec(),
                    }));
                }
            }
        }
        Ok(Some(SercomReply::Binary(blocks)))
    }

    fn image_geometry(
        &mut self,
        mode: u8,
        w: u8,
        h: u8,
        at: usize,
    ) -> Result<CameraGeometry, ProtoError> {
        let matches =
            |g: &CameraGeometry| g.mode == mode && g.width as u8 == w && g.height as u8 == h;
        let limit = match self.model {
            RobotModel::Epuck1 => EPUCK1_IMAGE_BUFFER,
            RobotModel::Epuck2 => EPUCK2_IMAGE_BUFFER,
        };
        if matches(&self.camera) && self.camera.pixel_bytes() <= limit {
            Ok(self.camera)
        } else if matches(&CameraGeometry::DEFAULT) {
            self.fell_back = true;
            Ok(CameraGeometry::DEFAULT)
        } else {
            Err(ProtoError::BadImageHeader {
                offset: self.offset + at as u64,
                mode,
                width: w,
                height: h,
                expected: format!(
                    "mode {} {}x{}",
                    self.camera.mode, self.camera.width, self.camera.height
                ),
            })
        }
    }

    fn block(&self, command: u8, b: &[u8], at: u64) -> Result<ReplyBlock, ProtoError> {
        let i16_at = |o: usize| i16::from_le_bytes([b[o], b[o + 1]]);
        let eight = |what: &'static str| -> Result<[u16; 8], ProtoError> {
            let mut v = [0u16; 8];
            for (i, x) in v.iter_mut().enumerate() {
                *x = u16::from_le_bytes([b[2 * i], b[2 * i + 1]]);
                if self.strict && *x > 4095 {
                    return Err(ProtoError::OutOfRange {
                        what,
                        value: *x,
                        offset: at + 2 * i as u64,
                    });
                }
            }
            Ok(v)
        };
        Ok(match command {
            cmd::GET_SPEED => ReplyBlock::Speed([i16_at(0), i16_at(2)]),
            cmd::STEPS => ReplyBlock::Steps([i16_at(0), i16_at(2)]),
            cmd::PROXIMITY => ReplyBlock::Proximity(eight("proximity")?),
            cmd::AMBIENT => ReplyBlock::Ambient(eight("ambient")?),
            cmd::ALL_SENSORS => {
                let s = AllSensors::from_bytes(b).unwrap_or_default();
                if self.strict
                    && let Some((i, &v)) = s
                        .proximity
                        .iter()
                        .chain(s.ambient.iter())
                        .enumerate()
                        .find(|(_, v)| **v > 4095)
                {
                    return Err(ProtoError::OutOfRange {
                        what: if i < 8 { "proximity" } else { "ambient" },
                        value: v,
                        offset: at + 37 + 2 * i as u64,
                    });
                }
                ReplyBlock::AllSensors(Box::new(s))
            }
            _ => ReplyBlock::Raw {
                command,
                bytes: b.to_vec(),
            },
        })
    }

    fn decode_lines(
        &mut self,
        n: usize,
        src: &mut BytesMut,
    ) -> Result<Option<SercomReply>, ProtoError> {
        // Find n non-empty lines.
        let mut lines = Vec::with_capacity(n);
        let mut pos = 0usize;
        let mut start = 0usize;
        while lines.len() < n {
            let Some(i) = src[pos..].iter().position(|&b| b == b'\n') else {
                if src.len() - start > MAX_LINE {
                    return Err(ProtoError::LineTooLong {
                        max: MAX_LINE,
                        offset: self.offset + start as u64,
                    });
                }
                return Ok(None);
            };
            let end = pos + i;
            let raw = &src[start..end];
            let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
            let raw = raw.strip_prefix(b"\r").unwrap_or(raw);
            if raw.len() > MAX_LINE {
                return Err(ProtoError::LineTooLong {
                    max: MAX_LINE,
                    offset: self.offset + start as u64,
                });
            }
            if !raw.is_empty() {
                lines.push(String::from_utf8_lossy(raw).into_owned());
            }
            pos = end + 1;
            start = pos;
        }
        src.advance(pos);
        self.offset += pos as u64;
        Ok(Some(SercomReply::Lines(lines)))
    }
}

impl Encoder<SercomRequest> for SercomCodec {
    type Error = ProtoError;

    fn encode(&mut self, item: SercomRequest, dst: &mut BytesMut) -> Result<(), ProtoError> {
        match item {
            SercomRequest::Binary {
                commands,
                terminate,
            } => self.encode_commands(&commands, terminate, dst),
            SercomRequest::Line { text, reply_lines } => {
                let first = text.bytes().next();
                if !first.is_some_and(|b| b.is_ascii_alphabetic())
                    || text
                        .bytes()
                        .any(|b| b == b'\r' || b == b'\n' || !b.is_ascii())
                {
                    return Err(ProtoError::BadRequest(format!(
                        "ASCII command {text:?} must start with a letter and hold no line breaks"
                    )));
                }
                if self.batch_open() {
                    dst.put_u8(0);
                    self.close_batch();
                }
                dst.put_slice(text.as_bytes());
                dst.put_u8(b'\r');
                if reply_lines > 0 {
                    self.pending.push_back(Pending::Lines(reply_lines));
                }
            }
            SercomRequest::Resync => {
                dst.put_bytes(0, RESYNC_ZEROS);
                dst.put_u8(b'\r');
                dst.put_slice(STOP_LINE);
                if self.model == RobotModel::Epuck2 {
                    BinCommand::SetAllActuators(Actuators::default()).write(dst);
                    dst.put_u8(0);
                }
                self.reset();
            }
        }
        Ok(())
    }
}

impl Decoder for SercomCodec {
    type Item = SercomReply;
    type Error = ProtoError;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<SercomReply>, ProtoError> {
        let Some(front) = self.pending.front().cloned() else {
            if let Some(&byte) = src.first() {
                let offset = self.offset;
                self.offset += src.len() as u64;
                src.clear();
                return Err(ProtoError::Unexpected { byte, offset });
            }
            return Ok(None);
        };
        let out = match &front {
            Pending::Binary(items) => self.decode_binary(items, src),
            Pending::Lines(n) => self.decode_lines(*n, src),
        };
        match out {
            Ok(Some(r)) => {
                self.pending.pop_front();
                Ok(Some(r))
            }
            Ok(None) => Ok(None),
            Err(e) => {
                // The stream is out of step: forget everything; the caller resyncs.
                self.offset += src.len() as u64;
                src.clear();
                self.reset();
                Err(e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn enc(codec: &mut SercomCodec, req: SercomRequest) -> Vec<u8> {
        let mut b = BytesMut::new();
        codec.encode(req, &mut b).unwrap();
        b.to_vec()
    }

    #[test]
    fn worked_example_set_speed() {
        let mut c = SercomCodec::new(RobotModel::Epuck1);
        let b = enc(
            &mut c,
            SercomRequest::Binary {
                commands: vec![BinCommand::SetSpeed {
                    left: 300,
                    right: -300,
                }],
                terminate: true,
            },
        );
        assert_eq!(b, [0xBC, 0x2C, 0x01, 0xD4, 0xFE, 0x00]);
        assert!(c.is_idle(), "set speed has no reply");
    }

    #[test]
    fn worked_example_prox_and_steps_is_20_bytes() {
        let mut c = SercomCodec::new(RobotModel::Epuck1);
        let b = enc(
            &mut c,
            SercomRequest::Binary {
                commands: vec![BinCommand::Proximity, BinCommand::Steps],
                terminate: true,
            },
        );
        assert_eq!(b, [0xB2, 0xAF, 0x00]);
        let mut src = BytesMut::from(&[1u8; 19][..]);
        assert_eq!(c.decode(&mut src).unwrap(), None);
        src.put_u8(0);
        let r = c.decode(&mut src).unwrap().unwrap();
        assert_eq!(
            r,
            SercomReply::Binary(vec![
                ReplyBlock::Proximity([0x0101; 8]),
                ReplyBlock::Steps([0x0101, 0x0001]),
            ])
        );
        assert!(src.is_empty());
    }

    #[test]
    fn worked_example_epuck2_cycle_is_22_then_103() {
        let mut c = SercomCodec::new(RobotModel::Epuck2);
        let mut b = BytesMut::new();
        c.encode_commands(
            &[
                BinCommand::SetAllActuators(Actuators::default()),
                BinCommand::GetAllSensors,
            ],
            true,
            &mut b,
        );
        assert_eq!(b.len(), 22);
        assert_eq!(b[0], 0xF7);
        assert_eq!(&b[20..], &[0xF8, 0x00]);
        let mut s = AllSensors::default();
        s.proximity[3] = 77;
        let mut src = BytesMut::from(&s.to_bytes(103)[..]);
        assert_eq!(src.len(), 103);
        let r = c.decode(&mut src).unwrap().unwrap();
        assert_eq!(
            r,
            SercomReply::Binary(vec![ReplyBlock::AllSensors(Box::new(s))])
        );
    }

    #[test]
    fn paper_cycle_is_8_out() {
        let mut c = SercomCodec::new(RobotModel::Epuck1);
        c.set_camera(CameraGeometry {
            mode: 1,
            width: 15,
            height: 3,
            zoom: 15,
        });
        let mut b = BytesMut::new();
        c.encode_commands(&[BinCommand::SetSpeed { left: 1, right: 2 }], false, &mut b);
        assert_eq!(b.len(), 5);
        c.encode_commands(&[BinCommand::Proximity, BinCommand::Image], true, &mut b);
        assert_eq!(b.len(), 8);
        let mut reply = vec![0u8; 16];
        reply.extend_from_slice(&[1, 15, 3]);
        reply.extend_from_slice(&[0xF8; 90]);
        assert_eq!(reply.len(), 109);
        let r = c.decode(&mut BytesMut::from(&reply[..])).unwrap().unwrap();
        let SercomReply::Binary(blocks) = r else {
            panic!()
        };
        let ReplyBlock::Image(img) = &blocks[1] else {
            panic!()
        };
        assert_eq!((img.width, img.height, img.pixels.len()), (15, 3, 90));
    }

    #[test]
    fn image_fallback_is_recognised() {
        let mut c = SercomCodec::new(RobotModel::Epuck1);
        c.set_camera(CameraGeometry {
            mode: 1,
            width: 60,
            height: 60,
            zoom: 4,
        });
        let _ = enc(
            &mut c,
            SercomRequest::Binary {
                commands: vec![BinCommand::Image],
                terminate: true,
            },
        );
        let mut reply = vec![1u8, 40, 40];
        reply.extend(std::iter::repeat_n(0u8, 3200));
        let r = c.decode(&mut BytesMut::from(&reply[..])).unwrap().unwrap();
        assert!(c.camera_fell_back());
        assert!(
            matches!(r, SercomReply::Binary(ref b) if matches!(&b[0], ReplyBlock::Image(i) if i.width == 40))
        );
    }

    #[test]
    fn bad_header_and_unexpected_bytes_are_errors() {
        let mut c = SercomCodec::new(RobotModel::Epuck1);
        let e = c.decode(&mut BytesMut::from(&b"x"[..])).unwrap_err();
        assert!(e.to_string().contains("0x78"), "{e}");
        let _ = enc(
            &mut c,
            SercomRequest::Binary {
                commands: vec![BinCommand::Image],
                terminate: true,
            },
        );
        let e = c
            .decode(&mut BytesMut::from(&[7u8, 1, 1, 0][..]))
            .unwrap_err();
        assert!(matches!(e, ProtoError::BadImageHeader { .. }));
        assert!(c.is_idle());
    }

    #[test]
    fn lines_and_mic_buffer() {
        let mut c = SercomCodec::new(RobotModel::Epuck1);
        let b = enc(
            &mut c,
            SercomRequest::Line {
                text: "V".into(),
                reply_lines: 2,
            },
        );
        assert_eq!(b, b"V\r");
        let mut src =
            BytesMut::from(&b"v,Version 1.2.2 August 2008 GCtronic\r\nHW version: 1234\r\n"[..]);
        assert_eq!(
            c.decode(&mut src).unwrap(),
            Some(SercomReply::Lines(vec![
                "v,Version 1.2.2 August 2008 GCtronic".into(),
                "HW version: 1234".into()
            ]))
        );
        let _ = enc(
            &mut c,
            SercomRequest::Binary {
                commands: vec![BinCommand::Proximity, BinCommand::MicBuffer],
                terminate: true,
            },
        );
        // `-'U'` answers nothing in either parser: the reply is the proximity alone.
        let mut src = BytesMut::from(&vec![0u8; 16][..]);
        let r = c.decode(&mut src).unwrap().unwrap();
        assert!(matches!(r, SercomReply::Binary(ref b) if b.len() == 1));
        assert!(c.is_idle() && src.is_empty());
    }

    #[test]
    fn resync_is_zeros_one_cr_and_the_stop_line() {
        for model in [RobotModel::Epuck1, RobotModel::Epuck2] {
            let mut c = SercomCodec::new(model);
            c.expect_lines(1);
            let b = enc(&mut c, SercomRequest::Resync);
            assert!(b[..RESYNC_ZEROS].iter().all(|&x| x == 0));
            assert_eq!(&b[RESYNC_ZEROS..RESYNC_ZEROS + 7], b"\rD,0,0\r");
            let rest = &b[RESYNC_ZEROS + 7..];
            match model {
                RobotModel::Epuck1 => assert!(rest.is_empty()),
                RobotModel::Epuck2 => {
                    assert_eq!(rest.len(), 1 + ACTUATORS_LEN + 1);
                    assert_eq!(rest[0], cmd::ALL_ACTUATORS);
                    assert!(rest[1..].iter().all(|&x| x == 0));
                }
            }
            assert!(c.is_idle());
        }
    }

    #[test]
    fn line_after_open_batch_terminates_it() {
        let mut c = SercomCodec::new(RobotModel::Epuck1);
        let mut b = BytesMut::new();
        c.encode_commands(&[BinCommand::SetSpeed { left: 0, right: 0 }], false, &mut b);
        c.encode(
            SercomRequest::Line {
                text: "S".into(),
                reply_lines: 1,
            },
            &mut b,
        )
        .unwrap();
        assert_eq!(&b[..], &[0xBC, 0, 0, 0, 0, 0, b'S', b'\r']);
        assert!(
            c.encode(
                SercomRequest::Line {
                    text: "\rS".into(),
                    reply_lines: 1
                },
                &mut b
            )
            .is_err()
        );
    }

    fn arb_command(model: RobotModel) -> impl Strategy<Value = BinCommand> {
        use BinCommand as C;
        let common = prop_oneof![
            (any::<i16>(), any::<i16>()).prop_map(|(left, right)| C::SetSpeed { left, right }),
            (any::<i16>(), any::<i16>()).prop_map(|(left, right)| C::SetSteps { left, right }),
            (any::<u8>(), any::<u8>()).prop_map(|(led, value)| C::Led { led, value }),
            (any::<u8>(), any::<u8>(), any::<u8>()).prop_map(|(module, register, value)| {
                C::I2cWrite {
                    module,
                    register,
                    value,
                }
            }),
            any::<[u8; 32]>().prop_map(|a| {
                let mut b = [0u8; 35];
                b[..32].copy_from_slice(&a);
                C::RgbPanel(b)
            }),
            prop::sample::select(vec![
                C::GetSpeed,
                C::Proximity,
                C::Ambient,
                C::Steps,
                C::Image,
                C::AccelRaw,
                C::AccelSpherical,
                C::Battery,
                C::Gyro,
                C::Floor,
                C::MicVolume,
                C::Temperature,
            ]),
            (0x80u8..=0xFF)
                .prop_filter("unknown", move |b| args_len(model, *b).is_none())
                .prop_map(C::Unknown),
        ];
        let e2 = prop_oneof![
            (
                any::<u8>(),
                any::<i16>(),
                any::<i16>(),
                any::<u8>(),
                any::<[u8; 12]>(),
                any::<u8>()
            )
                .prop_map(|(settings, left, right, leds, c, sound)| {
                    let mut rgb = [[0u8; 3]; 4];
                    for i in 0..4 {
                        rgb[i].copy_from_slice(&c[3 * i..3 * i + 3]);
                    }
                    C::SetAllActuators(Actuators {
                        settings,
                        left,
                        right,
                        leds,
                        rgb,
                        sound,
                    })
                }),
            any::<[u8; 12]>().prop_map(C::RgbLeds),
            any::<u8>().prop_map(C::MagnetometerEnable),
            any::<u8>().prop_map(C::ProximityMode),
            any::<u8>().prop_map(C::TofEnable),
            (any::<u8>(), any::<u8>())
                .prop_map(|(module, register)| C::I2cRead { module, register }),
            prop::sample::select(vec![
                C::GetAllSensors,
                C::Button,
                C::Mics,
                C::Tof,
                C::SdState
            ]),
        ];
        match model {
            RobotModel::Epuck1 => common.boxed(),
            RobotModel::Epuck2 => prop_oneof![common, e2].boxed(),
        }
    }

    fn arb_model() -> impl Strategy<Value = RobotModel> {
        prop::sample::select(vec![RobotModel::Epuck1, RobotModel::Epuck2])
    }

    /// The robot side's answer to a command, as the virtual robot would build it.
    fn answer(
        model: RobotModel,
        c: &BinCommand,
        seed: u16,
        g: CameraGeometry,
    ) -> Option<ReplyBlock> {
        let v = |k: u16| (seed.wrapping_mul(31).wrapping_add(k)) % 4096;
        Some(match c {
            BinCommand::GetSpeed => ReplyBlock::Speed([seed as i16, -(seed as i16)]),
            BinCommand::Proximity => ReplyBlock::Proximity(std::array::from_fn(|i| v(i as u16))),
            BinCommand::Ambient => ReplyBlock::Ambient(std::array::from_fn(|i| v(100 + i as u16))),
            BinCommand::Steps => ReplyBlock::Steps([seed as i16, 3]),
            BinCommand::Image => ReplyBlock::Image(RawImage {
                mode: g.mode,
                width: g.width,
                height: g.height,
                pixels: (0..g.pixel_bytes())
                    .map(|i| (i as u16 ^ seed) as u8)
                    .collect(),
            }),
            BinCommand::GetAllSensors => {
                let mut s = AllSensors {
                    proximity: std::array::from_fn(|i| v(i as u16)),
                    steps: [seed as i16, 1],
                    ..Default::default()
                };
                s.extras.tof_mm = seed;
                ReplyBlock::AllSensors(Box::new(s))
            }
            other => {
                let len = reply_len(model, other.byte())?;
                if len == 0 {
                    return None;
                }
                ReplyBlock::Raw {
                    command: other.byte(),
                    bytes: (0..len).map(|i| (i as u16 + seed) as u8).collect(),
                }
            }
        })
    }

    proptest! {
        #[test]
        fn replies_round_trip(model in arb_model(),
                              cmds in prop::collection::vec(arb_command(RobotModel::Epuck2), 1..10),
                              seed in any::<u16>(), chunk in 1usize..200) {
            let cmds: Vec<BinCommand> = cmds.into_iter()
                .filter(|c| args_len(model, c.byte()).is_some())
                .collect();
            let g = CameraGeometry { mode: 1, width: 15, height: 3, zoom: 15 };
            let mut pc = SercomCodec::new(model);
            pc.set_camera(g);
            let mut wire = BytesMut::new();
            pc.encode_commands(&cmds, true, &mut wire);
            let want: Vec<ReplyBlock> = cmds.iter().filter_map(|c| answer(model, c, seed, g)).collect();
            let mut bytes = Vec::new();
            for b in &want { b.write(&mut bytes); }
            let mut src = BytesMut::new();
            let mut got = None;
            for piece in bytes.chunks(chunk) {
                src.extend_from_slice(piece);
                if let Some(r) = pc.decode(&mut src).unwrap() { got = Some(r); }
            }
            if want.is_empty() {
                prop_assert!(got.is_none());
            } else {
                prop_assert_eq!(got, Some(SercomReply::Binary(want)));
            }
            prop_assert!(src.is_empty());
            prop_assert!(pc.is_idle());
        }

        #[test]
        fn random_bytes_never_panic(model in arb_model(), bytes in prop::collection::vec(any::<u8>(), 0..600),
                                    cmds in prop::collection::vec(arb_command(RobotModel::Epuck2), 0..6)) {
            let mut pc = SercomCodec::new(model);
            let mut wire = BytesMut::new();
            pc.encode_commands(&cmds, true, &mut wire);
            let _ = pc.encode(SercomRequest::Line { text: "V".into(), reply_lines: 2 }, &mut wire);
            let mut src = BytesMut::from(&bytes[..]);
            for _ in 0..8 { let _ = pc.decode(&mut src); }
        }
    }
}
