//! Shared scaffolding of the link tests (`tests/link_*.rs`, and the daemon tests that look at
//! the wire): a robot end that records every byte it receives with its arrival time, and
//! checks of what is on the wire (a complete stop last, a stop first on every connection),
//! made with the one robot-side parser, the byte-exact firmware model ([`SercomFirmware`]).
#![allow(dead_code)]

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bytes::BytesMut;
use epuck_sim::Body;
use epuckd::frame::RobotModel;
use epuckd::proto::sercom::cmd;
use epuckd::virtual_robot::firmware::{Exec, Executed};
use epuckd::virtual_robot::{PlainBody, SercomFirmware, SharedBody};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::time::Instant;

/// The e-puck1 binary stop: `-'D'` with speeds 0, 0.
pub const EPUCK1_STOP: [u8; 5] = [0xBC, 0, 0, 0, 0];

/// A body near the target, for short sessions.
pub fn body() -> SharedBody<PlainBody> {
    let mut b = PlainBody::new().with_pose(0.42, 0.0, 0.0);
    b.target = (0.46, 0.0);
    SharedBody::new(b)
}

/// Bytes as they arrived at the robot end.
#[derive(Debug, Clone)]
pub struct Chunk {
    /// When the robot end read them.
    pub at: Instant,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// What a recording robot end saw on one connection.
#[derive(Debug, Default)]
pub struct Wire {
    /// Every chunk received, in order.
    pub received: Vec<Chunk>,
    /// When each batch reply was completely written (the end of an exchange).
    pub replied: Vec<Instant>,
    /// When each binary sensor request (a batch holding a sensor command) began to arrive.
    pub requests: Vec<Instant>,
}

impl Wire {
    /// All received bytes.
    pub fn bytes(&self) -> Vec<u8> {
        self.received.iter().flat_map(|c| c.bytes.clone()).collect()
    }
}

/// Shared handle on a [`Wire`].
pub type WireLog = Arc<Mutex<Wire>>;

/// Lock, ignoring poisoning (a failed test thread must not hide the log).
pub fn lock(w: &WireLog) -> std::sync::MutexGuard<'_, Wire> {
    w.lock().unwrap_or_else(|e| e.into_inner())
}

/// How the recording robot end behaves.
#[derive(Debug, Clone)]
pub struct RobotEnd {
    /// Firmware generation.
    pub model: RobotModel,
    /// Wait this long before sending each reply (Bluetooth latency, a slow image).
    pub reply_delay: Duration,
    /// While set, the robot reads and records but answers nothing (a frozen firmware).
    pub frozen: Arc<AtomicBool>,
}

impl RobotEnd {
    /// An e-puck1 answering at once.
    pub fn epuck1() -> RobotEnd {
        RobotEnd {
            model: RobotModel::Epuck1,
            reply_delay: Duration::ZERO,
            frozen: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Serve `stream` until it ends, recording into `log`: the firmware's parser and
    /// command handler on a shared body, like `epuckd::virtual_robot`, plus timestamps.
    pub async fn serve<S: AsyncRead + AsyncWrite + Unpin>(
        &self,
        mut stream: S,
        body: SharedBody<PlainBody>,
        fw: Arc<Mutex<SercomFirmware>>,
        log: WireLog,
    ) -> std::io::Result<()> {
        let mut body = body;
        let mut buf = BytesMut::with_capacity(4096);
        let mut out = Vec::new();
        let mut last = Instant::now();
        let mut in_request = false;
        loop {
            buf.clear();
            if stream.read_buf(&mut buf).await? == 0 {
                return Ok(());
            }
            let now = Instant::now();
            lock(&log).received.push(Chunk {
                at: now,
                bytes: buf.to_vec(),
            });
            let dt = Instant::now().saturating_duration_since(last);
            body.advance(dt);
            last = Instant::now();
            let units = {
                let mut f = fw.lock().unwrap_or_else(|e| e.into_inner());
                f.record(true);
                f.feed(&mut body, &buf, &mut out);
                f.take_log()
            };
            for u in units {
                match u.what {
                    Exec::Binary { command, .. } if is_sensor(command) && !in_request => {
                        in_request = true;
                        lock(&log).requests.push(now);
                    }
                    Exec::BatchEnd { .. } => in_request = false,
                    _ => {}
                }
            }
            if self.frozen.load(Ordering::Relaxed) {
                out.clear();
                continue;
            }
            if !out.is_empty() {
                if !self.reply_delay.is_zero() {
                    tokio::time::sleep(self.reply_delay).await;
                }
                stream.write_all(&out).await?;
                stream.flush().await?;
                out.clear();
                lock(&log).replied.push(Instant::now());
            }
        }
    }
}

fn is_sensor(command: u8) -> bool {
    matches!(
        command,
        cmd::PROXIMITY | cmd::AMBIENT | cmd::STEPS | cmd::IMAGE | cmd::ALL_SENSORS
    )
}

/// True for a unit that commands something: a known binary command or an ASCII line.
fn is_command(u: &Executed) -> bool {
    matches!(u.what, Exec::Binary { .. } | Exec::Line(_))
}

/// Everything the robot's parser (fresh, idle) executes of `bytes`, and whether it is left
/// inside a batch, a command or a line.
pub fn parse(model: RobotModel, bytes: &[u8]) -> (Vec<Executed>, bool) {
    let mut fw = SercomFirmware::new(model);
    fw.record(true);
    let mut body = PlainBody::new();
    fw.feed(&mut body, bytes, &mut Vec::new());
    (fw.take_log(), !fw.state().is_idle())
}

/// Check that the last command in `bytes` is a complete stop and the robot's parser is idle
/// afterwards. `Err` describes what is there instead.
pub fn stop_is_last(model: RobotModel, bytes: &[u8]) -> Result<(), String> {
    let (units, open) = parse(model, bytes);
    if open {
        return Err(format!(
            "the parser is left inside a batch, command or line; last units {:?}",
            tail(&units)
        ));
    }
    match units.iter().rev().find(|u| is_command(u)) {
        Some(u) if u.is_stop(model) => Ok(()),
        Some(u) => Err(format!(
            "the last command is {u:?}, not a stop; last units {:?}",
            tail(&units)
        )),
        None => Err("no command at all on the wire".into()),
    }
}

/// Check that the first command a fresh parser executes of `bytes` is a stop.
pub fn stop_is_first(model: RobotModel, bytes: &[u8]) -> Result<(), String> {
    let (units, _) = parse(model, bytes);
    match units.iter().find(|u| is_command(u)) {
        Some(u) if u.is_stop(model) => Ok(()),
        other => Err(format!(
            "the first command is {other:?}, not a stop; first units {:?}",
            &units[..units.len().min(6)]
        )),
    }
}

fn tail(v: &[Executed]) -> &[Executed] {
    &v[v.len().saturating_sub(6)..]
}

/// The robot's end of one connection, recording what the robot receives (with arrival
/// times) before any fault injection wrapped around it; after `freeze_at` the robot's
/// replies are swallowed (a frozen firmware: it reads but answers nothing).
pub struct Recorder {
    inner: epuckd::link::BoxStream,
    log: WireLog,
    freeze_at: Option<Instant>,
}

impl Recorder {
    /// Wrap the robot's end `inner`; the log gets the connection's opening time as its
    /// first (empty) chunk.
    pub fn new(inner: epuckd::link::BoxStream, freeze_at: Option<Instant>) -> (Recorder, WireLog) {
        let log = WireLog::default();
        lock(&log).received.push(Chunk {
            at: Instant::now(),
            bytes: Vec::new(),
        });
        (
            Recorder {
                inner,
                log: log.clone(),
                freeze_at,
            },
            log,
        )
    }
}

impl AsyncRead for Recorder {
    fn poll_read(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
        buf: &mut tokio::io::ReadBuf<'_>,
    ) -> std::task::Poll<std::io::Result<()>> {
        let before = buf.filled().len();
        let r = std::pin::Pin::new(&mut self.inner).poll_read(cx, buf);
        if let std::task::Poll::Ready(Ok(())) = r
            && buf.filled().len() > before
        {
            let bytes = buf.filled()[before..].to_vec();
            lock(&self.log).received.push(Chunk {
                at: Instant::now(),
                bytes,
            });
        }
        r
    }
}

impl AsyncWrite for Recorder {
    fn poll_write(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
        buf: &[u8],
    ) -> std::task::Poll<std::io::Result<usize>> {
        if self.freeze_at.is_some_and(|t| Instant::now() >= t) {
            return std::task::Poll::Ready(Ok(buf.len()));
        }
        std::pin::Pin::new(&mut self.inner).poll_write(cx, buf)
    }
    fn poll_flush(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<std::io::Result<()>> {
        std::pin::Pin::new(&mut self.inner).poll_flush(cx)
    }
    fn poll_shutdown(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<std::io::Result<()>> {
        std::pin::Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// When the first stop command of a connection arrived (the chunk that completes it).
pub fn first_stop_at(model: RobotModel, w: &Wire) -> Option<Instant> {
    let mut fw = SercomFirmware::new(model);
    fw.record(true);
    let mut body = PlainBody::new();
    for c in &w.received {
        fw.feed(&mut body, &c.bytes, &mut Vec::new());
        if fw.take_log().iter().any(|u| u.is_stop(model)) {
            return Some(c.at);
        }
    }
    None
}

/// A scripted robot on `stream`: the firmware's parser reads what arrives, every ASCII line
/// goes to `answer` (without its terminator), whose lines are sent back (`\r\n` added);
/// nothing else is answered. For robots that misbehave in one precise way.
pub async fn scripted_robot<S: AsyncRead + AsyncWrite + Unpin>(
    mut stream: S,
    model: RobotModel,
    mut answer: impl FnMut(&str) -> Vec<String>,
) {
    let mut fw = SercomFirmware::new(model);
    fw.record(true);
    let mut body = PlainBody::new();
    let mut buf = BytesMut::new();
    loop {
        buf.clear();
        match stream.read_buf(&mut buf).await {
            Ok(0) | Err(_) => return,
            Ok(_) => {}
        }
        fw.feed(&mut body, &buf, &mut Vec::new());
        for u in fw.take_log() {
            if let Exec::Line(l) = u.what {
                let text = String::from_utf8_lossy(&l[..l.len() - 1]).into_owned();
                let mut out = Vec::new();
                for a in answer(&text) {
                    out.extend_from_slice(a.as_bytes());
                    out.extend_from_slice(b"\r\n");
                }
                if stream.write_all(&out).await.is_err() {
                    return;
                }
            }
        }
    }
}

/// The `V` reply of a virtual e-puck1, for scripted robots.
pub fn epuck1_banner() -> Vec<String> {
    vec![
        epuckd::virtual_robot::firmware::EPUCK1_VERSION.to_string(),
        "HW version: FFF7".to_string(),
    ]
}

/// A child process killed (and reaped) when the test ends, however it ends.
pub struct Child(pub std::process::Child);

impl Drop for Child {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Start `epuckd virtual-robot ARGS` and return it with its first stdout line (where it
/// listens).
pub fn start_virtual_robot(args: &[&str]) -> (Child, String) {
    use std::io::BufRead;
    let mut c = Child(
        std::process::Command::new(env!("CARGO_BIN_EXE_epuckd"))
            .arg("virtual-robot")
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::inherit())
            .spawn()
            .expect("start epuckd virtual-robot"),
    );
    let mut line = String::new();
    if let Some(out) = c.0.stdout.take() {
        let _ = std::io::BufReader::new(out).read_line(&mut line);
    }
    (c, line)
}
