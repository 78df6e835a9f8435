//! Wire protocols of the e-puck robots, one sans-IO `tokio_util::codec` codec per framing,
//! PC side and robot side (byte-level reference: [`docs/protocols.md`](docs/protocols.md)).
//!
//! * [`sercom`]: e-puck1 advanced sercom and e-puck2 asercom2 over a serial line (Bluetooth
//!   RFCOMM or USB): binary batches ended by 0x00, plus the ASCII lines a session needs.
//! * [`wifi`]: the e-puck2 WiFi packets over TCP.
//! * [`epuck2`]: the actuator and sensor blocks the two e-puck2 protocols share.
//! * [`camera`]: pixel formats and the crop/subsample to the paper's 15 × 3 grid.
//!
//! Nothing here does I/O or reads a clock.

pub mod camera;
pub mod epuck2;
pub mod sercom;
pub mod wifi;

use serde::{Deserialize, Serialize};

/// Which framing a link speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    /// Serial (Bluetooth RFCOMM, USB, a pty): advanced sercom on an e-puck1, asercom2 on an
    /// e-puck2 (§1, §2).
    #[default]
    Sercom,
    /// e-puck2 WiFi packets over TCP (§3).
    Wifi,
}

impl std::fmt::Display for Protocol {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Protocol::Sercom => "sercom",
            Protocol::Wifi => "wifi",
        })
    }
}

/// A byte stream that does not follow the protocol, or a request that cannot be encoded.
#[derive(Debug, thiserror::Error)]
pub enum ProtoError {
    /// Bytes arrived although no reply was pending.
    #[error("unexpected byte 0x{byte:02X} at stream offset {offset}: no reply was pending")]
    Unexpected {
        /// The first unexpected byte.
        byte: u8,
        /// Its offset in the received stream.
        offset: u64,
    },
    /// An `-'I'` header that matches neither the configured camera nor the fallback.
    #[error(
        "bad image header at stream offset {offset}: mode {mode}, {width}x{height} (expected {expected} or the 40x40 RGB fallback)"
    )]
    BadImageHeader {
        /// Offset of the header.
        offset: u64,
        /// Mode byte.
        mode: u8,
        /// Width byte.
        width: u8,
        /// Height byte.
        height: u8,
        /// The configured geometry.
        expected: String,
    },
    /// A 12-bit sensor value above 4095.
    #[error("{what} value {value} out of range 0..=4095 at stream offset {offset}")]
    OutOfRange {
        /// Which sensor.
        what: &'static str,
        /// The value read.
        value: u16,
        /// Offset of the value.
        offset: u64,
    },
    /// A reply line without a line feed within the limit.
    #[error("reply line longer than {max} bytes at stream offset {offset}")]
    LineTooLong {
        /// The limit.
        max: usize,
        /// Offset of the line start.
        offset: u64,
    },
    /// A WiFi packet id other than 0x01, 0x02, 0x03.
    #[error("unknown WiFi packet id 0x{id:02X} at stream offset {offset}")]
    UnknownPacket {
        /// The id byte.
        id: u8,
        /// Its offset.
        offset: u64,
    },
    /// A request the codec refuses to encode.
    #[error("bad request: {0}")]
    BadRequest(String),
    /// I/O error of the underlying stream (when used with `Framed`).
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
}
