//! The virtual e-puck: the robot side of all three protocols over any [`epuck_sim::Body`],
//! behaving like the firmware in docs/protocols.md.
//!
//! * Serial (advanced sercom on an e-puck1, asercom2 on an e-puck2): [`SercomFirmware`], a
//!   byte-exact model of the robot's own command parser (docs/protocols.md §1.2), fed with
//!   the bytes as they arrive; its parser state outlives connections.
//! * WiFi: waits for the first 21-byte command, then streams continuously (one state every
//!   `wifi_period`, 10 ms like the firmware's `vTaskDelay`) and re-applies the last command,
//!   also after the client has gone — the e-puck2 keeps driving after a TCP drop.
//! * Time (the link-time rule of [`crate::virtual_robot`]): before executing each command (and each WiFi state), the body
//!   is advanced by the tokio time elapsed since the previous one. Under tokio's paused
//!   clock this makes a through-link run bit-identical to the direct one.

pub mod firmware;
pub mod listen;
mod plain_body;

use std::collections::VecDeque;
use std::io;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use bytes::BytesMut;
use epuck_sim::Body;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::task::JoinHandle;
use tokio::time::Instant;
use tokio_util::codec::Decoder;

use crate::frame::RobotModel;
use crate::link::{BoxStream, LoopbackConnector};
use crate::proto::Protocol;
use crate::proto::camera::{self, SENSOR_FOV_RAD};
use crate::proto::wifi::{self, RobotWifiCodec, WifiCommand, WifiPacket};

pub use firmware::SercomFirmware;
pub use plain_body::PlainBody;

/// Knobs of the virtual robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Period of one WiFi streaming state (firmware: 10 ms).
    pub wifi_period: Duration,
    /// Serial only: a camera that gives greyscale whatever `J` asks for (a fault to test
    /// `epuckd check` against; the AIS's blue test needs colour).
    pub grey_camera_only: bool,
    /// Drop a client that sends nothing for this long (`None`: never). A client that
    /// vanished without closing (a killed process behind a NAT, a cable pulled) must not
    /// hold the one-client robot forever.
    pub idle_timeout: Option<Duration>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            wifi_period: Duration::from_millis(10),
            grey_camera_only: false,
            idle_timeout: None,
        }
    }
}

/// Most WiFi commands queued between two streaming periods; older ones are dropped (a
/// client that floods commands must not grow the queue without bound).
const WIFI_QUEUE_MAX: usize = 64;

fn idle_error(after: Duration) -> io::Error {
    io::Error::new(
        io::ErrorKind::TimedOut,
        format!("the client sent nothing for {after:?}: dropped"),
    )
}

/// WiFi: commands pending at once from which the firmware keeps only the newest (§3.2).
const WIFI_COLLAPSE: usize = 5;

/// One virtual e-puck. Its firmware state (speeds, camera setting, parser state, the last
/// WiFi command) outlives connections, like a real robot's outlives Bluetooth links.
#[derive(Debug)]
pub struct VirtualRobot<B> {
    body: B,
    model: RobotModel,
    protocol: Protocol,
    options: Options,
    fw: SercomFirmware,
    wifi_cmd: Option<WifiCommand>,
    last: Instant,
    connections: u64,
}

impl<B: Body> VirtualRobot<B> {
    /// A robot just booted, at rest.
    pub fn new(body: B, model: RobotModel, protocol: Protocol, options: Options) -> Self {
        let mut fw = SercomFirmware::new(model);
        fw.set_grey_camera_only(options.grey_camera_only);
        VirtualRobot {
            body,
            model,
            protocol,
            options,
            fw,
            wifi_cmd: None,
            last: Instant::now(),
            connections: 0,
        }
    }

    /// The body.
    pub fn body(&self) -> &B {
        &self.body
    }

    /// The body, mutably.
    pub fn body_mut(&mut self) -> &mut B {
        &mut self.body
    }

    /// Give the body back.
    pub fn into_body(self) -> B {
        self.body
    }

    /// The serial firmware state.
    pub fn firmware(&self) -> &SercomFirmware {
        &self.fw
    }

    /// The last WiFi command applied.
    pub fn wifi_command(&self) -> Option<WifiCommand> {
        self.wifi_cmd
    }

    /// The wheel speeds the firmware is applying now.
    pub fn speeds(&self) -> [i16; 2] {
        match (self.protocol, self.wifi_cmd) {
            (Protocol::Wifi, Some(c)) if c.actuators.settings & 0b100 == 0 => [
                self.model.clamp_speed(c.actuators.left.into()),
                self.model.clamp_speed(c.actuators.right.into()),
            ],
            (Protocol::Wifi, _) => [0, 0],
            (Protocol::Sercom, _) => self.fw.speeds(),
        }
    }

    /// Connections served so far.
    pub fn connections(&self) -> u64 {
        self.connections
    }

    /// Serve one connection until the client goes away (EOF) or an I/O error.
    pub async fn serve<S: AsyncRead + AsyncWrite + Unpin>(&mut self, stream: S) -> io::Result<()> {
        self.connections += 1;
        match self.protocol {
            Protocol::Sercom => self.serve_sercom(stream).await,
            Protocol::Wifi => self.serve_wifi(stream).await,
        }
    }

    async fn serve_sercom<S: AsyncRead + AsyncWrite + Unpin>(
        &mut self,
        mut stream: S,
    ) -> io::Result<()> {
        let mut buf = BytesMut::with_capacity(4096);
        let mut out = Vec::with_capacity(4096);
        loop {
            let n = match self.options.idle_timeout {
                Some(t) => tokio::time::timeout(t, stream.read_buf(&mut buf))
                    .await
                    .map_err(|_| idle_error(t))??,
                None => stream.read_buf(&mut buf).await?,
            };
            if n == 0 {
                return Ok(());
            }
            firmware::catch_up(&mut self.body, &mut self.last);
            self.fw.feed(&mut self.body, &buf, &mut out);
            buf.clear();
            if !out.is_empty() {
                stream.write_all(&out).await?;
                stream.flush().await?;
                out.clear();
            }
        }
    }

    fn wifi_packets(&mut self, request: u8, dst: &mut BytesMut) {
        if request & (wifi::REQUEST_IMAGE | wifi::REQUEST_SENSORS) == 0 {
            WifiPacket::Empty.write(dst);
            return;
        }
        if request & wifi::REQUEST_IMAGE != 0 {
            let px = self
                .body
                .camera(wifi::IMAGE_WIDTH, wifi::IMAGE_HEIGHT, SENSOR_FOV_RAD);
            let mut bytes = Vec::with_capacity(wifi::IMAGE_BYTES);
            camera::put_rgb565(&mut bytes, &px);
            WifiPacket::Image(bytes).write(dst);
        }
        if request & wifi::REQUEST_SENSORS != 0 {
            let s = SercomFirmware::all_sensors(self.model, &mut self.body);
            WifiPacket::Sensors(Box::new(s)).write(dst);
        }
    }

    async fn serve_wifi<S: AsyncRead + AsyncWrite + Unpin>(
        &mut self,
        mut stream: S,
    ) -> io::Result<()> {
        let mut codec = RobotWifiCodec::new();
        let mut buf = BytesMut::with_capacity(4096);
        let mut queue: VecDeque<WifiCommand> = VecDeque::new();
        let mut out = BytesMut::with_capacity(wifi::IMAGE_BYTES + 256);
        // Nothing is sent until a complete command has arrived (§3.2 step 2).
        while queue.is_empty() {
            let n = match self.options.idle_timeout {
                Some(t) => tokio::time::timeout(t, stream.read_buf(&mut buf))
                    .await
                    .map_err(|_| idle_error(t))??,
                None => stream.read_buf(&mut buf).await?,
            };
            if n == 0 {
                return Ok(());
            }
            while let Ok(Some(c)) = codec.decode(&mut buf) {
                queue.push_back(c);
            }
        }
        let mut tick = tokio::time::interval(self.options.wifi_period);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut last_heard = Instant::now();
        loop {
            tokio::select! {
                biased;
                r = stream.read_buf(&mut buf) => {
                    if r? == 0 {
                        // The bytes before the EOF were received: the newest command is
                        // applied (and then kept, §3.2 step 5).
                        if let Some(c) = queue.pop_back() {
                            firmware::catch_up(&mut self.body, &mut self.last);
                            self.fw.actuators(&mut self.body, &c.actuators);
                            self.wifi_cmd = Some(c);
                        }
                        return Ok(());
                    }
                    last_heard = Instant::now();
                    while let Ok(Some(c)) = codec.decode(&mut buf) {
                        if queue.len() >= WIFI_QUEUE_MAX {
                            queue.pop_front();
                        }
                        queue.push_back(c);
                    }
                }
                _ = tick.tick() => {
                    if let Some(t) = self.options.idle_timeout
                        && last_heard.elapsed() >= t
                    {
                        return Err(idle_error(t));
                    }
                    if queue.len() >= WIFI_COLLAPSE {
                        let newest = queue.pop_back();
                        queue.clear();
                        queue.extend(newest);
                    }
                    if let Some(c) = queue.pop_front() {
                        self.wifi_cmd = Some(c);
                    }
                    let Some(c) = self.wifi_cmd else { continue };
                    firmware::catch_up(&mut self.body, &mut self.last);
                    self.fw.actuators(&mut self.body, &c.actuators);
                    self.wifi_packets(c.request, &mut out);
                    stream.write_all(&out).await?;
                    stream.flush().await?;
                    out.clear();
                }
            }
        }
    }
}

/// Serve one connection on a task and hand the body back when it ends.
pub fn spawn<B, S>(
    body: B,
    model: RobotModel,
    protocol: Protocol,
    stream: S,
    options: Options,
) -> JoinHandle<(B, io::Result<()>)>
where
    B: Body + Send + 'static,
    S: AsyncRead + AsyncWrite + Unpin + Send + 'static,
{
    tokio::spawn(async move {
        let mut robot = VirtualRobot::new(body, model, protocol, options);
        let r = robot.serve(stream).await;
        (robot.into_body(), r)
    })
}

/// A virtual robot shared between connections (for reconnect tests and the CLI).
pub type SharedRobot<B> = Arc<tokio::sync::Mutex<VirtualRobot<B>>>;

/// Wrap a robot for sharing.
pub fn shared<B: Body>(robot: VirtualRobot<B>) -> SharedRobot<B> {
    Arc::new(tokio::sync::Mutex::new(robot))
}

/// A loopback connector: every connect makes a `tokio::io::duplex` and serves its far end
/// with `robot` (waiting until the previous connection has ended). `wrap` may impair the
/// robot's side of each new stream (pass `|s| s` for a clean link).
pub fn loopback<B>(
    robot: SharedRobot<B>,
    mut wrap: impl FnMut(BoxStream) -> BoxStream + Send + 'static,
) -> LoopbackConnector
where
    B: Body + Send + 'static,
{
    loopback_with(robot, move |_, s| wrap(s), |_, s| s)
}

/// [`loopback`] with a wrapper for each side of connection number `n` (0, 1, ...):
/// `wrap_robot` gets the robot's end, `wrap_pc` the end the session reads and writes (wrap it
/// with [`crate::link::impair::impair`] to damage what the robot sends, or with a
/// [`crate::link::Tap`] to record the session's bytes).
pub fn loopback_with<B>(
    robot: SharedRobot<B>,
    mut wrap_robot: impl FnMut(u64, BoxStream) -> BoxStream + Send + 'static,
    mut wrap_pc: impl FnMut(u64, BoxStream) -> BoxStream + Send + 'static,
) -> LoopbackConnector
where
    B: Body + Send + 'static,
{
    let mut n = 0u64;
    LoopbackConnector::new("virtual robot", move || {
        let (near, far) = tokio::io::duplex(64 * 1024);
        let far = wrap_robot(n, Box::new(far));
        let near = wrap_pc(n, Box::new(near));
        n += 1;
        let robot = robot.clone();
        tokio::spawn(async move {
            let mut r = robot.lock_owned().await;
            if let Err(e) = r.serve(far).await {
                tracing::debug!("virtual robot connection ended: {e}");
            }
        });
        Ok(near)
    })
}

/// A [`Body`] behind an `Arc<Mutex<_>>`; every clone is the same body. A virtual robot drives
/// it from the wire while the daemon's run bookkeeping (or a test) reads its clock, looks at it
/// and re-places everything between runs.
///
/// `speed` scales the time the body is advanced by: at `--speed 10` the loop ticks every
/// 19.2 ms of real time and the body advances 192 ms per tick.
#[derive(Debug)]
pub struct SharedBody<B> {
    inner: Arc<Mutex<B>>,
    speed: f64,
}

impl<B> Clone for SharedBody<B> {
    fn clone(&self) -> Self {
        SharedBody {
            inner: Arc::clone(&self.inner),
            speed: self.speed,
        }
    }
}

impl<B> SharedBody<B> {
    /// Share `body`, advanced by the time it is given.
    pub fn new(body: B) -> Self {
        SharedBody::with_speed(body, 1.0)
    }

    /// Share `body`, advanced `speed` times faster than the time it is given.
    pub fn with_speed(body: B, speed: f64) -> Self {
        SharedBody {
            inner: Arc::new(Mutex::new(body)),
            speed,
        }
    }

    /// Lock the body (a poisoned lock is still usable: the body has no invariants a panic
    /// elsewhere could break halfway).
    pub fn lock(&self) -> MutexGuard<'_, B> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Run `f` on the body.
    pub fn with<R>(&self, f: impl FnOnce(&mut B) -> R) -> R {
        f(&mut self.lock())
    }
}

impl<B: Body> Body for SharedBody<B> {
    fn set_wheel_speeds(&mut self, left: i16, right: i16) {
        self.with(|b| b.set_wheel_speeds(left, right));
    }
    fn advance(&mut self, dt: Duration) {
        let dt = if self.speed == 1.0 {
            dt
        } else {
            dt.mul_f64(self.speed)
        };
        self.with(|b| b.advance(dt));
    }
    fn sim_time(&self) -> Duration {
        self.with(|b| b.sim_time())
    }
    fn proximity(&mut self) -> [u16; 8] {
        self.with(|b| b.proximity())
    }
    fn ambient(&mut self) -> [u16; 8] {
        self.with(|b| b.ambient())
    }
    fn camera(&mut self, width: u16, height: u16, fov_rad: f32) -> Vec<u16> {
        self.with(|b| b.camera(width, height, fov_rad))
    }
    fn camera_into(&mut self, width: u16, height: u16, fov_rad: f32, out: &mut Vec<u16>) {
        self.with(|b| b.camera_into(width, height, fov_rad, out));
    }
    fn steps(&self) -> [i32; 2] {
        self.with(|b| b.steps())
    }
    fn set_steps(&mut self, left: i32, right: i32) {
        self.with(|b| b.set_steps(left, right));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default)]
    struct Clock(Duration);

    impl Body for Clock {
        fn set_wheel_speeds(&mut self, _: i16, _: i16) {}
        fn advance(&mut self, dt: Duration) {
            self.0 += dt;
        }
        fn sim_time(&self) -> Duration {
            self.0
        }
        fn proximity(&mut self) -> [u16; 8] {
            [0; 8]
        }
        fn ambient(&mut self) -> [u16; 8] {
            [0; 8]
        }
        fn camera(&mut self, _: u16, _: u16, _: f32) -> Vec<u16> {
            Vec::new()
        }
        fn steps(&self) -> [i32; 2] {
            [0; 2]
        }
        fn set_steps(&mut self, _: i32, _: i32) {}
    }

    #[test]
    fn clones_share_one_body_and_speed_scales_time() {
        let mut a = SharedBody::with_speed(Clock::default(), 10.0);
        let b = a.clone();
        a.advance(Duration::from_millis(192) / 10);
        assert_eq!(b.sim_time(), Duration::from_millis(192));
    }
}
