//! Shared scaffolding of the link tests (`tests/link_*.rs`, and the daemon tests that look at
//! the wire): a robot end that records every byte it receives with its arrival time, and
//! checks of what is on the wire (a complete stop last, a stop first on every connection),
//! made with the robot side's own parser ([`RobotSercomCodec`]).
#![allow(dead_code)]

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bytes::BytesMut;
use epuck_sim::Body;
use epuckd::frame::RobotModel;
use epuckd::proto::epuck2::Actuators;
use epuckd::proto::sercom::{BinCommand, RobotInput, RobotSercomCodec};
use epuckd::virtual_robot::{PlainBody, SercomFirmware, SharedBody};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::time::Instant;
use tokio_util::codec::Decoder;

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
        let mut parser = RobotSercomCodec::new(self.model);
        let mut buf = BytesMut::with_capacity(4096);
        let mut out = Vec::new();
        let mut last = Instant::now();
        let mut in_request = false;
        loop {
            let before = buf.len();
            if stream.read_buf(&mut buf).await? == 0 {
                return Ok(());
            }
            let now = Instant::now();
            lock(&log).received.push(Chunk {
                at: now,
                bytes: buf[before..].to_vec(),
            });
            while let Ok(Some(input)) = parser.decode(&mut buf) {
                if let RobotInput::Command(c) = &input
                    && is_sensor(c)
                    && !in_request
                {
                    in_request = true;
                    lock(&log).requests.push(now);
                }
                if matches!(input, RobotInput::End) {
                    in_request = false;
                }
                let dt = Instant::now().saturating_duration_since(last);
                body.advance(dt);
                last = Instant::now();
                fw.lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .handle(&mut body, input, &mut out);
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

fn is_sensor(c: &BinCommand) -> bool {
    matches!(
        c,
        BinCommand::Proximity
            | BinCommand::Ambient
            | BinCommand::Steps
            | BinCommand::Image
            | BinCommand::GetAllSensors
    )
}

/// True for a command that stops both wheels.
pub fn is_stop(c: &BinCommand) -> bool {
    match c {
        BinCommand::SetSpeed { left: 0, right: 0 } => true,
        BinCommand::SetAllActuators(a) => {
            a.left == 0 && a.right == 0 && a.settings & Actuators::SETTINGS_STEPS == 0
        }
        _ => false,
    }
}

/// Everything the robot's parser makes of `bytes`, and whether it is left inside a batch.
pub fn parse(model: RobotModel, bytes: &[u8]) -> (Vec<RobotInput>, bool) {
    let mut p = RobotSercomCodec::new(model);
    let mut buf = BytesMut::from(bytes);
    let mut inputs = Vec::new();
    while let Ok(Some(i)) = p.decode(&mut buf) {
        inputs.push(i);
    }
    // Bytes left over are a half command (or half line).
    let half = !buf.is_empty();
    (inputs, p.in_batch() || p.in_line() || half)
}

/// Check that the last command in `bytes` is a complete, terminated stop and the robot's
/// parser is outside any batch and line afterwards. `Err` describes what is there instead.
pub fn stop_is_last(model: RobotModel, bytes: &[u8]) -> Result<(), String> {
    let (inputs, open) = parse(model, bytes);
    if open {
        return Err(format!(
            "the parser is left inside a batch or line; last inputs {:?}",
            tail(&inputs)
        ));
    }
    let last_cmd = inputs.iter().rposition(|i| !matches!(i, RobotInput::End));
    let Some(k) = last_cmd else {
        return Err("no command at all on the wire".into());
    };
    match &inputs[k] {
        RobotInput::Command(c) if is_stop(c) => {
            if inputs[k + 1..].iter().any(|i| matches!(i, RobotInput::End)) {
                Ok(())
            } else {
                Err(format!("the stop is not terminated: {:?}", tail(&inputs)))
            }
        }
        other => Err(format!(
            "the last command is {other:?}, not a stop; last inputs {:?}",
            tail(&inputs)
        )),
    }
}

/// Check that the first command of a connection (after the NULs and `\r` that close a
/// half-open batch or line) is a stop.
pub fn stop_is_first(model: RobotModel, bytes: &[u8]) -> Result<(), String> {
    let (inputs, _) = parse(model, bytes);
    match inputs.iter().find(|i| !matches!(i, RobotInput::End)) {
        Some(RobotInput::Command(c)) if is_stop(c) => Ok(()),
        other => Err(format!(
            "the first command is {other:?}, not a stop; first inputs {:?}",
            &inputs[..inputs.len().min(6)]
        )),
    }
}

fn tail(v: &[RobotInput]) -> &[RobotInput] {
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
    let mut p = RobotSercomCodec::new(model);
    let mut buf = BytesMut::new();
    for c in &w.received {
        buf.extend_from_slice(&c.bytes);
        while let Ok(Some(i)) = p.decode(&mut buf) {
            if let RobotInput::Command(cmd) = i
                && is_stop(&cmd)
            {
                return Some(c.at);
            }
        }
    }
    None
}

/// A scripted robot on `stream`: every ASCII line goes to `answer`, whose lines are sent
/// back (`\r\n` added); binary commands are parsed and ignored (no replies). For robots
/// that misbehave in one precise way.
pub async fn scripted_robot<S: AsyncRead + AsyncWrite + Unpin>(
    mut stream: S,
    model: RobotModel,
    mut answer: impl FnMut(&str) -> Vec<String>,
) {
    let mut parser = RobotSercomCodec::new(model);
    let mut buf = BytesMut::new();
    loop {
        match stream.read_buf(&mut buf).await {
            Ok(0) | Err(_) => return,
            Ok(_) => {}
        }
        while let Ok(Some(i)) = parser.decode(&mut buf) {
            if let RobotInput::Line(l) = i {
                let mut out = Vec::new();
                for a in answer(&l) {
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
        epuckd::virtual_robot::firmware::HW_VERSION.to_string(),
    ]
}

/// The e-puck1 stop as the session sends it last: `-'D'` 0, 0 and the batch's 0x00.
pub const EPUCK1_STOP_TERMINATED: [u8; 6] = [0xBC, 0, 0, 0, 0, 0];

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
