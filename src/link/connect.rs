//! Opening byte streams to a robot: the [`Connector`] trait, the [`Transport`]s (serial, TCP,
//! in-memory loopback), their [`LinkConfig`] (timeouts, backoff) and the [`LinkError`]s every
//! part of the link reports.

use super::serial;
use crate::proto::ProtoError;
use futures::future::BoxFuture;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::PathBuf;
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite};

/// Any bidirectional byte stream a session can run over.
pub trait AsyncStream: AsyncRead + AsyncWrite + Unpin + Send {}
impl<T: AsyncRead + AsyncWrite + Unpin + Send> AsyncStream for T {}

/// A boxed byte stream to a robot.
pub type BoxStream = Box<dyn AsyncStream>;

/// Opens byte streams to one robot; called again on every reconnect.
pub trait Connector: Send {
    /// Open a new stream.
    fn connect(&mut self) -> BoxFuture<'_, io::Result<BoxStream>>;
    /// What this connects to, for logs and errors (a path, an address).
    fn describe(&self) -> String;
}

/// A loopback connector: each connect calls a function that returns a fresh stream (for
/// example one end of a `tokio::io::duplex` whose other end a virtual robot serves).
pub struct LoopbackConnector {
    make: Box<dyn FnMut() -> io::Result<BoxStream> + Send>,
    name: String,
}

impl std::fmt::Debug for LoopbackConnector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoopbackConnector")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl LoopbackConnector {
    /// A connector calling `make` on every connect.
    pub fn new(
        name: impl Into<String>,
        make: impl FnMut() -> io::Result<BoxStream> + Send + 'static,
    ) -> LoopbackConnector {
        LoopbackConnector {
            make: Box::new(make),
            name: name.into(),
        }
    }
}

impl Connector for LoopbackConnector {
    fn connect(&mut self) -> BoxFuture<'_, io::Result<BoxStream>> {
        let r = (self.make)();
        Box::pin(async move { r })
    }

    fn describe(&self) -> String {
        format!("loopback:{}", self.name)
    }
}

/// Where the robot is.
#[derive(Debug)]
pub enum Transport {
    /// A serial device (`/dev/rfcomm0`, `/dev/ttyACM0`, a pty symlink), opened raw 8N1.
    Serial {
        /// Device path.
        path: PathBuf,
        /// Baud rate (115200 for every e-puck link).
        baud: u32,
    },
    /// A TCP address (`192.168.1.10:1000`).
    Tcp {
        /// `host:port`.
        addr: String,
    },
    /// An in-memory stream.
    Loopback(LoopbackConnector),
}

impl Transport {
    /// A serial device at 115200 baud.
    pub fn serial(path: impl Into<PathBuf>) -> Transport {
        Transport::Serial {
            path: path.into(),
            baud: serial::BAUD,
        }
    }

    /// A TCP address.
    pub fn tcp(addr: impl Into<String>) -> Transport {
        Transport::Tcp { addr: addr.into() }
    }

    /// Parse an address string: `tcp:HOST:PORT` (WiFi), `serial:PATH` or a plain path
    /// (`/dev/rfcomm0`, a pty symlink). Returns the transport and the protocol it usually
    /// carries (WiFi on TCP, sercom on serial).
    pub fn parse(s: &str) -> Result<(Transport, crate::proto::Protocol), LinkError> {
        use crate::proto::Protocol;
        if let Some(a) = s.strip_prefix("tcp:") {
            if a.rsplit_once(':')
                .is_none_or(|(h, p)| h.is_empty() || p.parse::<u16>().is_err())
            {
                return Err(LinkError::Config(format!(
                    "robot address {s:?}: expected tcp:HOST:PORT, e.g. tcp:192.168.1.10:1000"
                )));
            }
            return Ok((Transport::tcp(a), Protocol::Wifi));
        }
        let path = s.strip_prefix("serial:").unwrap_or(s);
        if path.is_empty() {
            return Err(LinkError::Config(format!(
                "robot address {s:?}: expected a serial device path or tcp:HOST:PORT"
            )));
        }
        Ok((Transport::serial(path), Protocol::Sercom))
    }
}

impl Connector for Transport {
    fn connect(&mut self) -> BoxFuture<'_, io::Result<BoxStream>> {
        Box::pin(async move {
            match self {
                Transport::Serial { path, baud } => {
                    let s = serial::open(path.clone(), *baud).await?;
                    Ok(Box::new(s) as BoxStream)
                }
                Transport::Tcp { addr } => {
                    let s = tokio::net::TcpStream::connect(addr.as_str()).await?;
                    s.set_nodelay(true)?;
                    Ok(Box::new(s) as BoxStream)
                }
                Transport::Loopback(l) => l.connect().await,
            }
        })
    }

    fn describe(&self) -> String {
        match self {
            Transport::Serial { path, .. } => path.display().to_string(),
            Transport::Tcp { addr } => format!("tcp:{addr}"),
            Transport::Loopback(l) => l.describe(),
        }
    }
}

impl<C: Connector + ?Sized> Connector for Box<C> {
    fn connect(&mut self) -> BoxFuture<'_, io::Result<BoxStream>> {
        (**self).connect()
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
}

/// Timing and camera knobs of a session (serde, every field defaulted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkConfig {
    /// Deadline of one exchange (request written → whole reply read), ms. DRV-E1 uses 10 s
    /// for Bluetooth latency spikes; a 40 × 40 image alone takes 280 ms at 115200 baud.
    pub exchange_timeout_ms: u64,
    /// Silence that ends a drain (on connect and resync), ms (DRV-E1: 0.5 s).
    pub drain_silence_ms: u64,
    /// Longest a drain may take even if the robot keeps talking, ms.
    pub drain_max_ms: u64,
    /// Deadline for opening the stream, ms (an RFCOMM open can take seconds).
    pub connect_timeout_ms: u64,
    /// First reconnect delay, ms; doubled after every failed attempt.
    pub reconnect_initial_ms: u64,
    /// Longest reconnect delay, ms.
    pub reconnect_max_ms: u64,
    /// Reconnect attempts before giving up (0 = never give up).
    pub reconnect_attempts: u32,
    /// Camera grid width delivered in frames (the paper's 15).
    pub camera_width: u16,
    /// Camera grid height (the paper's 3).
    pub camera_height: u16,
    /// Horizontal field of view of the grid, rad (the paper's 0.3).
    pub camera_fov_rad: f32,
    /// Longest a final stop may take to reach the device (written, drained, and on WiFi
    /// acknowledged by the robot's `0x03`), ms. Bounds the exit after SIGTERM.
    pub stop_timeout_ms: u64,
    /// `J` + `I` rounds per connect before the camera set-up counts as failed (a corrupted
    /// byte in one round is cured by the next).
    pub camera_attempts: u32,
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig {
            exchange_timeout_ms: 2000,
            drain_silence_ms: 500,
            drain_max_ms: 5000,
            connect_timeout_ms: 10_000,
            reconnect_initial_ms: 250,
            reconnect_max_ms: 8000,
            reconnect_attempts: 20,
            camera_width: 15,
            camera_height: 3,
            camera_fov_rad: 0.3,
            stop_timeout_ms: 800,
            camera_attempts: 3,
        }
    }
}

impl LinkConfig {
    /// Short drains and deadlines for tests over in-memory or local links.
    pub fn fast() -> LinkConfig {
        LinkConfig {
            exchange_timeout_ms: 500,
            drain_silence_ms: 50,
            drain_max_ms: 1000,
            connect_timeout_ms: 2000,
            reconnect_initial_ms: 20,
            reconnect_max_ms: 200,
            reconnect_attempts: 10,
            ..LinkConfig::default()
        }
    }

    /// Check every field; the error names the field and the value.
    pub fn validate(&self) -> Result<(), LinkError> {
        let bad = |field: &str, v: String| Err(LinkError::Config(format!("{field} = {v}: ")));
        for (f, v) in [
            ("exchange_timeout_ms", self.exchange_timeout_ms),
            ("drain_silence_ms", self.drain_silence_ms),
            ("drain_max_ms", self.drain_max_ms),
            ("connect_timeout_ms", self.connect_timeout_ms),
            ("stop_timeout_ms", self.stop_timeout_ms),
        ] {
            if v == 0 {
                return bad(f, v.to_string()).map_err(|e| e.append("must be > 0"));
            }
        }
        if self.camera_attempts == 0 {
            return bad("camera_attempts", "0".into()).map_err(|e| e.append("must be >= 1"));
        }
        if self.camera_width == 0 || self.camera_height == 0 {
            return bad(
                "camera_width x camera_height",
                format!("{}x{}", self.camera_width, self.camera_height),
            )
            .map_err(|e| e.append("must be at least 1x1"));
        }
        if !(self.camera_fov_rad > 0.0
            && self.camera_fov_rad <= crate::proto::camera::SENSOR_FOV_RAD)
        {
            return bad("camera_fov_rad", self.camera_fov_rad.to_string()).map_err(|e| {
                e.append(&format!(
                    "must be in (0, {:.3}], the camera's field of view",
                    crate::proto::camera::SENSOR_FOV_RAD
                ))
            });
        }
        Ok(())
    }

    pub(crate) fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }
}

/// What went wrong on a link.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// No complete reply before the deadline.
    #[error("no complete reply to {what} within {after:?}")]
    Timeout {
        /// The exchange.
        what: &'static str,
        /// The deadline.
        after: Duration,
    },
    /// The stream ended (robot out of range, pty closed, TCP closed).
    #[error("link closed by the far end")]
    Eof,
    /// An I/O error of the stream (BrokenPipe, EIO, ...).
    #[error("I/O error on the link: {0}")]
    Io(#[from] io::Error),
    /// Bytes that do not follow the protocol.
    #[error("garbage from the robot: {0}")]
    Garbage(#[from] ProtoError),
    /// Opening the stream failed.
    #[error("cannot connect to {target}: {source}")]
    Connect {
        /// What was opened.
        target: String,
        /// Why it failed.
        source: io::Error,
    },
    /// The robot did not identify itself as expected.
    #[error("robot did not answer the probe: {0}")]
    Probe(String),
    /// A bad configuration (permanent).
    #[error("bad link configuration: {0}")]
    Config(String),
    /// The robot cannot do what the configuration asks (permanent): a `V` banner of the
    /// other robot generation, a camera setting it consistently refuses.
    #[error("{0}")]
    WrongRobot(String),
    /// The camera set-up (`J`, checked with `I`) did not take this time (transient: a
    /// corrupted reply; the next connect tries again).
    #[error("camera set-up failed: {0}")]
    Camera(String),
    /// Reconnecting failed every time (permanent).
    #[error("gave up reconnecting to {target} after {attempts} attempts; last error: {last}")]
    GaveUp {
        /// What was opened.
        target: String,
        /// Attempts made.
        attempts: u32,
        /// The last failure.
        last: String,
    },
}

impl LinkError {
    /// True for link faults a resync or reconnect can cure (timeout, EOF, BrokenPipe, EIO,
    /// garbage, failed connect or probe); false for a bad configuration or after giving up.
    pub fn is_transient(&self) -> bool {
        !self.is_permanent() && !matches!(self, LinkError::GaveUp { .. })
    }

    /// True for errors that no retry can cure: fix the configuration (exit status 1).
    pub fn is_permanent(&self) -> bool {
        match self {
            LinkError::Config(_) | LinkError::WrongRobot(_) => true,
            // Not a tty, an invalid address: opening again will not help.
            LinkError::Connect { source, .. } => source.kind() == io::ErrorKind::InvalidInput,
            _ => false,
        }
    }

    /// True when the stream itself is gone, so that only a reconnect helps.
    pub fn is_link_lost(&self) -> bool {
        matches!(
            self,
            LinkError::Eof | LinkError::Io(_) | LinkError::Connect { .. }
        )
    }

    fn append(self, s: &str) -> LinkError {
        match self {
            LinkError::Config(m) => LinkError::Config(format!("{m}{s}")),
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transport_from_address_strings() {
        use crate::proto::Protocol;
        let (t, p) = Transport::parse("tcp:127.0.0.1:1000").unwrap();
        assert_eq!(
            (t.describe(), p),
            ("tcp:127.0.0.1:1000".to_string(), Protocol::Wifi)
        );
        let (t, p) = Transport::parse("/dev/rfcomm0").unwrap();
        assert_eq!(
            (t.describe(), p),
            ("/dev/rfcomm0".to_string(), Protocol::Sercom)
        );
        let (t, _) = Transport::parse("serial:/tmp/epuck").unwrap();
        assert_eq!(t.describe(), "/tmp/epuck");
        let e = Transport::parse("tcp:nohost").unwrap_err();
        assert!(e.to_string().contains("tcp:HOST:PORT"), "{e}");
        assert!(Transport::parse("").is_err());
    }

    #[test]
    fn config_defaults_and_errors() {
        LinkConfig::default().validate().unwrap();
        LinkConfig::fast().validate().unwrap();
        let c: LinkConfig = toml::from_str("exchange_timeout_ms = 0").unwrap();
        let e = c.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "bad link configuration: exchange_timeout_ms = 0: must be > 0"
        );
        assert!(!e.is_transient());
        assert!(toml::from_str::<LinkConfig>("bogus = 1").is_err());
        let c = LinkConfig {
            camera_fov_rad: 2.0,
            ..LinkConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("camera_fov_rad = 2")
        );
        assert!(LinkError::Eof.is_transient() && LinkError::Eof.is_link_lost());
    }
}
