//! e-puck2 WiFi protocol over TCP port 1000 (docs/protocols.md §3).
//!
//! PC → robot: 21-byte command packets (`0x80`, request, 19 actuator bytes). Robot → PC,
//! streamed continuously once the first command has arrived: `0x01` + 38400-byte 160 × 120
//! RGB565 image, `0x02` + 104-byte sensors, `0x03` (empty). There is no length field and no
//! resync marker: an unknown id means the stream is lost (reconnect).

use bytes::{Buf, BufMut, BytesMut};
use tokio_util::codec::{Decoder, Encoder};

use super::ProtoError;
use super::epuck2::{ACTUATORS_LEN, Actuators, AllSensors, SENSORS_LEN_WIFI};

/// Length of a command packet.
pub const COMMAND_LEN: usize = 21;
/// Command packet id.
pub const COMMAND_ID: u8 = 0x80;
/// Image packet id.
pub const IMAGE_ID: u8 = 0x01;
/// Sensor packet id.
pub const SENSORS_ID: u8 = 0x02;
/// Empty packet id (the answer to request 0).
pub const EMPTY_ID: u8 = 0x03;
/// Width of the streamed image.
pub const IMAGE_WIDTH: u16 = 160;
/// Height of the streamed image.
pub const IMAGE_HEIGHT: u16 = 120;
/// Bytes of the streamed image (RGB565 big-endian).
pub const IMAGE_BYTES: usize = 38_400;
/// Request bit: stream the camera image.
pub const REQUEST_IMAGE: u8 = 0b01;
/// Request bit: stream the sensors.
pub const REQUEST_SENSORS: u8 = 0b10;

/// One PC → robot command packet (§3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WifiCommand {
    /// [`REQUEST_IMAGE`] | [`REQUEST_SENSORS`]; 0 = neither (the robot sends `0x03`).
    pub request: u8,
    /// Bytes 2..=20, copied verbatim into the asercom2 `0xF7` block.
    pub actuators: Actuators,
}

impl WifiCommand {
    /// Zero speeds, LEDs off, request 0: the stop sent before every close (§5.2 item 9).
    pub const STOP: WifiCommand = WifiCommand {
        request: 0,
        actuators: Actuators {
            settings: 0,
            left: 0,
            right: 0,
            leds: 0,
            rgb: [[0; 3]; 4],
            sound: 0,
        },
    };

    /// The 21 wire bytes.
    pub fn to_bytes(&self) -> [u8; COMMAND_LEN] {
        let mut b = [0u8; COMMAND_LEN];
        b[0] = COMMAND_ID;
        b[1] = self.request;
        b[2..].copy_from_slice(&self.actuators.to_bytes());
        b
    }

    /// Parse 21 wire bytes (the id byte is not checked, like the firmware's completion read).
    pub fn from_bytes(b: &[u8; COMMAND_LEN]) -> WifiCommand {
        let mut a = [0u8; ACTUATORS_LEN];
        a.copy_from_slice(&b[2..]);
        WifiCommand {
            request: b[1],
            actuators: Actuators::from_bytes(&a),
        }
    }
}

/// One robot → PC packet (§3.4).
#[derive(Debug, Clone, PartialEq)]
pub enum WifiPacket {
    /// `0x01`: 160 × 120 RGB565 big-endian, row-major ([`IMAGE_BYTES`] bytes).
    Image(Vec<u8>),
    /// `0x02`: the 104-byte sensor block.
    Sensors(Box<AllSensors>),
    /// `0x03`.
    Empty,
}

impl WifiPacket {
    /// Append the wire bytes (id + payload). An image shorter than [`IMAGE_BYTES`] is padded
    /// with zeros, a longer one truncated.
    pub fn write(&self, dst: &mut BytesMut) {
        match self {
            WifiPacket::Image(px) => {
                dst.reserve(1 + IMAGE_BYTES);
                dst.put_u8(IMAGE_ID);
                let n = px.len().min(IMAGE_BYTES);
                dst.put_slice(&px[..n]);
                dst.put_bytes(0, IMAGE_BYTES - n);
            }
            WifiPacket::Sensors(s) => {
                dst.put_u8(SENSORS_ID);
                dst.put_slice(&s.to_bytes(SENSORS_LEN_WIFI));
            }
            WifiPacket::Empty => dst.put_u8(EMPTY_ID),
        }
    }
}

/// PC side of the WiFi protocol.
#[derive(Debug, Clone, Default)]
pub struct WifiCodec {
    offset: u64,
}

impl WifiCodec {
    /// A fresh codec.
    pub fn new() -> WifiCodec {
        WifiCodec::default()
    }

    /// Bytes decoded so far.
    pub fn offset(&self) -> u64 {
        self.offset
    }
}

impl Encoder<WifiCommand> for WifiCodec {
    type Error = ProtoError;

    fn encode(&mut self, item: WifiCommand, dst: &mut BytesMut) -> Result<(), ProtoError> {
        dst.put_slice(&item.to_bytes());
        Ok(())
    }
}

impl Decoder for WifiCodec {
    type Item = WifiPacket;
    type Error = ProtoError;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<WifiPacket>, ProtoError> {
        let Some(&id) = src.first() else {
            return Ok(None);
        };
        let len = match id {
            IMAGE_ID => IMAGE_BYTES,
            SENSORS_ID => SENSORS_LEN_WIFI,
            EMPTY_ID => 0,
            _ => {
                let offset = self.offset;
                self.offset += src.len() as u64;
                src.clear();
                return Err(ProtoError::UnknownPacket { id, offset });
            }
        };
        if src.len() < 1 + len {
            src.reserve(1 + len - src.len());
            return Ok(None);
        }
        src.advance(1);
        let payload = src.split_to(len);
        self.offset += 1 + len as u64;
        Ok(Some(match id {
            IMAGE_ID => WifiPacket::Image(payload.to_vec()),
            SENSORS_ID => WifiPacket::Sensors(Box::new(
                AllSensors::from_bytes(&payload).unwrap_or_default(),
            )),
            _ => WifiPacket::Empty,
        }))
    }
}

/// Robot side of the WiFi protocol: cuts the PC's bytes into commands, skipping bytes that
/// cannot start one (anything but `0x80` at a packet boundary).
#[derive(Debug, Clone, Default)]
pub struct RobotWifiCodec {
    skipped: u64,
}

impl RobotWifiCodec {
    /// A fresh codec.
    pub fn new() -> RobotWifiCodec {
        RobotWifiCodec::default()
    }

    /// Bytes skipped because they could not start a command.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

impl Decoder for RobotWifiCodec {
    type Item = WifiCommand;
    type Error = ProtoError;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<WifiCommand>, ProtoError> {
        let skip = src
            .iter()
            .position(|&b| b == COMMAND_ID)
            .unwrap_or(src.len());
        src.advance(skip);
        self.skipped += skip as u64;
        if src.len() < COMMAND_LEN {
            src.reserve(COMMAND_LEN - src.len());
            return Ok(None);
        }
        let mut b = [0u8; COMMAND_LEN];
        b.copy_from_slice(&src[..COMMAND_LEN]);
        src.advance(COMMAND_LEN);
        Ok(Some(WifiCommand::from_bytes(&b)))
    }
}

impl Encoder<&WifiPacket> for RobotWifiCodec {
    type Error = ProtoError;

    fn encode(&mut self, item: &WifiPacket, dst: &mut BytesMut) -> Result<(), ProtoError> {
        item.write(dst);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn stop_command_bytes() {
        let b = WifiCommand::STOP.to_bytes();
        assert_eq!(b.len(), 21);
        assert_eq!(b[0], 0x80);
        assert!(b[1..].iter().all(|&x| x == 0));
    }

    #[test]
    fn packet_sizes_on_the_wire() {
        let mut b = BytesMut::new();
        WifiPacket::Image(vec![0; IMAGE_BYTES]).write(&mut b);
        assert_eq!(b.len(), 38_401);
        b.clear();
        WifiPacket::Sensors(Box::default()).write(&mut b);
        assert_eq!(b.len(), 105);
        b.clear();
        WifiPacket::Empty.write(&mut b);
        assert_eq!(&b[..], &[3]);
    }

    #[test]
    fn unknown_id_is_an_error_naming_the_offset() {
        let mut c = WifiCodec::new();
        let mut src = BytesMut::from(&[3u8, 3, 9][..]);
        assert_eq!(c.decode(&mut src).unwrap(), Some(WifiPacket::Empty));
        assert_eq!(c.decode(&mut src).unwrap(), Some(WifiPacket::Empty));
        let e = c.decode(&mut src).unwrap_err();
        assert!(e.to_string().contains("offset 2"), "{e}");
    }

    fn arb_actuators() -> impl Strategy<Value = Actuators> {
        (
            any::<u8>(),
            any::<i16>(),
            any::<i16>(),
            any::<u8>(),
            any::<[u8; 12]>(),
            any::<u8>(),
        )
            .prop_map(|(settings, left, right, leds, c, sound)| {
                let mut rgb = [[0u8; 3]; 4];
                for i in 0..4 {
                    rgb[i].copy_from_slice(&c[3 * i..3 * i + 3]);
                }
                Actuators {
                    settings,
                    left,
                    right,
                    leds,
                    rgb,
                    sound,
                }
            })
    }

    fn arb_packet() -> impl Strategy<Value = WifiPacket> {
        prop_oneof![
            Just(WifiPacket::Empty),
            any::<u8>()
                .prop_map(|x| WifiPacket::Image((0..IMAGE_BYTES).map(|i| (i as u8) ^ x).collect())),
            (
                any::<[u16; 8]>(),
                any::<[u16; 8]>(),
                any::<[i16; 2]>(),
                any::<u16>(),
                any::<u8>()
            )
                .prop_map(|(p, a, s, tof, button)| {
                    let mut x = AllSensors {
                        proximity: p,
                        ambient: a,
                        steps: s,
                        ..Default::default()
                    };
                    x.extras.tof_mm = tof;
                    x.extras.button = button;
                    x.extras.acc_spherical = [1.5, -2.0, 90.0];
                    WifiPacket::Sensors(Box::new(x))
                }),
        ]
    }

    proptest! {
        #[test]
        fn commands_round_trip(cmds in prop::collection::vec((any::<u8>(), arb_actuators()), 0..8),
                               junk in prop::collection::vec(0u8..0x80, 0..5), chunk in 1usize..40) {
            let cmds: Vec<WifiCommand> = cmds.into_iter().map(|(request, actuators)| WifiCommand { request, actuators }).collect();
            let mut pc = WifiCodec::new();
            let mut wire = BytesMut::new();
            wire.extend_from_slice(&junk);
            for c in &cmds { pc.encode(*c, &mut wire).unwrap(); }
            let mut robot = RobotWifiCodec::new();
            let mut src = BytesMut::new();
            let mut got = Vec::new();
            for piece in wire.chunks(chunk) {
                src.extend_from_slice(piece);
                while let Some(c) = robot.decode(&mut src).unwrap() { got.push(c); }
            }
            prop_assert_eq!(got, cmds);
        }

        #[test]
        fn packets_round_trip(pkts in prop::collection::vec(arb_packet(), 0..4), chunk in 1usize..5000) {
            let mut robot = RobotWifiCodec::new();
            let mut wire = BytesMut::new();
            for p in &pkts { robot.encode(p, &mut wire).unwrap(); }
            let mut pc = WifiCodec::new();
            let mut src = BytesMut::new();
            let mut got = Vec::new();
            for piece in wire.chunks(chunk) {
                src.extend_from_slice(piece);
                while let Some(p) = pc.decode(&mut src).unwrap() { got.push(p); }
            }
            prop_assert_eq!(got, pkts);
        }

        #[test]
        fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
            let mut pc = WifiCodec::new();
            let mut src = BytesMut::from(&bytes[..]);
            for _ in 0..64 { if pc.decode(&mut src).is_err() { break; } }
            let mut robot = RobotWifiCodec::new();
            let mut src = BytesMut::from(&bytes[..]);
            while let Ok(Some(_)) = robot.decode(&mut src) {}
        }
    }
}
