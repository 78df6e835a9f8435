//! Byte-stream links to a robot and the session that runs the protocols over them.
//!
//! * [`Connector`] opens one byte stream ([`BoxStream`]) to a robot, again and again on
//!   reconnect: [`Transport::Serial`] (a serial port, e.g. `/dev/rfcomm0` or a USB tty, raw
//!   115200 8N1, see [`serial`]), [`Transport::Tcp`] (the e-puck2 WiFi port 1000) and
//!   [`Transport::Loopback`] (an in-memory `tokio::io::duplex` whose far end is usually the
//!   virtual robot, which sits above this module).
//! * [`impair`] wraps any stream with Bluetooth-like throttling and latency and with fault
//!   injection (dropped or corrupted bytes, disconnects).
//! * [`Session`] is the conversation with one robot (docs/protocols.md §5): drain, probe,
//!   camera set-up, stop; one round trip per [`Session::sense`], an immediate
//!   [`Session::actuate`]; resync, reconnect with backoff, stop first and last.

pub mod connect;
pub mod impair;
pub mod serial;
mod session;
pub mod tap;

pub use connect::{
    AsyncStream, BoxStream, Connector, LinkConfig, LinkError, LoopbackConnector, Transport,
};
pub use impair::{Impaired, Impairment};
pub use session::{LinkCounters, Session, StepUnwrapper};
pub use tap::{Tap, TapHandle};
