//! The robot side of advanced sercom (e-puck1) and asercom2 (e-puck2): what the firmware does
//! with each parsed command (docs/protocols.md §1.2–1.6, §2.2).

use std::time::Duration;

use epuck_sim::Body;

use crate::frame::RobotModel;
use crate::proto::camera::{self, CameraGeometry, MODE_GREY, MODE_RGB565};
use crate::proto::epuck2::{Actuators, AllSensors};
use crate::proto::sercom::{
    BinCommand, EPUCK1_IMAGE_BUFFER, EPUCK2_IMAGE_BUFFER, MIC_BUFFER_IMMEDIATE, RawImage,
    ReplyBlock, RobotInput,
};

/// `V` reply of the e-puck1 GCtronic advanced sercom (§1.3).
pub const EPUCK1_VERSION: &str = "v,Version 1.2.2 August 2008 GCtronic";
/// `V` reply of the e-puck2 asercom2 (§2.1).
pub const EPUCK2_VERSION: &str = "v,Version 2.0 January 2018 GCtronic";
/// Second line of the `V` reply.
pub const HW_VERSION: &str = "HW version: epuckd virtual robot";
/// Reply to an unknown ASCII command.
pub const NOT_FOUND: &str = "z,Command not found";

/// Most reply bytes a batch may collect before its 0x00 (a real robot's send buffer is a
/// few kB; a PC that sends image commands without ever ending the batch must not make the
/// virtual robot allocate without bound). Replies beyond it are dropped, and logged once
/// per batch.
pub const MAX_BATCH_REPLY: usize = 64 * 1024;

/// Firmware state of one virtual e-puck on a serial line.
#[derive(Debug, Clone)]
pub struct SercomFirmware {
    model: RobotModel,
    camera: CameraGeometry,
    speeds: [i16; 2],
    ring_leds: u8,
    body_led: bool,
    front_led: bool,
    reply: Vec<u8>,
    commands: u64,
    grey_only: bool,
    overflowed: bool,
}

impl SercomFirmware {
    /// The firmware right after boot: stopped, camera 40 × 40 RGB565 zoom 8.
    pub fn new(model: RobotModel) -> SercomFirmware {
        SercomFirmware {
            model,
            camera: CameraGeometry::DEFAULT,
            speeds: [0, 0],
            ring_leds: 0,
            body_led: false,
            front_led: false,
            reply: Vec::new(),
            commands: 0,
            grey_only: false,
            overflowed: false,
        }
    }

    /// Make the camera greyscale-only: `J` with any mode sets greyscale (a fault for tests).
    pub fn set_grey_camera_only(&mut self, on: bool) {
        self.grey_only = on;
    }

    /// The current camera setting.
    pub fn camera(&self) -> CameraGeometry {
        self.camera
    }

    /// The last commanded wheel speeds (after clamping).
    pub fn speeds(&self) -> [i16; 2] {
        self.speeds
    }

    /// Ring LEDs as a bitmask.
    pub fn ring_leds(&self) -> u8 {
        self.ring_leds
    }

    /// Commands (binary and ASCII) executed so far.
    pub fn commands(&self) -> u64 {
        self.commands
    }

    fn set_speeds<B: Body>(&mut self, body: &mut B, l: i32, r: i32) {
        self.speeds = [self.model.clamp_speed(l), self.model.clamp_speed(r)];
        body.set_wheel_speeds(self.speeds[0], self.speeds[1]);
    }

    fn set_led(&mut self, led: u8, value: u8) {
        let apply = |on: bool, v: u8| match v {
            0 => false,
            1 => true,
            _ => !on,
        };
        match led {
            0..=7 => {
                let bit = 1u8 << led;
                let on = apply(self.ring_leds & bit != 0, value);
                self.ring_leds = (self.ring_leds & !bit) | if on { bit } else { 0 };
            }
            8 => self.body_led = apply(self.body_led, value),
            9 => self.front_led = apply(self.front_led, value),
            _ => {
                for i in 0..8 {
                    self.set_led(i, value);
                }
            }
        }
    }

    /// `J,mode,w,h,zoom`: apply, or fall back silently to 40 × 40 RGB when the image does not
    /// fit the buffer (§1.5); e-puck2 forces any zoom other than 1, 2, 4 to 4 (§2.2).
    pub fn configure_camera(&mut self, mode: i64, width: i64, height: i64, zoom: i64) {
        let mode = if self.grey_only || mode == i64::from(MODE_GREY) {
            MODE_GREY
        } else {
            MODE_RGB565
        };
        let mut zoom = zoom.clamp(1, 640) as u16;
        if self.model == RobotModel::Epuck2 && !matches!(zoom, 1 | 2 | 4) {
            zoom = 4;
        }
        let g = CameraGeometry {
            mode,
            width: width.clamp(0, 640) as u16,
            height: height.clamp(0, 480) as u16,
            zoom,
        };
        let limit = match self.model {
            RobotModel::Epuck1 => EPUCK1_IMAGE_BUFFER,
            RobotModel::Epuck2 => EPUCK2_IMAGE_BUFFER,
        };
        self.camera = if g.width == 0 || g.height == 0 || g.pixel_bytes() > limit {
            CameraGeometry::DEFAULT
        } else {
            g
        };
    }

    fn image<B: Body>(&self, body: &mut B) -> RawImage {
        let g = self.camera;
        let px = body.camera(g.width, g.height, g.fov_rad());
        let mut pixels = Vec::with_capacity(g.pixel_bytes());
        if g.mode == MODE_GREY {
            pixels.extend(px.iter().map(|&p| camera::grey_of_rgb565(p)));
        } else {
            camera::put_rgb565(&mut pixels, &px);
        }
        pixels.resize(g.pixel_bytes(), 0);
        RawImage {
            mode: g.mode,
            width: g.width,
            height: g.height,
            pixels,
        }
    }

    fn steps16<B: Body>(body: &B) -> [i16; 2] {
        let s = body.steps();
        [s[0] as i16, s[1] as i16]
    }

    /// The e-puck2 "all sensors" block for the current body state (`_model` is kept for
    /// model-specific extras).
    pub fn all_sensors<B: Body>(_model: RobotModel, body: &mut B) -> AllSensors {
        let mut s = AllSensors {
            proximity: body.proximity(),
            ambient: body.ambient(),
            steps: Self::steps16(body),
            ..Default::default()
        };
        let e = &mut s.extras;
        e.acc = [0, 0, 800];
        e.acc_spherical = [800.0, 0.0, 0.0];
        e.temperature = 25;
        e.tof_mm = 2000;
        e.battery_raw = 3400;
        e.sd_state = 1;
        // Selector 3, the asercom position (the virtual robot reports it for WiFi too).
        e.selector = 3;
        s
    }

    /// Execute one parsed input. `out` receives what the robot sends now: ASCII replies, the
    /// batch reply at 0x00, the microphone buffer's immediate bytes.
    pub fn handle<B: Body>(&mut self, body: &mut B, input: RobotInput, out: &mut Vec<u8>) {
        match input {
            RobotInput::End => {
                out.append(&mut self.reply);
                self.overflowed = false;
            }
            RobotInput::Command(c) => {
                self.commands += 1;
                let answers = crate::proto::sercom::reply_len(self.model, c.byte()) != Some(0);
                if answers && self.reply.len() >= MAX_BATCH_REPLY {
                    if !self.overflowed {
                        self.overflowed = true;
                        tracing::warn!(
                            "virtual robot: batch reply over {MAX_BATCH_REPLY} bytes without a \
                             0x00; dropping further replies of this batch"
                        );
                    }
                    return;
                }
                self.binary(body, c, out);
            }
            RobotInput::Line(line) => {
                self.commands += 1;
                for l in self.ascii(body, &line) {
                    out.extend_from_slice(l.as_bytes());
                    out.extend_from_slice(b"\r\n");
                }
            }
        }
    }

    fn binary<B: Body>(&mut self, body: &mut B, c: BinCommand, out: &mut Vec<u8>) {
        use BinCommand as C;
        let block = |b: ReplyBlock, reply: &mut Vec<u8>| b.write(reply);
        let raw = |command: u8, bytes: Vec<u8>| ReplyBlock::Raw { command, bytes };
        let byte = c.byte();
        match c {
            C::SetSpeed { left, right } => self.set_speeds(body, left.into(), right.into()),
            C::GetSpeed => block(ReplyBlock::Speed(self.speeds), &mut self.reply),
            C::Proximity => block(ReplyBlock::Proximity(body.proximity()), &mut self.reply),
            C::Ambient => block(ReplyBlock::Ambient(body.ambient()), &mut self.reply),
            C::Steps => block(ReplyBlock::Steps(Self::steps16(body)), &mut self.reply),
            C::SetSteps { left, right } => body.set_steps(left.into(), right.into()),
            C::Led { led, value } => self.set_led(led, value),
            C::Image => {
                let img = self.image(body);
                block(ReplyBlock::Image(img), &mut self.reply);
            }
            C::AccelRaw => {
                let v: [i16; 3] = match self.model {
                    RobotModel::Epuck1 => [2048, 2048, 2848],
                    RobotModel::Epuck2 => [0, 0, 800],
                };
                let bytes = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                block(raw(byte, bytes), &mut self.reply);
            }
            C::AccelSpherical => {
                let bytes = [800.0f32, 0.0, 0.0]
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect();
                block(raw(byte, bytes), &mut self.reply);
            }
            C::Battery => block(raw(byte, 3400u16.to_le_bytes().to_vec()), &mut self.reply),
            C::Tof => block(raw(byte, 2000u16.to_le_bytes().to_vec()), &mut self.reply),
            C::Temperature => {
                let t = if self.model == RobotModel::Epuck1 {
                    25
                } else {
                    0
                };
                block(raw(byte, vec![t]), &mut self.reply);
            }
            C::MicBuffer => {
                out.extend(std::iter::repeat_n(0u8, MIC_BUFFER_IMMEDIATE));
                block(raw(byte, vec![0]), &mut self.reply);
            }
            C::SdState => block(raw(byte, vec![1]), &mut self.reply),
            C::GetAllSensors => {
                let s = Self::all_sensors(self.model, body);
                block(ReplyBlock::AllSensors(Box::new(s)), &mut self.reply);
            }
            C::SetAllActuators(a) => self.actuators(body, &a),
            C::RgbLeds(_) | C::I2cWrite { .. } | C::RgbPanel(_) | C::Unknown(_) => {}
            C::Gyro
            | C::Floor
            | C::MicVolume
            | C::Button
            | C::Mics
            | C::MagnetometerEnable(_)
            | C::ProximityMode(_)
            | C::TofEnable(_)
            | C::I2cRead { .. } => {
                let n = crate::proto::sercom::reply_len(self.model, byte).unwrap_or(0);
                block(raw(byte, vec![0; n]), &mut self.reply);
            }
        }
    }

    /// Apply an e-puck2 actuator block (`0xF7`, or the WiFi command's bytes 2..=20).
    pub fn actuators<B: Body>(&mut self, body: &mut B, a: &Actuators) {
        if a.settings & Actuators::SETTINGS_STEPS != 0 {
            body.set_steps(a.left.into(), a.right.into());
        } else {
            self.set_speeds(body, a.left.into(), a.right.into());
        }
        self.ring_leds = a.ring_leds();
        self.body_led = a.leds & 0x10 != 0;
        self.front_led = a.leds & 0x20 != 0;
    }

    fn ascii<B: Body>(&mut self, body: &mut B, line: &str) -> Vec<String> {
        let mut chars = line.chars();
        let Some(first) = chars.next() else {
            return vec![NOT_FOUND.into()];
        };
        let letter = if first == 'b' || first == 'g' {
            first
        } else {
            first.to_ascii_uppercase()
        };
        let args: Vec<i64> = line
            .split(',')
            .skip(1)
            .map(|a| a.trim().parse::<i64>().unwrap_or(0))
            .collect();
        let arg = |i: usize| args.get(i).copied().unwrap_or(0);
        let join = |c: char, v: &[i64]| {
            let mut s = String::from(c);
            for x in v {
                s.push(',');
                s.push_str(&x.to_string());
            }
            s
        };
        match letter {
            'D' => {
                self.set_speeds(
                    body,
                    arg(0).clamp(-32768, 32767) as i32,
                    arg(1).clamp(-32768, 32767) as i32,
                );
                vec!["d".into()]
            }
            'E' => vec![join('e', &[self.speeds[0].into(), self.speeds[1].into()])],
            'S' => {
                self.set_speeds(body, 0, 0);
                self.ring_leds = 0;
                vec!["s".into()]
            }
            'N' => {
                let p = body.proximity();
                vec![join('n', &p.map(i64::from))]
            }
            'O' => {
                let a = body.ambient();
                vec![join('o', &a.map(i64::from))]
            }
            'Q' => {
                let s = Self::steps16(body);
                vec![join('q', &s.map(i64::from))]
            }
            'P' => {
                body.set_steps(arg(0) as i32, arg(1) as i32);
                vec!["p".into()]
            }
            'L' => {
                self.set_led(arg(0).clamp(0, 255) as u8, arg(1).clamp(0, 255) as u8);
                vec!["l".into()]
            }
            'B' => {
                self.set_led(8, arg(0).clamp(0, 255) as u8);
                vec!["b".into()]
            }
            'F' => {
                self.set_led(9, arg(0).clamp(0, 255) as u8);
                vec!["f".into()]
            }
            'I' => {
                let g = self.camera;
                vec![join(
                    'i',
                    &[
                        g.mode.into(),
                        g.width.into(),
                        g.height.into(),
                        g.zoom.into(),
                        g.pixel_bytes() as i64,
                    ],
                )]
            }
            'J' => {
                self.configure_camera(arg(0), arg(1), arg(2), arg(3));
                vec!["j".into()]
            }
            'A' => vec!["a,2048,2048,2848".into()],
            'b' => vec!["b,3400 (95%)".into()],
            'g' => vec!["g,0,0,0".into()],
            'C' => vec!["c,3".into()],
            'M' => vec!["m,0,0,0,0,0".into()],
            'T' => vec!["t".into()],
            'U' => vec!["u,0,0,0".into()],
            'K' => vec![
                "k, Starting calibration - Remove any object in sensors range".into(),
                "k, Calibration finished".into(),
            ],
            'V' => vec![
                match self.model {
                    RobotModel::Epuck1 => EPUCK1_VERSION.into(),
                    RobotModel::Epuck2 => EPUCK2_VERSION.into(),
                },
                HW_VERSION.into(),
            ],
            'R' => match self.model {
                // asercom2 has `R` commented out: no reply at all (§2.2).
                RobotModel::Epuck2 => vec![],
                RobotModel::Epuck1 => {
                    *self = SercomFirmware::new(self.model);
                    body.set_wheel_speeds(0, 0);
                    vec![
                        "r".into(),
                        "Selector pos 3".into(),
                        "\x0c\x07WELCOME to the SerCom protocol on e-Puck".into(),
                        "the EPFL education robot type \"H\" for help".into(),
                    ]
                }
            },
            'H' => vec![
                "\"A\"         Accelerometer".into(),
                "\"D,#,#\"     Set motor speed left,right".into(),
                "\"J,#,#,#,#\" Set camera parameter mode,width,heigth,zoom".into(),
                "\"N\"         Proximity".into(),
                "\"S\"         Stop e-puck and shutdown leds".into(),
                "\"V\"         Version of SerCom".into(),
            ],
            _ => vec![NOT_FOUND.into()],
        }
    }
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
    use crate::virtual_robot::PlainBody;

    fn run(fw: &mut SercomFirmware, body: &mut PlainBody, inputs: Vec<RobotInput>) -> Vec<u8> {
        let mut out = Vec::new();
        for i in inputs {
            fw.handle(body, i, &mut out);
        }
        out
    }

    #[test]
    fn unterminated_image_commands_leave_the_reply_queue_bounded() {
        // 8 MB of 0xB7 without a 0x00 took the virtual robot to 10.6 GB before.
        let mut fw = SercomFirmware::new(RobotModel::Epuck1);
        let mut body = PlainBody::new();
        let mut out = Vec::new();
        for _ in 0..5000 {
            fw.handle(&mut body, RobotInput::Command(BinCommand::Image), &mut out);
        }
        assert!(out.is_empty());
        assert!(fw.reply.len() < MAX_BATCH_REPLY + EPUCK2_IMAGE_BUFFER + 3);
        fw.handle(&mut body, RobotInput::End, &mut out);
        assert!(out.len() >= MAX_BATCH_REPLY && out.len() < MAX_BATCH_REPLY + 4096);
        // The next batch answers again.
        out.clear();
        fw.handle(&mut body, RobotInput::Command(BinCommand::Steps), &mut out);
        fw.handle(&mut body, RobotInput::End, &mut out);
        assert_eq!(out.len(), 4);
    }

    #[test]
    fn replies_only_after_the_terminator_and_in_order() {
        let mut fw = SercomFirmware::new(RobotModel::Epuck1);
        let mut body = PlainBody::new();
        let mut out = Vec::new();
        fw.handle(&mut body, RobotInput::Command(BinCommand::Steps), &mut out);
        fw.handle(
            &mut body,
            RobotInput::Command(BinCommand::Proximity),
            &mut out,
        );
        assert!(out.is_empty());
        fw.handle(&mut body, RobotInput::End, &mut out);
        assert_eq!(out.len(), 20);
        assert_eq!(&out[..4], &[0, 0, 0, 0], "steps first");
    }

    #[test]
    fn clamps_and_falls_back() {
        let mut fw = SercomFirmware::new(RobotModel::Epuck1);
        let mut body = PlainBody::new();
        let out = run(
            &mut fw,
            &mut body,
            vec![
                RobotInput::Command(BinCommand::SetSpeed {
                    left: 5000,
                    right: -5000,
                }),
                RobotInput::Line("J,1,60,60,4".into()),
                RobotInput::Line("I".into()),
                RobotInput::Line("X".into()),
            ],
        );
        assert_eq!(fw.speeds(), [1000, -1000]);
        assert_eq!(body.wheel_speeds(), [1000, -1000]);
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "j\r\ni,1,40,40,8,3200\r\nz,Command not found\r\n"
        );
        let mut fw2 = SercomFirmware::new(RobotModel::Epuck2);
        fw2.configure_camera(1, 15, 3, 15);
        assert_eq!(fw2.camera().zoom, 4);
        fw.configure_camera(1, 15, 3, 15);
        assert_eq!(fw.camera().pixel_bytes(), 90);
    }

    #[test]
    fn version_and_reset() {
        let mut fw = SercomFirmware::new(RobotModel::Epuck2);
        let mut body = PlainBody::new();
        let out = run(
            &mut fw,
            &mut body,
            vec![RobotInput::Line("v".into()), RobotInput::Line("R".into())],
        );
        assert_eq!(
            String::from_utf8(out).unwrap(),
            format!("{EPUCK2_VERSION}\r\n{HW_VERSION}\r\n")
        );
    }
}
