//! The PC side of advanced sercom / asercom2: [`SercomCodec`] encodes requests and, since
//! replies carry no framing, cuts the reply stream by what each request will be answered
//! with (docs/protocols.md §1.2–1.6, §2).

use std::collections::VecDeque;

use bytes::{Buf, BufMut, BytesMut};
use tokio_util::codec::{Decoder, Encoder};

use super::super::ProtoError;
use super::super::camera::{self, CameraGeometry};
use super::super::epuck2::{Actuators, AllSensors, SENSORS_LEN_SERIAL};
use super::commands::*;
use crate::frame::RobotModel;

/// What one command contributes to the batch reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Expect {
    /// `len` bytes answering command `command`.
    Fixed { command: u8, len: usize },
    /// A `-'I'` image: 3-byte header, then pixels.
    Image,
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
