//! The virtual e-puck's firmware on a serial line: a byte-exact model of the command parser
//! of advanced sercom (e-puck1) and asercom2 (e-puck2), and of what each command does
//! (docs/protocols.md §1.2 "the parser's state machine", §1.3–1.6, §2.2).
//!
//! The robot reads one byte at a time and blocks until it arrives. The model does the same:
//! [`SercomFirmware::feed`] takes bytes as they come and keeps the parser's state between
//! calls, so a command, a batch or a line may be cut anywhere. The rules it follows, in the
//! firmware's words turned into ours:
//!
//! * **Idle** (between commands): a 0x00 is ignored; a byte ≥ 0x80 starts a binary batch
//!   with that byte as its first command; any other byte (0x01–0x7F) starts ASCII mode.
//! * **ASCII mode** first skips every CR and LF, then takes the next byte — *whatever it is*,
//!   a 0x00 or a byte ≥ 0x80 included — as the line's first character, and reads on up to
//!   and including the next CR or LF. Nothing else ends a line and nothing bounds it on the
//!   robot (the model keeps [`BUFFER_SIZE`] bytes and flags the rest). So a lone CR or LF on
//!   an idle parser makes the *next* bytes a line: a binary command sent after it is not
//!   executed but swallowed.
//! * A line is executed by its first character, upper-cased except `b` and `g`; its numbers
//!   are read the way the firmware's `sscanf` reads them: a field that is missing or does
//!   not start with a digit (after blanks and a sign) keeps the value it had, a number ends
//!   at its first non-digit, an embedded NUL ends the line's text, and speeds are cast to
//!   16 bits by the motor library. Unknown letters answer `z,Command not found`.
//! * **Binary mode**: the command byte `b` is read as the character `-b`; each command reads
//!   its fixed number of argument bytes (waiting for them as long as it takes), writes its
//!   fixed-size answer into the reply buffer, then the next byte is read: 0x00 ends the batch
//!   and sends the buffer (if anything was written), anything else is the next command.
//!   Bytes that name no command — 0x01–0x7F included — are skipped silently.
//! * The reply buffer is one static array shared with the ASCII line and the ASCII replies,
//!   so a command that writes into it at a fixed place (`-'w'` on the e-puck1) or an image
//!   that is not last in its batch leaves stale bytes in the reply, as on the robot.
//!
//! Values the parser only passes on (sensor readings, the IMU, the battery) come from the
//! [`Body`] or from [`Readings`]; they are not part of the parser.

use std::time::Duration;

use epuck_sim::Body;

use crate::frame::{Epuck2Extras, RobotModel};
use crate::proto::camera::{self, CameraGeometry, MODE_GREY, MODE_RGB565, SENSOR_FOV_RAD};
use crate::proto::epuck2::{ACTUATORS_LEN, Actuators, AllSensors, SENSORS_LEN_SERIAL};

/// `V` reply of the e-puck1 GCtronic advanced sercom (§1.3).
pub const EPUCK1_VERSION: &str = "v,Version 1.2.2 August 2008 GCtronic";
/// `V` reply of the e-puck2 asercom2 (§2.1).
pub const EPUCK2_VERSION: &str = "v,Version 2.0 January 2018 GCtronic";
/// Reply to an unknown ASCII command.
pub const NOT_FOUND: &str = "z,Command not found";
/// Size of the firmware's one command/reply buffer (`BUFFER_SIZE`: 52 × 39 × 2 + 3 + 80; the
/// dsPIC build of the e-puck1 firmware has 3,456).
pub const BUFFER_SIZE: usize = 4139;
/// Bytes before the pixels of a binary image reply: mode, width, height (low bytes).
pub const IMAGE_HEADER: usize = 3;
/// The largest image `J` accepts: e-puck1 `BUFFER_SIZE`, e-puck2 `BUFFER_SIZE - 3`.
pub fn image_limit(model: RobotModel) -> usize {
    match model {
        RobotModel::Epuck1 => BUFFER_SIZE,
        RobotModel::Epuck2 => BUFFER_SIZE - IMAGE_HEADER,
    }
}

/// Where the parser is between two bytes (docs/protocols.md §1.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParserState {
    /// Waiting for the first byte of a command.
    Idle,
    /// ASCII mode entered on a CR or LF: skipping CR/LF; the next other byte opens a line.
    SkipLineBreaks,
    /// Inside an ASCII line of `len` bytes: everything up to the next CR/LF joins it.
    Line {
        /// Bytes of the line so far.
        len: usize,
    },
    /// A binary command waiting for its arguments.
    Arguments {
        /// The command's wire byte.
        command: u8,
        /// Argument bytes received.
        have: usize,
        /// Argument bytes it takes.
        need: usize,
    },
    /// Inside a binary batch, between commands: 0x00 ends it, any other byte is a command.
    Batch,
}

impl ParserState {
    /// True between commands, outside any batch or line.
    pub fn is_idle(&self) -> bool {
        matches!(self, ParserState::Idle)
    }
}

/// What the parser executed, with the byte offsets (counted over everything fed) of its
/// first and last byte: for tests and the differential check against the real firmware.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Executed {
    /// Offset of the command's first byte (the command byte, or the line's first character).
    pub start: u64,
    /// Offset of its last byte (last argument, or the line's terminator).
    pub end: u64,
    /// What it was.
    pub what: Exec,
}

/// One executed unit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Exec {
    /// A binary command the firmware knows, with its argument bytes.
    Binary {
        /// The wire byte.
        command: u8,
        /// Its arguments.
        args: Vec<u8>,
    },
    /// A binary byte that names no command (skipped).
    Skipped(u8),
    /// The 0x00 ending a batch, and the reply it sent (0 bytes: nothing sent).
    BatchEnd {
        /// Reply bytes sent.
        reply: usize,
    },
    /// An ASCII line as the firmware holds it, terminator included.
    Line(Vec<u8>),
}

impl Executed {
    /// The wheel speeds this unit commands when it is a speed command (binary `-'D'`, an
    /// `0xF7` packet without the steps bit, `S`, or a `D` line whose two numbers both read),
    /// as the firmware's ints before the 16-bit cast.
    pub fn wheels(&self, model: RobotModel) -> Option<[i32; 2]> {
        match &self.what {
            Exec::Binary { command, args } => match (model, *command) {
                (_, 0xBC) => Some([le16(args[0], args[1]), le16(args[2], args[3])]),
                (RobotModel::Epuck2, 0xF7) if args[0] & Actuators::SETTINGS_STEPS == 0 => {
                    Some([le16(args[1], args[2]), le16(args[3], args[4])])
                }
                _ => None,
            },
            Exec::Line(l) => match l.first().map(|c| c.to_ascii_uppercase()) {
                Some(b'S') => Some([0, 0]),
                Some(b'D') => {
                    let f = scan_ints(l, 2);
                    Some([f[0]?, f[1]?])
                }
                _ => None,
            },
            _ => None,
        }
    }

    /// True when this unit stops both wheels.
    pub fn is_stop(&self, model: RobotModel) -> bool {
        self.wheels(model)
            .is_some_and(|w| w.iter().all(|&v| v as i16 == 0))
    }
}

/// Where a batch's image goes when the batch ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ImagePlace {
    /// The e-puck1 parser copies it to the end of the reply.
    End,
    /// The e-puck2 parser copies it right after its header.
    At(usize),
}

fn le16(lo: u8, hi: u8) -> i32 {
    i32::from(lo) + (i32::from(hi) << 8)
}

/// Readings the parser only passes on, which the [`Body`] does not model. Defaults: a robot
/// standing flat and still, full battery, nothing on the I2C bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readings {
    /// Accelerometer, filtered (binary `-'a'`, ASCII `A`).
    pub acc: [i16; 3],
    /// Accelerometer, raw (the e-puck2 `0xF8` block).
    pub acc_raw: [i16; 3],
    /// Spherical acceleration: magnitude, orientation, inclination (binary `-'A'`, `0xF8`).
    pub acc_spherical: [f32; 3],
    /// Gyro rates.
    pub gyro: [i16; 3],
    /// e-puck2 magnetometer (µT).
    pub magnetometer: [f32; 3],
    /// Temperature in °C (e-puck1 binary `-'t'`, `0xF8`).
    pub temperature: u8,
    /// e-puck2 time-of-flight distance in mm.
    pub tof_mm: u16,
    /// Microphone volumes.
    pub mic: [u16; 4],
    /// Battery, raw ADC.
    pub battery_raw: u16,
    /// Battery, percent (ASCII `b`).
    pub battery_percent: u16,
    /// Selector position (3: the serial protocols' position).
    pub selector: u8,
    /// Hardware version word (`V`'s second line, in hex).
    pub hw_version: u16,
}

impl Readings {
    /// The defaults for `model`.
    pub fn new(model: RobotModel) -> Readings {
        Readings {
            acc: match model {
                RobotModel::Epuck1 => [2048, 2048, 2848],
                RobotModel::Epuck2 => [0, 0, 800],
            },
            acc_raw: [0, 0, 800],
            acc_spherical: [800.0, 0.0, 0.0],
            gyro: [0; 3],
            magnetometer: [0.0; 3],
            temperature: 25,
            tof_mm: 2000,
            mic: [0; 4],
            battery_raw: 3400,
            battery_percent: 95,
            selector: 3,
            hw_version: 0xFFF7,
        }
    }
}

/// Most executed units the log keeps (tests read it; the oldest are dropped beyond).
const LOG_MAX: usize = 100_000;

/// The firmware state of one virtual e-puck on a serial line: the parser and the statics
/// the firmware keeps between commands.
#[derive(Debug, Clone)]
pub struct SercomFirmware {
    model: RobotModel,
    readings: Readings,
    state: ParserState,
    /// The firmware's one buffer: lines, ASCII replies and binary replies.
    buf: Vec<u8>,
    /// Reply bytes written in the current batch (`i`).
    i: usize,
    args: [u8; 35],
    /// Offset of the first byte of the command or line being read.
    start: u64,
    /// Bytes fed so far.
    offset: u64,
    // The firmware's statics, as C ints.
    speed: [i32; 2],
    cam_mode: i32,
    cam_width: i32,
    cam_height: i32,
    cam_zoom: i32,
    cam_size: i32,
    i2c: [i32; 3],
    position: [i32; 2],
    // Batch image: where its pixels go when the batch ends, and the pixels.
    image_at: Option<ImagePlace>,
    image: Vec<u8>,
    // Hardware below the parser.
    wheels: [i16; 2],
    ring_leds: u8,
    body_led: bool,
    front_led: bool,
    grey_only: bool,
    commands: u64,
    overflowed: bool,
    log: Option<Vec<Executed>>,
    /// Buffer bytes that hold a time-dependent value (a step count), stale copies included.
    volatile: Vec<bool>,
    volatile_next: bool,
    volatile_out: Vec<(u64, u64)>,
    out_offset: u64,
}

impl SercomFirmware {
    /// The firmware right after boot: parser idle, stopped, camera 40 × 40 RGB565 zoom 8.
    pub fn new(model: RobotModel) -> SercomFirmware {
        SercomFirmware {
            model,
            readings: Readings::new(model),
            state: ParserState::Idle,
            buf: vec![0; BUFFER_SIZE],
            i: 0,
            args: [0; 35],
            start: 0,
            offset: 0,
            speed: [0, 0],
            cam_mode: i32::from(MODE_RGB565),
            cam_width: 40,
            cam_height: 40,
            cam_zoom: 8,
            cam_size: 3200,
            i2c: [0; 3],
            position: [0, 0],
            image_at: None,
            image: Vec::new(),
            wheels: [0, 0],
            ring_leds: 0,
            body_led: false,
            front_led: false,
            grey_only: false,
            commands: 0,
            overflowed: false,
            log: None,
            volatile: vec![false; BUFFER_SIZE],
            volatile_next: false,
            volatile_out: Vec::new(),
            out_offset: 0,
        }
    }

    /// The robot model.
    pub fn model(&self) -> RobotModel {
        self.model
    }

    /// Replace the readings the parser passes on.
    pub fn set_readings(&mut self, r: Readings) {
        self.readings = r;
    }

    /// Make the camera greyscale-only: `J` with any mode sets greyscale (a fault for tests).
    pub fn set_grey_camera_only(&mut self, on: bool) {
        self.grey_only = on;
    }

    /// Keep a log of everything executed (see [`SercomFirmware::take_log`]).
    pub fn record(&mut self, on: bool) {
        self.log = on.then(Vec::new);
    }

    /// The executed units logged since the last call.
    pub fn take_log(&mut self) -> Vec<Executed> {
        self.log.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// Output byte ranges (offsets over everything sent) that carry time-dependent values
    /// (the step counters), since the last call: a differential test masks them.
    pub fn take_volatile(&mut self) -> Vec<(u64, u64)> {
        std::mem::take(&mut self.volatile_out)
    }

    /// Where the parser is.
    pub fn state(&self) -> ParserState {
        self.state
    }

    /// The camera setting the firmware holds (its statics, clamped into the type).
    pub fn camera(&self) -> CameraGeometry {
        CameraGeometry {
            mode: self.cam_mode.clamp(0, 255) as u8,
            width: self.cam_width.clamp(0, 640) as u16,
            height: self.cam_height.clamp(0, 480) as u16,
            zoom: self.cam_zoom.clamp(0, 640) as u16,
        }
    }

    /// The wheel speeds the motors run at (after the 16-bit cast and the clamp).
    pub fn speeds(&self) -> [i16; 2] {
        self.wheels
    }

    /// Ring LEDs as a bitmask.
    pub fn ring_leds(&self) -> u8 {
        self.ring_leds
    }

    /// Commands (binary and ASCII) executed so far, skipped bytes not counted.
    pub fn commands(&self) -> u64 {
        self.commands
    }

    /// True once a reply or line ran past [`BUFFER_SIZE`] (undefined on the robot).
    pub fn overflowed(&self) -> bool {
        self.overflowed
    }

    /// Feed bytes from the PC. `out` receives what the robot sends meanwhile (ASCII replies
    /// at each line's end, a batch's reply at its 0x00).
    pub fn feed<B: Body>(&mut self, body: &mut B, bytes: &[u8], out: &mut Vec<u8>) {
        for &b in bytes {
            self.byte(body, b, out);
            self.offset += 1;
        }
    }

    fn byte<B: Body>(&mut self, body: &mut B, b: u8, out: &mut Vec<u8>) {
        match self.state {
            ParserState::Idle => match b {
                0 => {}
                0x80..=0xFF => {
                    self.i = 0;
                    self.command(body, b);
                }
                b'\r' | b'\n' => self.state = ParserState::SkipLineBreaks,
                _ => self.open_line(b),
            },
            ParserState::SkipLineBreaks => {
                if b != b'\r' && b != b'\n' {
                    self.open_line(b);
                }
            }
            ParserState::Line { len } => {
                let len = self.line_push(len, b);
                if b == b'\r' || b == b'\n' {
                    self.line_push(len, 0);
                    self.state = ParserState::Idle;
                    self.execute_line(body, len, out);
                } else {
                    self.state = ParserState::Line { len };
                }
            }
            ParserState::Arguments {
                command,
                have,
                need,
            } => {
                if command == 0x89 {
                    // `-'w'`: the 35 bytes go straight into the buffer (at 0 on the e-puck1,
                    // at the reply index on the e-puck2), overwriting whatever is there.
                    let base = if self.model == RobotModel::Epuck1 {
                        0
                    } else {
                        self.i
                    };
                    self.put(base + have, b);
                }
                self.args[have] = b;
                if have + 1 == need {
                    self.run_binary(body, command);
                } else {
                    self.state = ParserState::Arguments {
                        command,
                        have: have + 1,
                        need,
                    };
                }
            }
            ParserState::Batch => {
                if b == 0 {
                    self.end_batch(out);
                } else {
                    self.command(body, b);
                }
            }
        }
    }

    fn open_line(&mut self, first: u8) {
        self.start = self.offset;
        let len = self.line_push(0, first);
        self.state = ParserState::Line { len };
    }

    fn line_push(&mut self, len: usize, b: u8) -> usize {
        if len < BUFFER_SIZE {
            self.buf[len] = b;
            len + 1
        } else {
            self.overflowed = true;
            len
        }
    }

    fn put(&mut self, at: usize, b: u8) {
        match self.buf.get_mut(at) {
            Some(x) => {
                *x = b;
                self.volatile[at] = self.volatile_next;
            }
            None => self.overflowed = true,
        }
    }

    /// `buffer[i++] = b`.
    fn push(&mut self, b: u8) {
        self.put(self.i, b);
        if self.i < BUFFER_SIZE {
            self.i += 1;
        }
    }

    fn push16(&mut self, v: i32) {
        self.push(v as u8);
        self.push((v >> 8) as u8);
    }

    fn log(&mut self, what: Exec) {
        if let Some(log) = self.log.as_mut() {
            if log.len() >= LOG_MAX {
                log.remove(0);
            }
            log.push(Executed {
                start: self.start,
                end: self.offset,
                what,
            });
        }
    }

    /// Argument bytes of the command read as character `letter`, or `None` when the model's
    /// firmware has no such command (skipped without arguments).
    fn arg_count(&self, letter: u8) -> Option<usize> {
        let e2 = self.model == RobotModel::Epuck2;
        Some(match letter {
            b'D' | b'P' => 4,
            b'L' => 2,
            b'W' => 3,
            b'w' => 35,
            b'a' | b'A' | b'b' | b'E' | b'g' | b'I' | b'M' | b'N' | b'O' | b'Q' | b't' | b'u'
            | b'U' => 0,
            0x09 if e2 => ACTUATORS_LEN,
            0x0A if e2 => 12,
            0x0F..=0x11 if e2 => 1,
            b'Y' if e2 => 2,
            0x08 | 0x0B..=0x0E if e2 => 0,
            _ => return None,
        })
    }

    /// A command byte inside a batch (the first one comes from idle).
    fn command<B: Body>(&mut self, body: &mut B, b: u8) {
        self.start = self.offset;
        let letter = 0u8.wrapping_sub(b);
        match self.arg_count(letter) {
            None => {
                self.log(Exec::Skipped(b));
                self.state = ParserState::Batch;
            }
            Some(0) => self.run_binary(body, b),
            Some(need) => {
                self.state = ParserState::Arguments {
                    command: b,
                    have: 0,
                    need,
                };
            }
        }
    }

    fn end_batch(&mut self, out: &mut Vec<u8>) {
        self.start = self.offset;
        let n = self.i;
        if n != 0 {
            if let Some(place) = self.image_at.take() {
                let img = std::mem::take(&mut self.image);
                let at = match place {
                    ImagePlace::End => n.saturating_sub(img.len()),
                    ImagePlace::At(at) => at,
                };
                for (k, &p) in img.iter().enumerate() {
                    self.put(at + k, p);
                }
                self.image = img;
            }
            let marks: Vec<usize> = (0..n).filter(|&a| self.volatile[a]).collect();
            for a in marks {
                let at = self.out_offset + a as u64;
                self.volatile_out.push((at, at + 1));
            }
            let reply = self.buf[..n].to_vec();
            self.send(&reply, out);
        }
        self.image_at = None;
        self.i = 0;
        self.state = ParserState::Idle;
        self.log(Exec::BatchEnd { reply: n });
    }

    fn send(&mut self, bytes: &[u8], out: &mut Vec<u8>) {
        out.extend_from_slice(bytes);
        self.out_offset += bytes.len() as u64;
    }

    fn motors<B: Body>(&mut self, body: &mut B) {
        // e_set_speed_left/right: the int goes through an int16 cast, the motor driver clamps.
        self.wheels = [
            self.model.clamp_speed(i32::from(self.speed[0] as i16)),
            self.model.clamp_speed(i32::from(self.speed[1] as i16)),
        ];
        body.set_wheel_speeds(self.wheels[0], self.wheels[1]);
    }

    fn stop_motors<B: Body>(&mut self, body: &mut B) {
        self.wheels = [0, 0];
        body.set_wheel_speeds(0, 0);
    }

    fn set_led(&mut self, led: i32, value: i32) {
        let apply = |on: bool| match value {
            0 => false,
            1 => true,
            _ => !on,
        };
        match led {
            0..=7 => {
                let bit = 1u8 << led;
                let on = apply(self.ring_leds & bit != 0);
                self.ring_leds = (self.ring_leds & !bit) | if on { bit } else { 0 };
            }
            _ => {
                for l in 0..8 {
                    self.set_led(l, value);
                }
            }
        }
    }

    fn run_binary<B: Body>(&mut self, body: &mut B, b: u8) {
        let letter = 0u8.wrapping_sub(b);
        let need = self.arg_count(letter).unwrap_or(0);
        let a = self.args;
        self.state = ParserState::Batch;
        self.commands += 1;
        let r = self.readings;
        match letter {
            b'a' => {
                for v in r.acc {
                    self.push16(v.into());
                }
            }
            b'A' => {
                for v in r.acc_spherical {
                    for x in v.to_le_bytes() {
                        self.push(x);
                    }
                }
            }
            b'b' => self.push16(r.battery_raw.into()),
            b'D' => {
                self.speed = [le16(a[0], a[1]), le16(a[2], a[3])];
                self.motors(body);
            }
            b'E' => {
                let [l, rr] = self.speed;
                self.push16(l);
                self.push16(rr);
            }
            b'g' => {
                for v in r.gyro {
                    self.push16(v.into());
                }
            }
            b'I' => {
                let header = [
                    self.cam_mode as u8,
                    self.cam_width as u8,
                    self.cam_height as u8,
                ];
                self.image = self.capture(body);
                for h in header {
                    self.push(h);
                }
                let at = self.i;
                let size = self.image.len();
                if self.i + size > BUFFER_SIZE {
                    self.overflowed = true;
                }
                self.i = (self.i + size).min(BUFFER_SIZE);
                self.image_at = Some(match self.model {
                    // e-puck1: copied to the end of the reply; e-puck2: where it belongs.
                    RobotModel::Epuck1 => ImagePlace::End,
                    RobotModel::Epuck2 => ImagePlace::At(at),
                });
            }
            b'L' => match a[0] {
                8 => self.body_led = a[1] != 0,
                9 => self.front_led = a[1] != 0,
                n => self.set_led(n.into(), a[1].into()),
            },
            b'M' => {
                let n = match self.model {
                    RobotModel::Epuck1 => 10,
                    RobotModel::Epuck2 => 8,
                };
                for _ in 0..n {
                    self.push(0);
                }
            }
            b'N' => {
                for v in body.proximity() {
                    self.push16(v.into());
                }
            }
            b'O' => {
                for v in body.ambient() {
                    self.push16(v.into());
                }
            }
            b'P' => {
                self.position = [le16(a[0], a[1]), le16(a[2], a[3])];
                body.set_steps(self.position[0], self.position[1]);
            }
            b'Q' => self.steps(body),
            b't' => {
                let t = match self.model {
                    RobotModel::Epuck1 => r.temperature,
                    RobotModel::Epuck2 => 0,
                };
                self.push(t);
            }
            b'u' => {
                for v in &r.mic[..3] {
                    self.push16((*v).into());
                }
            }
            b'W' => {
                for (reg, byte) in self.i2c.iter_mut().zip(&a[..3]) {
                    *reg = (*reg & !0xFF) | i32::from(*byte);
                }
            }
            b'Y' => {
                self.i2c[0] = (self.i2c[0] & !0xFF) | i32::from(a[0]);
                self.i2c[1] = (self.i2c[1] & !0xFF) | i32::from(a[1]);
                self.i2c[2] = 0;
                self.push(0);
            }
            0x08 => {
                let s = self.all_sensors_now(body);
                for (k, x) in s.to_bytes(SENSORS_LEN_SERIAL).into_iter().enumerate() {
                    self.volatile_next = (79..83).contains(&k);
                    self.push(x);
                }
                self.volatile_next = false;
            }
            0x09 => {
                let mut p = [0u8; ACTUATORS_LEN];
                p.copy_from_slice(&a[..ACTUATORS_LEN]);
                let act = Actuators::from_bytes(&p);
                self.speed = [le16(p[1], p[2]), le16(p[3], p[4])];
                self.actuators(body, &act);
            }
            0x0B | 0x0E => self.push(0),
            0x0C => {
                for v in r.mic {
                    self.push16(v.into());
                }
            }
            0x0D => self.push16(r.tof_mm.into()),
            0x0F..=0x11 => self.push(0),
            // `-'U'` (its microphone buffer is commented out), `-'w'` (arguments already in
            // the buffer), `0x0A` (RGB LEDs): nothing to answer.
            _ => {}
        }
        self.log(Exec::Binary {
            command: b,
            args: a[..need].to_vec(),
        });
    }

    fn steps<B: Body>(&mut self, body: &B) {
        let [l, r] = body.steps();
        self.volatile_next = true;
        self.push16(l);
        self.push16(r);
        self.volatile_next = false;
    }

    fn all_sensors_now<B: Body>(&self, body: &mut B) -> AllSensors {
        let mut s = Self::all_sensors(self.model, body);
        let r = self.readings;
        let e = &mut s.extras;
        e.acc = r.acc_raw;
        e.acc_spherical = r.acc_spherical;
        e.gyro = r.gyro;
        e.magnetometer = r.magnetometer;
        e.temperature = r.temperature;
        e.tof_mm = r.tof_mm;
        e.mic = r.mic;
        e.battery_raw = r.battery_raw;
        e.sd_state = 0;
        e.selector = r.selector;
        s
    }

    /// The image the camera delivers for the firmware's current setting: `cam_size` bytes,
    /// RGB565 high byte first, or one grey byte per pixel.
    fn capture<B: Body>(&mut self, body: &mut B) -> Vec<u8> {
        let size = self.cam_size.max(0) as usize;
        let (w, h) = (self.cam_width, self.cam_height);
        let mut bytes = Vec::with_capacity(size);
        if (1..=640).contains(&w) && (1..=480).contains(&h) {
            let px = body.camera(w as u16, h as u16, self.fov_rad());
            if self.cam_mode == i32::from(MODE_GREY) {
                bytes.extend(px.iter().map(|&p| camera::grey_of_rgb565(p)));
            } else {
                camera::put_rgb565(&mut bytes, &px);
            }
        }
        bytes.resize(size, 0);
        bytes
    }

    /// Horizontal field of view of the capture window: `width × zoom` sensor columns; the
    /// e-puck2 camera driver subsamples by 1, 2 or 4 only and makes any other zoom 4.
    fn fov_rad(&self) -> f32 {
        let zoom = match (self.model, self.cam_zoom) {
            (RobotModel::Epuck2, 1 | 2 | 4) | (RobotModel::Epuck1, _) => self.cam_zoom,
            (RobotModel::Epuck2, _) => 4,
        };
        let cols = (self.cam_width * zoom).clamp(1, 640) as f32;
        cols / 640.0 * SENSOR_FOV_RAD
    }

    /// The e-puck2 "all sensors" block for the current body state (the WiFi stream's
    /// sensors; the serial `0xF8` reply adds the model's [`Readings`]).
    pub fn all_sensors<B: Body>(_model: RobotModel, body: &mut B) -> AllSensors {
        let mut s = AllSensors {
            proximity: body.proximity(),
            ambient: body.ambient(),
            steps: {
                let st = body.steps();
                [st[0] as i16, st[1] as i16]
            },
            ..Default::default()
        };
        let e: &mut Epuck2Extras = &mut s.extras;
        e.acc = [0, 0, 800];
        e.acc_spherical = [800.0, 0.0, 0.0];
        e.temperature = 25;
        e.tof_mm = 2000;
        e.battery_raw = 3400;
        e.sd_state = 1;
        e.selector = 3;
        s
    }

    /// Apply an e-puck2 actuator block (`0xF7`, or the WiFi command's bytes 2..=20).
    pub fn actuators<B: Body>(&mut self, body: &mut B, a: &Actuators) {
        if a.settings & Actuators::SETTINGS_STEPS != 0 {
            body.set_steps(i32::from(a.left as u16), i32::from(a.right as u16));
        } else {
            self.speed = [i32::from(a.left as u16), i32::from(a.right as u16)];
            self.motors(body);
        }
        self.ring_leds = a.ring_leds();
        self.body_led = a.leds & 0x10 != 0;
        self.front_led = a.leds & 0x20 != 0;
    }

    // ------------------------------------------------------------------ ASCII

    /// A reply the firmware formats into its buffer first (`sprintf`), then sends.
    fn reply_buf(&mut self, text: &str, out: &mut Vec<u8>) {
        let bytes = text.as_bytes();
        for (k, &b) in bytes.iter().chain(b"\r\n\0").enumerate() {
            self.put(k, b);
        }
        self.send(bytes, out);
        self.send(b"\r\n", out);
    }

    /// A constant reply (sent without touching the buffer).
    fn reply(&mut self, text: &str, out: &mut Vec<u8>) {
        self.send(text.as_bytes(), out);
        self.send(b"\r\n", out);
    }

    fn execute_line<B: Body>(&mut self, body: &mut B, len: usize, out: &mut Vec<u8>) {
        let line = self.buf[..len].to_vec();
        self.log(Exec::Line(line.clone()));
        let first = line[0];
        let letter = if first == b'b' || first == b'g' {
            first
        } else {
            first.to_ascii_uppercase()
        };
        self.buf[0] = letter;
        let mut line = line;
        line[0] = letter;
        let f = |n: usize| scan_ints(&line, n);
        let r = self.readings;
        let join = |c: char, v: &[i64]| {
            let mut s = String::from(c);
            for x in v {
                s.push(',');
                s.push_str(&x.to_string());
            }
            s
        };
        let known = b"AbBCDEFGgHIJKLMNOPQRSTUVWYZ".contains(&letter);
        if known {
            self.commands += 1;
        }
        match letter {
            b'A' => {
                let a = r.acc.map(i64::from);
                self.reply_buf(&join('a', &a), out);
            }
            b'b' => {
                let s = format!("b,{} ({}%)", r.battery_raw, r.battery_percent);
                self.reply_buf(&s, out);
            }
            b'B' => {
                if let Some(v) = f(1)[0] {
                    self.body_led = v != 0;
                }
                self.reply("b", out);
            }
            b'C' => self.reply_buf(&format!("c,{}", r.selector), out),
            b'D' => {
                let v = f(2);
                for (dst, x) in self.speed.iter_mut().zip(&v[..2]) {
                    if let Some(x) = x {
                        *dst = *x;
                    }
                }
                self.motors(body);
                self.reply("d", out);
            }
            b'E' => {
                let s = join('e', &self.speed.map(i64::from));
                self.reply_buf(&s, out);
            }
            b'F' => {
                if let Some(v) = f(1)[0] {
                    self.front_led = v != 0;
                }
                self.reply("f", out);
            }
            b'G' => self.reply_buf("g IR check : 0x0, address : 0x0, data : 0x0", out),
            b'g' => {
                let g = r.gyro.map(i64::from);
                self.reply_buf(&join('g', &g), out);
            }
            b'H' => self.reply("epuckd virtual e-puck: no help text", out),
            b'I' => {
                let s = join(
                    'i',
                    &[
                        self.cam_mode.into(),
                        self.cam_width.into(),
                        self.cam_height.into(),
                        self.cam_zoom.into(),
                        self.cam_size.into(),
                    ],
                );
                self.reply_buf(&s, out);
            }
            b'J' => {
                self.configure_camera(&f(6));
                self.reply("j", out);
            }
            b'K' => {
                self.reply(
                    "k, Starting calibration - Remove any object in sensors range",
                    out,
                );
                self.set_led(8, 0);
                self.reply("k, Calibration finished", out);
            }
            b'L' => {
                let v = f(2);
                self.set_led(v[0].unwrap_or(0), v[1].unwrap_or(0));
                self.reply("l", out);
            }
            b'M' => self.reply_buf("m,0,0,0,0,0", out),
            b'N' => {
                let p = body.proximity().map(i64::from);
                self.reply_buf(&join('n', &p), out);
            }
            b'O' => {
                let p = body.ambient().map(i64::from);
                self.reply_buf(&join('o', &p), out);
            }
            b'P' => {
                let v = f(2);
                for (dst, x) in self.position.iter_mut().zip(&v[..2]) {
                    if let Some(x) = x {
                        *dst = *x;
                    }
                }
                body.set_steps(self.position[0], self.position[1]);
                self.reply("p", out);
            }
            b'Q' => {
                let s = body.steps().map(i64::from);
                let at = self.out_offset;
                let text = join('q', &s);
                self.volatile_next = true;
                self.reply_buf(&text, out);
                self.volatile_next = false;
                self.volatile_out.push((at, at + text.len() as u64));
            }
            // `R` is commented out in both parsers: nothing happens, nothing is answered.
            b'R' => {}
            b'S' => {
                self.stop_motors(body);
                self.set_led(8, 0);
                self.reply("s", out);
            }
            b'T' => self.reply("t", out),
            b'U' => {
                let m = [r.mic[0], r.mic[1], r.mic[2]].map(i64::from);
                self.reply_buf(&join('u', &m), out);
            }
            b'V' => {
                let v = match self.model {
                    RobotModel::Epuck1 => EPUCK1_VERSION,
                    RobotModel::Epuck2 => EPUCK2_VERSION,
                };
                self.reply(v, out);
                self.reply_buf(&format!("HW version: {:X}", r.hw_version), out);
            }
            b'W' => {
                let v = f(3);
                for (dst, x) in self.i2c.iter_mut().zip(&v[..3]) {
                    if let Some(x) = x {
                        *dst = *x;
                    }
                }
                self.reply("w", out);
            }
            b'Y' => {
                let v = f(2);
                for (dst, x) in self.i2c.iter_mut().zip(&v[..2]) {
                    if let Some(x) = x {
                        *dst = *x;
                    }
                }
                let s = format!("y,{},{}", self.i2c[0], self.i2c[1]);
                self.reply_buf(&s, out);
                self.i2c[2] = 0;
                self.reply_buf("y,0", out);
            }
            b'Z' => {
                // No device on the bus answers: every even address reads 0.
                for addr in (2..255).step_by(2) {
                    self.reply_buf(&format!("{addr}: 0"), out);
                }
            }
            _ => self.reply(NOT_FOUND, out),
        }
    }

    /// `J,mode,width,height,zoom[,x1,y1]`: each number given replaces the firmware's own;
    /// an image larger than the firmware's limit falls back to 40 × 40 RGB565 (zoom kept).
    fn configure_camera(&mut self, v: &[Option<i32>; 6]) {
        let fields = [
            &mut self.cam_mode,
            &mut self.cam_width,
            &mut self.cam_height,
            &mut self.cam_zoom,
        ];
        for (slot, x) in fields.into_iter().zip(v) {
            if let Some(x) = x {
                *slot = *x;
            }
        }
        if self.grey_only {
            self.cam_mode = i32::from(MODE_GREY);
        }
        let px = self.cam_width.wrapping_mul(self.cam_height);
        self.cam_size = if self.cam_mode == i32::from(MODE_GREY) {
            px
        } else {
            px.wrapping_mul(2)
        };
        if self.cam_size > image_limit(self.model) as i32 {
            self.cam_mode = i32::from(MODE_RGB565);
            self.cam_width = 40;
            self.cam_height = 40;
            self.cam_size = 3200;
        }
        if self.cam_size < 0 {
            // Negative sizes are undefined on the robot; the model delivers no pixels.
            self.overflowed = true;
        }
    }
}

/// The numbers of an ASCII line as the firmware's `sscanf(line, "X,%d,%d…")` reads them:
/// after the command letter, each field is a `,` then an optional run of blanks, an optional
/// sign and at least one digit; the first field that does not match ends the reading (it and
/// the fields after it are `None`: the firmware keeps their old values). The text ends at
/// the first NUL. Numbers beyond the 32-bit range saturate, as the robot's C library does.
pub fn scan_ints(line: &[u8], n: usize) -> [Option<i32>; 6] {
    let end = line.iter().position(|&b| b == 0).unwrap_or(line.len());
    let s = &line[..end];
    let mut out = [None; 6];
    let mut p = 1usize;
    for slot in out.iter_mut().take(n.min(6)) {
        if s.get(p) != Some(&b',') {
            break;
        }
        p += 1;
        while s
            .get(p)
            .is_some_and(|&c| matches!(c, b' ' | b'\t' | b'\n' | b'\x0b' | b'\x0c' | b'\r'))
        {
            p += 1;
        }
        let neg = match s.get(p) {
            Some(b'-') => {
                p += 1;
                true
            }
            Some(b'+') => {
                p += 1;
                false
            }
            _ => false,
        };
        let digits = s[p.min(s.len())..]
            .iter()
            .take_while(|c| c.is_ascii_digit())
            .count();
        if digits == 0 {
            break;
        }
        let mut v: i64 = 0;
        for &c in &s[p..p + digits] {
            v = (v * 10 + i64::from(c - b'0')).min(i64::from(i32::MAX) + 1);
        }
        let v = if neg { -v } else { v };
        *slot = Some(v.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32);
        p += digits;
    }
    out
}

/// Advance `body` by the link time since the previous command (the link-time rule of [`crate::virtual_robot`]).
pub(crate) fn catch_up<B: Body>(body: &mut B, last: &mut tokio::time::Instant) {
    let now = tokio::time::Instant::now();
    let dt: Duration = now.saturating_duration_since(*last);
    if !dt.is_zero() {
        body.advance(dt);
    }
    *last = now;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto::sercom::{BinCommand, SercomCodec, cmd};
    use crate::virtual_robot::PlainBody;
    use bytes::BytesMut;
    use proptest::prelude::*;

    const E1: RobotModel = RobotModel::Epuck1;
    const E2: RobotModel = RobotModel::Epuck2;

    /// A fresh firmware fed `bytes`: (firmware, what it sent, what it executed).
    fn run(model: RobotModel, bytes: &[u8]) -> (SercomFirmware, Vec<u8>, Vec<Executed>) {
        let mut fw = SercomFirmware::new(model);
        fw.record(true);
        let mut out = Vec::new();
        fw.feed(&mut PlainBody::new(), bytes, &mut out);
        let log = fw.take_log();
        (fw, out, log)
    }

    fn text(out: &[u8]) -> String {
        String::from_utf8_lossy(out).into_owned()
    }

    #[test]
    fn a_cr_on_an_idle_parser_makes_the_next_bytes_a_line() {
        // The binary stop behind the CR is swallowed: the line ends at the next CR.
        let (fw, out, log) = run(E1, b"\r\xBC\0\0\0\0\0V\r");
        assert_eq!(log.len(), 1, "{log:?}");
        assert!(matches!(&log[0].what, Exec::Line(l) if l[0] == 0xBC));
        assert_eq!(text(&out), "z,Command not found\r\n");
        assert!(fw.state().is_idle());
        // Not ended: the parser is still inside the line.
        let (fw, out, _) = run(E2, b"\n\0\x80V");
        assert_eq!(fw.state(), ParserState::Line { len: 3 });
        assert!(out.is_empty());
    }

    #[test]
    fn a_line_skips_leading_breaks_and_ends_at_the_first_break() {
        let (fw, out, _) = run(E1, b"\r\n\r\nV\r\n");
        assert!(text(&out).starts_with("v,Version 1.2.2"));
        // The LF after the CR opened ASCII mode again: a binary command now is swallowed.
        assert_eq!(fw.state(), ParserState::SkipLineBreaks);
        let (fw, _, log) = run(E1, b"V\r\n\xBC\x10\0\x10\0\0");
        assert_eq!(fw.speeds(), [0, 0]);
        assert!(matches!(fw.state(), ParserState::Line { .. }), "{log:?}");
    }

    #[test]
    fn binary_commands_wait_for_every_argument() {
        let mut fw = SercomFirmware::new(E1);
        let mut body = PlainBody::new();
        let mut out = Vec::new();
        fw.feed(&mut body, &[0xBC, 0x2C, 0x01, 0xD4], &mut out);
        assert_eq!(
            fw.state(),
            ParserState::Arguments {
                command: 0xBC,
                have: 3,
                need: 4
            }
        );
        assert_eq!(fw.speeds(), [0, 0]);
        fw.feed(&mut body, &[0xFE], &mut out);
        assert_eq!(fw.speeds(), [300, -300]);
        assert_eq!(fw.state(), ParserState::Batch);
        // A zero-argument command with no reply: no reply at the 0x00 either.
        fw.feed(&mut body, &[0], &mut out);
        assert!(out.is_empty() && fw.state().is_idle());
    }

    #[test]
    fn unknown_bytes_in_a_batch_are_skipped_without_arguments() {
        // 0xF8 (e-puck2 only) and ASCII bytes inside a batch are no command on an e-puck1.
        let (_, out, log) = run(E1, &[0xF8, b'A', 0xB2, 0x00]);
        assert_eq!(out.len(), 16, "only the proximity answers");
        assert!(matches!(log[0].what, Exec::Skipped(0xF8)));
        assert!(matches!(log[1].what, Exec::Skipped(b'A')));
        // On an e-puck2 0xF8 is the 103-byte sensor block.
        let (_, out, _) = run(E2, &[0xF8, 0x00]);
        assert_eq!(out.len(), 103);
        // `-'U'` is known but answers nothing in both.
        for m in [E1, E2] {
            let (_, out, _) = run(m, &[cmd::MIC_BUFFER, 0x00]);
            assert!(out.is_empty());
        }
        // A 0x00 on an idle parser is ignored.
        let (fw, out, log) = run(E1, &[0, 0, 0]);
        assert!(out.is_empty() && log.is_empty() && fw.state().is_idle());
    }

    #[test]
    fn ascii_numbers_read_like_sscanf() {
        let mut fw = SercomFirmware::new(E1);
        let mut body = PlainBody::new();
        let mut out = Vec::new();
        fw.feed(&mut body, b"D,500,-700\r", &mut out);
        assert_eq!(fw.speeds(), [500, -700]);
        // A missing or malformed field keeps its old value.
        fw.feed(&mut body, b"D,100\r", &mut out);
        assert_eq!(fw.speeds(), [100, -700]);
        fw.feed(&mut body, b"D,x,5\r", &mut out);
        assert_eq!(fw.speeds(), [100, -700]);
        // A number ends at its first non-digit; blanks and a sign before it are fine.
        fw.feed(&mut body, b"d, +12abc,5\r", &mut out);
        assert_eq!(fw.speeds(), [12, -700]);
        // 16-bit cast in the motor library; `E` reports the int as it was read.
        out.clear();
        fw.feed(&mut body, b"D,65536,65535\rE\r", &mut out);
        assert_eq!(fw.speeds(), [0, -1]);
        assert_eq!(text(&out), "d\r\ne,65536,65535\r\n");
        // `S` stops the wheels but leaves the speeds `E` reports.
        out.clear();
        fw.feed(&mut body, b"S\rE\r", &mut out);
        assert_eq!(fw.speeds(), [0, 0]);
        assert_eq!(text(&out), "s\r\ne,65536,65535\r\n");
        // An embedded NUL ends the text.
        fw.feed(&mut body, b"D,7\x00,8\r", &mut out);
        assert_eq!(fw.speeds(), [7, -1]);
        assert_eq!(scan_ints(b"D,99999999999,1\r", 2)[0], Some(i32::MAX));
    }

    #[test]
    fn the_first_letter_is_upper_cased_but_b_and_g() {
        let (_, out, _) = run(E2, b"v\rb\rB,1\rg\rq\r");
        let t = text(&out);
        assert!(t.starts_with("v,Version 2.0"), "{t}");
        assert!(
            t.contains("\r\nb,3400 (95%)\r\nb\r\ng,0,0,0\r\nq,0,0\r\n"),
            "{t}"
        );
        // `R` is commented out: nothing at all; an unknown letter: z.
        let (_, out, _) = run(E1, b"R\rX\r");
        assert_eq!(text(&out), "z,Command not found\r\n");
    }

    #[test]
    fn j_keeps_the_fields_it_is_not_given_and_falls_back_when_too_big() {
        let mut fw = SercomFirmware::new(E1);
        let mut body = PlainBody::new();
        let mut out = Vec::new();
        fw.feed(&mut body, b"J,1,15,3,15\rJ,0\rI\r", &mut out);
        assert_eq!(text(&out), "j\r\nj\r\ni,0,15,3,15,45\r\n");
        // Too big: 40 × 40 RGB565, the zoom as asked.
        out.clear();
        fw.feed(&mut body, b"J,1,60,60,2\rI\r", &mut out);
        assert_eq!(text(&out), "j\r\ni,1,40,40,2,3200\r\n");
        // The limits differ: 4,139 bytes on the e-puck1, 4,136 on the e-puck2.
        for (m, want) in [(E1, "i,0,4139,1,1,4139"), (E2, "i,1,40,40,1,3200")] {
            let (_, out, _) = run(m, b"J,0,4139,1,1\rI\r");
            assert!(text(&out).contains(want), "{m:?}: {}", text(&out));
        }
    }

    #[test]
    fn the_image_lands_at_the_end_on_an_e_puck1_and_in_place_on_an_e_puck2() {
        // Image then proximity: the e-puck1 copies the pixels to the reply's end, so the
        // proximity bytes are overwritten and the bytes after the header are stale.
        for m in [E1, E2] {
            let (_, out, _) = run(m, b"J,1,4,1,1\r\xB7\xB2\x00");
            let out = &out[3..];
            assert_eq!(out[..3], [1, 4, 1]);
            assert_eq!(out.len(), 3 + 8 + 16);
        }
        let (_, out, _) = run(E2, b"J,1,4,1,1\r\xB2\xB7\x00");
        assert_eq!(out.len(), 3 + 16 + 3 + 8);
    }

    #[test]
    fn rgb_panel_bytes_overwrite_the_e_puck1_reply() {
        let mut b = vec![0xB2];
        b.push(0x89);
        b.extend(1..=35u8);
        b.push(0);
        let (_, out, _) = run(E1, &b);
        assert_eq!(out, (1..=16u8).collect::<Vec<_>>());
        // The e-puck2 writes them after the reply so far: the proximity stays.
        let (_, out, _) = run(E2, &b);
        let (_, alone, _) = run(E2, &[0xB2, 0]);
        assert_eq!(out, alone);
    }

    #[test]
    fn replies_and_lines_stay_within_the_buffer() {
        let mut b = vec![0xB2; 400];
        b.push(0);
        let (fw, out, _) = run(E1, &b);
        assert_eq!(out.len(), BUFFER_SIZE);
        assert!(fw.overflowed());
        let mut b = vec![b'a'; 10_000];
        b.push(b'\r');
        let (fw, out, _) = run(E1, &b);
        assert!(fw.overflowed());
        assert_eq!(text(&out), "a,2048,2048,2848\r\n");
    }

    fn arb_command() -> impl Strategy<Value = BinCommand> {
        prop_oneof![
            (any::<i16>(), any::<i16>())
                .prop_map(|(left, right)| BinCommand::SetSpeed { left, right }),
            Just(BinCommand::GetSpeed),
            Just(BinCommand::Proximity),
            Just(BinCommand::Ambient),
            Just(BinCommand::Steps),
            Just(BinCommand::Image),
            Just(BinCommand::GetAllSensors),
            (any::<u8>(), any::<u8>()).prop_map(|(led, value)| BinCommand::Led { led, value }),
            any::<[u8; 12]>().prop_map(BinCommand::RgbLeds),
            any::<u8>().prop_map(BinCommand::TofEnable),
            Just(BinCommand::SetAllActuators(Actuators::default())),
        ]
    }

    proptest! {
        #[test]
        fn what_the_pc_codec_writes_is_what_the_parser_executes(
            model in prop::sample::select(vec![E1, E2]),
            cmds in prop::collection::vec(arb_command(), 1..10),
            split in 0usize..80,
        ) {
            // A command the model's firmware does not know goes out as its byte alone.
            let cmds: Vec<BinCommand> = cmds.into_iter().map(|c| {
                if crate::proto::sercom::args_len(model, c.byte()).is_none() { BinCommand::Unknown(c.byte()) } else { c }
            }).collect();
            let mut pc = SercomCodec::new(model);
            let mut wire = BytesMut::new();
            pc.encode_commands(&cmds, true, &mut wire);
            let mut fw = SercomFirmware::new(model);
            fw.record(true);
            let mut body = PlainBody::new();
            let mut out = Vec::new();
            let split = split.min(wire.len());
            fw.feed(&mut body, &wire[..split], &mut out);
            fw.feed(&mut body, &wire[split..], &mut out);
            let got: Vec<(u8, Vec<u8>)> = fw.take_log().into_iter().filter_map(|u| match u.what {
                Exec::Binary { command, args } => Some((command, args)),
                Exec::Skipped(b) => Some((b, vec![])),
                _ => None,
            }).collect();
            let want: Vec<(u8, Vec<u8>)> = cmds.iter().map(|c| {
                let mut b = BytesMut::new();
                c.write(&mut b);
                let known = crate::proto::sercom::args_len(model, b[0]).is_some();
                (b[0], if known { b[1..].to_vec() } else { vec![] })
            }).collect();
            prop_assert_eq!(got, want);
            prop_assert!(fw.state().is_idle());
        }

        #[test]
        fn any_bytes_keep_the_parser_bounded(model in prop::sample::select(vec![E1, E2]),
                                            bytes in prop::collection::vec(any::<u8>(), 0..3000)) {
            let mut fw = SercomFirmware::new(model);
            let mut out = Vec::new();
            fw.feed(&mut PlainBody::new(), &bytes, &mut out);
            // Each batch reply is at most the buffer; ASCII replies are short.
            prop_assert!(out.len() <= (bytes.len() + 1) * (BUFFER_SIZE + 128));
            if let ParserState::Line { len } = fw.state() { prop_assert!(len <= BUFFER_SIZE); }
        }
    }
}
