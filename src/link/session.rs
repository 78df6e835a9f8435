//! The session with one robot (docs/protocols.md §5, §7; the control cycle of [`crate::controller`]).

use std::time::Duration;

use bytes::BytesMut;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::time::Instant;
use tokio_util::codec::{Decoder, Encoder};

use super::connect::{BoxStream, Connector, LinkConfig, LinkError};
use crate::frame::{RobotModel, SensorFrame, SensorRequest, WheelCommand};
use crate::proto::Protocol;
use crate::proto::camera::{self, CameraGeometry, SENSOR_FOV_RAD, SENSOR_WIDTH};
use crate::proto::epuck2::Actuators;
use crate::proto::sercom::{
    BinCommand, EPUCK1_IMAGE_BUFFER, EPUCK2_IMAGE_BUFFER, ReplyBlock, SercomCodec, SercomReply,
    SercomRequest,
};
use crate::proto::wifi::{self, WifiCodec, WifiCommand, WifiPacket};

/// Link statistics, for telemetry and the bench.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Completed sense round trips.
    pub exchanges: u64,
    /// Exchanges that missed their deadline.
    pub timeouts: u64,
    /// Replies that did not follow the protocol.
    pub garbage: u64,
    /// Resynchronisations (zeros, drain, re-probe).
    pub resyncs: u64,
    /// Successful reconnects.
    pub reconnects: u64,
    /// Bytes written to the robot.
    pub bytes_out: u64,
    /// Bytes read from the robot.
    pub bytes_in: u64,
}

/// Unwraps the firmware's 16-bit step counters into 64-bit totals (§1.6, §5.2 item 8): each
/// new reading moves the total by the wrapped 16-bit difference.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepUnwrapper {
    last: Option<[i16; 2]>,
    total: [i64; 2],
}

impl StepUnwrapper {
    /// Feed one raw reading; returns the unwrapped counters.
    pub fn update(&mut self, raw: [i16; 2]) -> [i64; 2] {
        match self.last {
            None => self.total = [i64::from(raw[0]), i64::from(raw[1])],
            Some(last) => {
                for i in 0..2 {
                    self.total[i] += i64::from(raw[i].wrapping_sub(last[i]));
                }
            }
        }
        self.last = Some(raw);
        self.total
    }
}

/// How the camera is set up on this robot and link.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CameraPlan {
    /// What `J` asks for (serial only).
    geometry: CameraGeometry,
    /// Field of view of the image the robot sends.
    image_fov: f32,
}

/// The conversation with one robot over a reconnectable byte stream.
pub struct Session {
    connector: Box<dyn Connector>,
    model: RobotModel,
    protocol: Protocol,
    cfg: LinkConfig,
    stream: Option<BoxStream>,
    rbuf: BytesMut,
    wbuf: BytesMut,
    sercom: SercomCodec,
    wifi: WifiCodec,
    camera: CameraPlan,
    started: Instant,
    steps: StepUnwrapper,
    last_cmd: WheelCommand,
    sent_leds: Option<u8>,
    wifi_fresh: bool,
    firmware: Option<String>,
    counters: LinkCounters,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("target", &self.connector.describe())
            .field("model", &self.model)
            .field("protocol", &self.protocol)
            .field("firmware", &self.firmware)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn camera_plan(
    model: RobotModel,
    protocol: Protocol,
    cfg: &LinkConfig,
) -> Result<CameraPlan, LinkError> {
    let (w, h, fov) = (cfg.camera_width, cfg.camera_height, cfg.camera_fov_rad);
    // Sensor columns that span the field of view.
    let columns = f32::from(SENSOR_WIDTH) * fov / SENSOR_FOV_RAD;
    let plan = match (protocol, model) {
        (Protocol::Wifi, _) => CameraPlan {
            geometry: CameraGeometry {
                mode: camera::MODE_RGB565,
                width: wifi::IMAGE_WIDTH,
                height: wifi::IMAGE_HEIGHT,
                zoom: 4,
            },
            image_fov: SENSOR_FOV_RAD,
        },
        (Protocol::Sercom, RobotModel::Epuck1) => {
            // The paper's grid: zoom = columns / width (15 × 3 over 0.3 rad → J,1,15,3,15).
            let zoom = (columns / f32::from(w)).round().max(1.0) as u16;
            let g = CameraGeometry {
                mode: camera::MODE_RGB565,
                width: w,
                height: h,
                zoom,
            };
            CameraPlan {
                geometry: g,
                image_fov: g.fov_rad(),
            }
        }
        (Protocol::Sercom, RobotModel::Epuck2) => {
            // asercom2 forces zoom to 1, 2 or 4 (§2.2): read the field of view at zoom 4 and
            // subsample the columns on the PC.
            let zoom = 4u16;
            let width = ((columns / f32::from(zoom)).round() as u16).max(w);
            let g = CameraGeometry {
                mode: camera::MODE_RGB565,
                width,
                height: h,
                zoom,
            };
            CameraPlan {
                geometry: g,
                image_fov: g.fov_rad(),
            }
        }
    };
    let limit = match model {
        RobotModel::Epuck1 => EPUCK1_IMAGE_BUFFER - 3,
        RobotModel::Epuck2 => EPUCK2_IMAGE_BUFFER,
    };
    if protocol == Protocol::Sercom && plan.geometry.pixel_bytes() > limit {
        return Err(LinkError::Config(format!(
            "camera_width x camera_height = {w}x{h} needs {} image bytes, more than the {model:?} buffer ({limit})",
            plan.geometry.pixel_bytes()
        )));
    }
    Ok(plan)
}

impl Session {
    /// Connect, drain until silence, probe `V` (logging the firmware), set the camera to the
    /// configured grid (`J,1,15,3,15` on an e-puck1 by default), and stop the robot.
    pub async fn open(
        connector: impl Connector + 'static,
        model: RobotModel,
        protocol: Protocol,
        cfg: &LinkConfig,
    ) -> Result<Session, LinkError> {
        cfg.validate()?;
        if protocol == Protocol::Wifi && model != RobotModel::Epuck2 {
            return Err(LinkError::Config(format!(
                "protocol wifi needs robot epuck2, not {model:?}"
            )));
        }
        let camera = camera_plan(model, protocol, cfg)?;
        let mut s = Session {
            connector: Box::new(connector),
            model,
            protocol,
            cfg: cfg.clone(),
            stream: None,
            rbuf: BytesMut::with_capacity(64 * 1024),
            wbuf: BytesMut::with_capacity(256),
            sercom: SercomCodec::new(model),
            wifi: WifiCodec::new(),
            camera,
            started: Instant::now(),
            steps: StepUnwrapper::default(),
            last_cmd: WheelCommand::STOP,
            sent_leds: None,
            wifi_fresh: false,
            firmware: None,
            counters: LinkCounters::default(),
        };
        s.connect_once().await?;
        Ok(s)
    }

    /// The robot model.
    pub fn model(&self) -> RobotModel {
        self.model
    }

    /// The protocol.
    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// The firmware's `V` reply (both lines joined by " / "), once probed.
    pub fn firmware(&self) -> Option<&str> {
        self.firmware.as_deref()
    }

    /// Link statistics so far.
    pub fn counters(&self) -> LinkCounters {
        self.counters
    }

    /// Time since the session was opened (the clock of `image_captured_at`).
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// The camera setting the robot reports (serial), or the WiFi frame geometry.
    pub fn camera_geometry(&self) -> CameraGeometry {
        match self.protocol {
            Protocol::Sercom => self.sercom.camera(),
            Protocol::Wifi => self.camera.geometry,
        }
    }

    fn deadline(&self) -> Instant {
        Instant::now() + LinkConfig::ms(self.cfg.exchange_timeout_ms)
    }

    async fn connect_once(&mut self) -> Result<(), LinkError> {
        self.open_stream().await?;
        let r = self.handshake().await;
        if r.is_err() {
            self.stream = None;
        }
        r
    }

    /// Open the byte stream (no bytes sent yet).
    async fn open_stream(&mut self) -> Result<(), LinkError> {
        let target = self.connector.describe();
        let t = LinkConfig::ms(self.cfg.connect_timeout_ms);
        let stream = match tokio::time::timeout(t, self.connector.connect()).await {
            Ok(Ok(s)) => s,
            Ok(Err(source)) => return Err(LinkError::Connect { target, source }),
            Err(_) => {
                return Err(LinkError::Connect {
                    target,
                    source: std::io::Error::new(
                        std::io::ErrorKind::TimedOut,
                        format!("no connection within {t:?}"),
                    ),
                });
            }
        };
        self.stream = Some(stream);
        Ok(())
    }

    async fn handshake(&mut self) -> Result<(), LinkError> {
        self.rbuf.clear();
        self.wbuf.clear();
        match self.protocol {
            Protocol::Sercom => self.handshake_sercom().await,
            Protocol::Wifi => self.handshake_wifi().await,
        }
    }

    // ---------------------------------------------------------------- raw I/O

    fn stream(&mut self) -> Result<&mut BoxStream, LinkError> {
        self.stream.as_mut().ok_or(LinkError::Eof)
    }

    async fn flush_wbuf(&mut self) -> Result<(), LinkError> {
        let t = LinkConfig::ms(self.cfg.exchange_timeout_ms);
        let bytes = self.wbuf.split();
        let s = self.stream()?;
        match tokio::time::timeout(t, async {
            s.write_all(&bytes).await?;
            s.flush().await
        })
        .await
        {
            Ok(Ok(())) => {
                self.counters.bytes_out += bytes.len() as u64;
                Ok(())
            }
            Ok(Err(e)) => Err(LinkError::Io(e)),
            Err(_) => Err(LinkError::Timeout {
                what: "a write",
                after: t,
            }),
        }
    }

    /// Read more bytes into `rbuf` before `deadline`.
    async fn fill(&mut self, deadline: Instant, what: &'static str) -> Result<(), LinkError> {
        let after = LinkConfig::ms(self.cfg.exchange_timeout_ms);
        let Session { stream, rbuf, .. } = self;
        let s = stream.as_mut().ok_or(LinkError::Eof)?;
        match tokio::time::timeout_at(deadline, s.read_buf(rbuf)).await {
            Ok(Ok(0)) => Err(LinkError::Eof),
            Ok(Ok(n)) => {
                self.counters.bytes_in += n as u64;
                Ok(())
            }
            Ok(Err(e)) => Err(LinkError::Io(e)),
            Err(_) => Err(LinkError::Timeout { what, after }),
        }
    }

    /// Discard input until `silence` passes without a byte (or `drain_max_ms` is over).
    /// Returns the text drained, for the logs.
    async fn drain(&mut self) -> Result<String, LinkError> {
        let silence = LinkConfig::ms(self.cfg.drain_silence_ms);
        let end = Instant::now() + LinkConfig::ms(self.cfg.drain_max_ms);
        let mut text = Vec::new();
        loop {
            let room = 4096usize.saturating_sub(text.len());
            text.extend_from_slice(&self.rbuf[..self.rbuf.len().min(room)]);
            self.rbuf.clear();
            let until = (Instant::now() + silence).min(end);
            match self.fill(until, "a drain").await {
                Ok(()) => {}
                Err(LinkError::Timeout { .. }) => break,
                Err(e) => return Err(e),
            }
            if Instant::now() >= end {
                self.rbuf.clear();
                break;
            }
        }
        Ok(String::from_utf8_lossy(&text).into_owned())
    }

    async fn recv_sercom(
        &mut self,
        what: &'static str,
        deadline: Instant,
    ) -> Result<SercomReply, LinkError> {
        loop {
            if let Some(r) = self.sercom.decode(&mut self.rbuf)? {
                return Ok(r);
            }
            self.fill(deadline, what).await?;
        }
    }

    async fn recv_wifi(
        &mut self,
        what: &'static str,
        deadline: Instant,
    ) -> Result<WifiPacket, LinkError> {
        loop {
            if let Some(p) = self.wifi.decode(&mut self.rbuf)? {
                return Ok(p);
            }
            self.fill(deadline, what).await?;
        }
    }

    // ---------------------------------------------------------------- sercom

    async fn line(&mut self, text: &str, reply_lines: usize) -> Result<(), LinkError> {
        self.sercom.encode(
            SercomRequest::Line {
                text: text.into(),
                reply_lines,
            },
            &mut self.wbuf,
        )?;
        self.flush_wbuf().await
    }

    /// Read reply lines until one starts with `letter` (skipping stray lines such as a
    /// `z,Command not found` provoked by the resync bytes).
    async fn expect_line(
        &mut self,
        letter: char,
        deadline: Instant,
        what: &'static str,
    ) -> Result<String, LinkError> {
        for _ in 0..16 {
            match self.recv_sercom(what, deadline).await? {
                SercomReply::Lines(lines) => {
                    if let Some(l) = lines.into_iter().find(|l| l.starts_with(letter)) {
                        return Ok(l);
                    }
                }
                SercomReply::Binary(_) => {}
            }
            self.sercom.expect_lines(1);
        }
        Err(LinkError::Probe(format!(
            "no {letter:?} line in reply to {what}"
        )))
    }

    async fn handshake_sercom(&mut self) -> Result<(), LinkError> {
        // Stop first (§5.2 items 1, 3, 9): the zeros and `\r` end any half-sent command,
        // batch or line, and the stop follows in the same write, drained to the device
        // before anything that can take time (drain, probe, camera).
        self.write_stop_sercom().await?;
        let chatter = self.drain().await?;
        if !chatter
            .trim_matches(|c: char| c.is_whitespace() || c == '\0')
            .is_empty()
        {
            tracing::debug!("drained on connect: {chatter:?}");
        }
        // Probe the firmware.
        self.sercom.reset();
        self.line("V", 1).await?;
        let v = self
            .expect_line('v', self.deadline(), "the V probe")
            .await?;
        if let Some(found) = banner_model(&v)
            && found != self.model
        {
            let name = |m: RobotModel| match m {
                RobotModel::Epuck1 => ("epuck1", "e-puck1 (advanced sercom)"),
                RobotModel::Epuck2 => ("epuck2", "e-puck2 (asercom2)"),
            };
            let (want, found_name) = name(found);
            return Err(LinkError::WrongRobot(format!(
                "{}: the robot answers V with {v:?}, which is an {found_name}, but the daemon \
                 speaks the {} protocol: use --robot {want} (or robot = \"{want}\" in [daemon])",
                self.connector.describe(),
                name(self.model).1
            )));
        }
        // The second line ("HW version: ...") and anything else: drain until silence.
        let rest = self.drain().await?;
        let hw = rest.lines().map(str::trim).find(|l| !l.is_empty());
        let fw = match hw {
            Some(hw) => format!("{v} / {hw}"),
            None => v,
        };
        tracing::debug!(target = %self.connector.describe(), firmware = %fw, "robot answered");
        self.firmware = Some(fw);
        self.setup_camera().await
    }

    /// `J` with the planned geometry, then `I` to see what the firmware really took (it falls
    /// back to 40 × 40 silently, §1.5), up to `camera_attempts` times. A robot that answers
    /// the same wrong setting every time cannot deliver the grid: [`LinkError::WrongRobot`].
    /// Any other failure is [`LinkError::Camera`] (transient). Never runs on a setting the
    /// robot did not confirm, nor on one larger than the robot's image buffer.
    async fn setup_camera(&mut self) -> Result<(), LinkError> {
        let g = self.camera.geometry;
        let ask = format!("J,{},{},{},{}", g.mode, g.width, g.height, g.zoom);
        let mut answers: Vec<Option<CameraGeometry>> = Vec::new();
        let mut last = String::new();
        for attempt in 1..=self.cfg.camera_attempts {
            if attempt > 1 {
                // Whatever is left of a garbled exchange.
                self.drain().await?;
            }
            self.sercom.reset();
            let r: Result<Option<CameraGeometry>, LinkError> = async {
                self.line(&ask, 1).await?;
                self.expect_line('j', self.deadline(), "the J camera setting")
                    .await?;
                self.line("I", 1).await?;
                let i = self
                    .expect_line('i', self.deadline(), "the I camera query")
                    .await?;
                last = i.clone();
                Ok(parse_camera_reply(&i, self.model))
            }
            .await;
            match r {
                Ok(Some(actual)) if actual == g => {
                    self.sercom.set_camera(actual);
                    self.camera.image_fov = actual.fov_rad();
                    if attempt > 1 {
                        tracing::info!(attempt, "camera set-up confirmed");
                    }
                    return Ok(());
                }
                Ok(a) => {
                    tracing::warn!(attempt, asked = %ask, answer = %last, "the robot did not confirm the camera setting");
                    answers.push(a);
                }
                Err(e) if e.is_link_lost() => return Err(e),
                Err(e) => {
                    tracing::warn!(attempt, asked = %ask, error = %e, "camera set-up exchange failed");
                    last = e.to_string();
                    answers.push(None);
                }
            }
        }
        if let Some(Some(first)) = answers.first()
            && answers.iter().all(|a| *a == Some(*first))
        {
            return Err(LinkError::WrongRobot(format!(
                "{}: asked the camera for {ask} (colour {}x{}), the robot answers {first} \
                 every time ({} attempts): it cannot deliver the configured grid",
                self.connector.describe(),
                g.width,
                g.height,
                answers.len()
            )));
        }
        Err(LinkError::Camera(format!(
            "asked {ask}, no confirmation in {} attempts (last: {last})",
            self.cfg.camera_attempts
        )))
    }

    /// The serial stop from any parser state, in one write drained to the device:
    /// [`SercomRequest::Resync`] (zeros, one `\r`, the `D,0,0` line, and on an e-puck2 the
    /// `0xF7` stop batch; docs/protocols.md §1.2, §5.2 item 3). Whatever the robot's parser
    /// was doing, the first command this sequence starts is the stop; a command the parser
    /// had half received is completed with zero bytes first. The parser is idle afterwards.
    async fn write_stop_sercom(&mut self) -> Result<(), LinkError> {
        self.wbuf.clear();
        self.sercom.encode(SercomRequest::Resync, &mut self.wbuf)?;
        self.flush_wbuf().await?;
        self.last_cmd = WheelCommand::STOP;
        self.sent_leds = if self.model == RobotModel::Epuck2 {
            Some(0)
        } else {
            None
        };
        Ok(())
    }

    /// Copy an e-puck2 all-sensors packet (asercom2 or WiFi) into `frame`: the requested
    /// parts, and always the step counters' unwrapping (so a later request continues from the
    /// robot's latest count) and the extras.
    fn take_all_sensors(
        &mut self,
        frame: &mut SensorFrame,
        req: SensorRequest,
        s: &crate::proto::epuck2::AllSensors,
    ) {
        if req.proximity {
            frame.proximity = s.proximity;
        }
        if req.ambient {
            frame.ambient = Some(s.ambient);
        }
        let steps = self.steps.update(s.steps);
        if req.steps {
            frame.steps = Some(steps);
        }
        frame.epuck2 = Some(s.extras);
    }

    async fn sense_sercom(&mut self, req: SensorRequest) -> Result<SensorFrame, LinkError> {
        let mut cmds: [Option<BinCommand>; 4] = [None, None, None, None];
        match self.model {
            RobotModel::Epuck1 => {
                if req.proximity {
                    cmds[0] = Some(BinCommand::Proximity);
                }
                if req.ambient {
                    cmds[1] = Some(BinCommand::Ambient);
                }
                if req.steps {
                    cmds[2] = Some(BinCommand::Steps);
                }
            }
            RobotModel::Epuck2 => {
                if req.proximity || req.ambient || req.steps {
                    cmds[0] = Some(BinCommand::GetAllSensors);
                }
            }
        }
        if req.camera {
            cmds[3] = Some(BinCommand::Image);
        }
        let list: Vec<BinCommand> = cmds.into_iter().flatten().collect();
        let mut frame = SensorFrame::default();
        if list.is_empty() {
            return Ok(frame);
        }
        self.sercom.encode_commands(&list, true, &mut self.wbuf);
        let sent_at = self.started.elapsed();
        let deadline = self.deadline();
        self.flush_wbuf().await?;
        let reply = self.recv_sercom("a sensor request", deadline).await?;
        if !self.rbuf.is_empty() {
            // More than the exact reply: the stream is out of step.
            let byte = self.rbuf[0];
            return Err(LinkError::Garbage(crate::proto::ProtoError::Unexpected {
                byte,
                offset: self.sercom.offset(),
            }));
        }
        let SercomReply::Binary(blocks) = reply else {
            return Err(LinkError::Probe(
                "a text line instead of a binary reply".into(),
            ));
        };
        for b in blocks {
            match b {
                ReplyBlock::Proximity(p) => frame.proximity = p,
                ReplyBlock::Ambient(a) => frame.ambient = Some(a),
                ReplyBlock::Steps(s) => frame.steps = Some(self.steps.update(s)),
                ReplyBlock::AllSensors(s) => self.take_all_sensors(&mut frame, req, &s),
                ReplyBlock::Image(raw) => {
                    let img = raw.to_image();
                    let (w, h) = (self.cfg.camera_width, self.cfg.camera_height);
                    let img = if img.width == w && img.height == h {
                        img
                    } else {
                        camera::crop_subsample(
                            &img,
                            raw_fov(&raw, self.camera.image_fov, self.sercom.camera()),
                            self.cfg.camera_fov_rad,
                            w,
                            h,
                        )
                    };
                    frame.image = Some(img);
                    frame.image_captured_at = Some(sent_at);
                }
                ReplyBlock::Speed(_) | ReplyBlock::Raw { .. } => {}
            }
        }
        Ok(frame)
    }

    async fn actuate_sercom(&mut self, cmd: WheelCommand) -> Result<(), LinkError> {
        match self.model {
            RobotModel::Epuck1 => {
                let mut list = Vec::with_capacity(2);
                list.push(BinCommand::SetSpeed {
                    left: cmd.left,
                    right: cmd.right,
                });
                if self.sent_leds != Some(cmd.leds) {
                    let old = self.sent_leds;
                    if cmd.leds == 0 {
                        list.push(BinCommand::Led { led: 10, value: 0 });
                    } else {
                        for i in 0..8u8 {
                            let on = cmd.leds & (1 << i) != 0;
                            if old.is_none_or(|o| (o & (1 << i) != 0) != on) {
                                list.push(BinCommand::Led {
                                    led: i,
                                    value: u8::from(on),
                                });
                            }
                        }
                    }
                }
                self.sercom.encode_commands(&list, false, &mut self.wbuf);
            }
            RobotModel::Epuck2 => {
                let a = Actuators::from_command(cmd, self.model);
                self.sercom.encode_commands(
                    &[BinCommand::SetAllActuators(a)],
                    false,
                    &mut self.wbuf,
                );
            }
        }
        self.flush_wbuf().await?;
        self.sent_leds = Some(cmd.leds);
        Ok(())
    }

    // ---------------------------------------------------------------- wifi

    fn wifi_command(&self, request: u8) -> WifiCommand {
        WifiCommand {
            request,
            actuators: Actuators::from_command(self.last_cmd, self.model),
        }
    }

    async fn send_wifi(&mut self, c: WifiCommand) -> Result<(), LinkError> {
        self.wifi.encode(c, &mut self.wbuf)?;
        self.flush_wbuf().await
    }

    /// Stop and make sure the robot took it (§5.2 item 9): zero speeds with the sensor request
    /// set, read until a sensor packet streamed after the stop (so the robot has applied it),
    /// then zero speeds with request 0 and read until the robot's `0x03`.
    async fn stop_wifi(&mut self) -> Result<(), LinkError> {
        self.last_cmd = WheelCommand::STOP;
        let deadline = self.deadline();
        self.send_wifi(WifiCommand {
            request: wifi::REQUEST_SENSORS,
            ..WifiCommand::STOP
        })
        .await?;
        loop {
            match self.recv_wifi("the stop command", deadline).await? {
                WifiPacket::Empty => self.wifi_fresh = true,
                WifiPacket::Sensors(_) if self.wifi_fresh => break,
                _ => {}
            }
        }
        self.send_wifi(WifiCommand::STOP).await?;
        loop {
            if let WifiPacket::Empty = self.recv_wifi("the stop command", deadline).await? {
                self.wifi_fresh = true;
                return Ok(());
            }
        }
    }

    async fn handshake_wifi(&mut self) -> Result<(), LinkError> {
        self.wifi = WifiCodec::new();
        // A new connection carries nothing stale: the robot sends nothing before the first
        // command.
        self.wifi_fresh = true;
        self.stop_wifi().await?;
        let fw = "e-puck2 WiFi (TCP)".to_string();
        tracing::debug!(target = %self.connector.describe(), firmware = %fw, "robot answered");
        self.firmware = Some(fw);
        Ok(())
    }

    async fn sense_wifi(&mut self, req: SensorRequest) -> Result<SensorFrame, LinkError> {
        let want_sensors = req.proximity || req.ambient || req.steps;
        let mut request = 0u8;
        if want_sensors {
            request |= wifi::REQUEST_SENSORS;
        }
        if req.camera {
            request |= wifi::REQUEST_IMAGE;
        }
        let mut frame = SensorFrame::default();
        if request == 0 {
            return Ok(frame);
        }
        self.send_wifi(self.wifi_command(request)).await?;
        let deadline = self.deadline();
        let (mut image, mut sensors) = (None, None);
        while (req.camera && image.is_none()) || (want_sensors && sensors.is_none()) {
            match self.recv_wifi("a sensor request", deadline).await? {
                WifiPacket::Empty => self.wifi_fresh = true,
                // Anything before the first 0x03 was streamed for an older request.
                _ if !self.wifi_fresh => {}
                WifiPacket::Image(px) => {
                    image = Some((px, self.started.elapsed()));
                }
                WifiPacket::Sensors(s) => sensors = Some(s),
            }
        }
        // Back to request 0 so that the robot streams only 1-byte empties until next time.
        self.send_wifi(self.wifi_command(0)).await?;
        self.wifi_fresh = false;
        if let Some(s) = sensors {
            self.take_all_sensors(&mut frame, req, &s);
        }
        if let Some((px, at)) = image {
            let full = camera::decode_pixels(
                camera::MODE_RGB565,
                wifi::IMAGE_WIDTH,
                wifi::IMAGE_HEIGHT,
                &px,
            );
            frame.image = Some(camera::crop_subsample(
                &full,
                SENSOR_FOV_RAD,
                self.cfg.camera_fov_rad,
                self.cfg.camera_width,
                self.cfg.camera_height,
            ));
            frame.image_captured_at = Some(at);
        }
        Ok(frame)
    }

    // ---------------------------------------------------------------- public cycle API

    /// One round trip: read what `req` asks for. On a link fault the session recovers
    /// (resync, or reconnect when the stream is gone) before returning the error, so the
    /// next call normally succeeds.
    pub async fn sense(&mut self, req: SensorRequest) -> Result<SensorFrame, LinkError> {
        let r = match self.protocol {
            Protocol::Sercom => self.sense_sercom(req).await,
            Protocol::Wifi => self.sense_wifi(req).await,
        };
        match r {
            Ok(f) => {
                self.counters.exchanges += 1;
                Ok(f)
            }
            Err(e) => Err(self.recover(e).await),
        }
    }

    /// Send one wheel command, clamped to the model's limit, applied at once (the control
    /// cycle of [`crate::controller`]: serial writes it without the 0x00; the next sense completes the batch).
    pub async fn actuate(&mut self, cmd: WheelCommand) -> Result<(), LinkError> {
        let cmd = cmd.clamped(self.model);
        let r = match self.protocol {
            Protocol::Sercom => self.actuate_sercom(cmd).await,
            Protocol::Wifi => {
                self.last_cmd = cmd;
                self.send_wifi(self.wifi_command(0)).await
            }
        };
        match r {
            Ok(()) => {
                self.last_cmd = cmd;
                Ok(())
            }
            Err(e) => Err(self.recover(e).await),
        }
    }

    /// Count the fault, then resync (zeros, drain, re-probe, stop) or reconnect. Returns the
    /// error to hand to the caller: the original one, or `GaveUp` when recovery failed.
    async fn recover(&mut self, e: LinkError) -> LinkError {
        match &e {
            LinkError::Timeout { .. } => self.counters.timeouts += 1,
            LinkError::Garbage(_) | LinkError::Probe(_) => self.counters.garbage += 1,
            _ => {}
        }
        if !e.is_transient() {
            return e;
        }
        tracing::debug!(target = %self.connector.describe(), error = %e, "link fault, recovering");
        let try_resync =
            self.protocol == Protocol::Sercom && !e.is_link_lost() && self.stream.is_some();
        if try_resync {
            match self.resync().await {
                Ok(()) => return e,
                Err(r) if !r.is_transient() => return r,
                Err(r) => tracing::warn!(error = %r, "resync failed, reconnecting"),
            }
        }
        match self.reconnect().await {
            Ok(()) => e,
            Err(r) => r,
        }
    }

    /// Resynchronise the serial stream: zeros and `\r`, drain, re-probe `V`, camera, stop.
    /// (WiFi has no resync marker: this reconnects.)
    pub async fn resync(&mut self) -> Result<(), LinkError> {
        if self.protocol == Protocol::Wifi {
            return self.reconnect().await;
        }
        self.counters.resyncs += 1;
        self.handshake().await
    }

    /// Drop the stream (after a best-effort stop) and connect again with exponential
    /// backoff; every successful connect starts with drain, probe and a stop.
    pub async fn reconnect(&mut self) -> Result<(), LinkError> {
        if self.stream.is_some() {
            let _ = tokio::time::timeout(Duration::from_millis(100), self.write_stop_raw()).await;
            self.stream = None;
        }
        let target = self.connector.describe();
        let mut delay = LinkConfig::ms(self.cfg.reconnect_initial_ms);
        let max = LinkConfig::ms(self.cfg.reconnect_max_ms);
        let mut attempts = 0u32;
        loop {
            attempts += 1;
            tokio::time::sleep(delay).await;
            match self.connect_once().await {
                Ok(()) => {
                    self.counters.reconnects += 1;
                    tracing::debug!(%target, attempts, "reconnected");
                    return Ok(());
                }
                Err(e) if !e.is_transient() => return Err(e),
                Err(e) => {
                    tracing::warn!(%target, attempts, error = %e, "reconnect failed");
                    if self.cfg.reconnect_attempts != 0 && attempts >= self.cfg.reconnect_attempts {
                        return Err(LinkError::GaveUp {
                            target,
                            attempts,
                            last: e.to_string(),
                        });
                    }
                }
            }
            delay = (delay * 2).min(max);
        }
    }

    /// The stop bytes alone (no waiting for a reply).
    async fn write_stop_raw(&mut self) -> Result<(), LinkError> {
        match self.protocol {
            Protocol::Sercom => self.write_stop_sercom().await,
            Protocol::Wifi => {
                self.wbuf.clear();
                self.last_cmd = WheelCommand::STOP;
                self.send_wifi(WifiCommand::STOP).await
            }
        }
    }

    /// The final stop, on the open stream or (when the link is down) on one fresh
    /// connection: serial — resync zeros and the stop, drained to the device; WiFi —
    /// zero-speed command, then read until the robot's `0x03` (§5.2 item 9).
    async fn final_stop(&mut self) -> Result<(), LinkError> {
        if self.stream.is_none() {
            self.open_stream().await?;
            self.wifi = WifiCodec::new();
            self.wifi_fresh = true;
        }
        self.sercom.reset();
        let r = match self.protocol {
            Protocol::Sercom => self.write_stop_sercom().await,
            Protocol::Wifi => self.stop_wifi().await,
        };
        match r {
            Err(e) if e.is_link_lost() => {
                // The stream died under us: one fresh connection, just to stop.
                self.stream = None;
                self.open_stream().await?;
                self.wifi = WifiCodec::new();
                self.wifi_fresh = true;
                match self.protocol {
                    Protocol::Sercom => self.write_stop_sercom().await,
                    Protocol::Wifi => self.stop_wifi().await,
                }
            }
            r => r,
        }
    }

    /// Stop the robot, then close the stream. Returns once the stop is on the wire (written
    /// and drained; on WiFi acknowledged) or `stop_timeout_ms` has passed, whichever comes
    /// first, and logs which. Safe to call in any state, also after a request was cut in
    /// half or while the link is down (one connect is tried, within the same bound).
    pub async fn close(mut self) -> Result<(), LinkError> {
        let budget = LinkConfig::ms(self.cfg.stop_timeout_ms);
        let target = self.connector.describe();
        let t0 = Instant::now();
        let r = match tokio::time::timeout(budget, self.final_stop()).await {
            Ok(Ok(())) => {
                tracing::info!(%target, after = ?t0.elapsed(), "final stop on the wire");
                Ok(())
            }
            Ok(Err(e)) => {
                tracing::error!(%target, error = %e, "final stop NOT sent");
                Err(e)
            }
            Err(_) => {
                tracing::error!(%target, "final stop NOT confirmed on the wire within {budget:?}");
                Err(LinkError::Timeout {
                    what: "the final stop",
                    after: budget,
                })
            }
        };
        if let Some(mut s) = self.stream.take() {
            let _ = tokio::time::timeout(Duration::from_millis(100), s.shutdown()).await;
        }
        r
    }
}

/// The robot generation a `V` banner names: `v,Version 1.x …` is the e-puck1 advanced
/// sercom, `v,Version 2.x …` the e-puck2 asercom2 (§1.3, §2.1). `None` when the banner does
/// not say.
pub fn banner_model(v: &str) -> Option<RobotModel> {
    let rest = &v[v.find("Version")? + "Version".len()..];
    let major: u32 = rest
        .trim_start()
        .split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()?;
    match major {
        1 => Some(RobotModel::Epuck1),
        2 => Some(RobotModel::Epuck2),
        _ => None,
    }
}

/// The camera setting of an `I` reply (`i,mode,width,height,zoom[,size]`), when all four
/// fields parse and the image fits the robot's image buffer (3,456 B e-puck1, 4,136 B
/// e-puck2); `None` for a garbled or impossible answer.
pub fn parse_camera_reply(line: &str, model: RobotModel) -> Option<CameraGeometry> {
    let mut f = line.trim().split(',');
    if f.next()? != "i" {
        return None;
    }
    let mut num = || f.next()?.trim().parse::<u16>().ok();
    let (mode, width, height, zoom) = (num()?, num()?, num()?, num()?);
    let g = CameraGeometry {
        mode: u8::try_from(mode).ok()?,
        width,
        height,
        zoom,
    };
    let limit = match model {
        RobotModel::Epuck1 => EPUCK1_IMAGE_BUFFER,
        RobotModel::Epuck2 => EPUCK2_IMAGE_BUFFER,
    };
    (g.width > 0 && g.height > 0 && g.pixel_bytes() <= limit).then_some(g)
}

/// Field of view of a received serial image: the planned one, or the fallback's own.
fn raw_fov(raw: &crate::proto::sercom::RawImage, planned: f32, configured: CameraGeometry) -> f32 {
    if raw.width == configured.width && raw.height == configured.height {
        planned
    } else {
        CameraGeometry::DEFAULT.fov_rad()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwraps_steps() {
        let mut u = StepUnwrapper::default();
        assert_eq!(u.update([32000, -32000]), [32000, -32000]);
        assert_eq!(u.update([-32000, 32000]), [33536, -33536]);
        assert_eq!(u.update([-31000, 31000]), [34536, -34536]);
    }

    #[test]
    fn banners_name_the_robot() {
        use crate::virtual_robot::firmware::{EPUCK1_VERSION, EPUCK2_VERSION};
        assert_eq!(banner_model(EPUCK1_VERSION), Some(RobotModel::Epuck1));
        assert_eq!(banner_model(EPUCK2_VERSION), Some(RobotModel::Epuck2));
        assert_eq!(
            banner_model("v,Version 1.1.3 September 2006"),
            Some(RobotModel::Epuck1)
        );
        assert_eq!(banner_model("v,something else"), None);
        assert_eq!(banner_model("v,Version x"), None);
    }

    #[test]
    fn camera_replies_are_bounded_by_the_image_buffer() {
        let ok = parse_camera_reply("i,1,15,3,15,90", RobotModel::Epuck1).unwrap();
        assert_eq!((ok.mode, ok.width, ok.height, ok.zoom), (1, 15, 3, 15));
        // 40 × 40 × 2 = 3,200 B fits the e-puck1's 3,456 B; 64 × 64 × 2 does not.
        assert!(parse_camera_reply("i,1,40,40,8", RobotModel::Epuck1).is_some());
        assert!(parse_camera_reply("i,1,64,64,8", RobotModel::Epuck1).is_none());
        assert!(parse_camera_reply("i,1,65535,65535,1", RobotModel::Epuck2).is_none());
        // Garbled fields are not shifted into place.
        assert!(parse_camera_reply("i,1,1\u{ca},3,15", RobotModel::Epuck1).is_none());
        assert!(parse_camera_reply("i,1,15,3", RobotModel::Epuck1).is_none());
        assert!(parse_camera_reply("j", RobotModel::Epuck1).is_none());
        assert!(parse_camera_reply("i,1,0,3,15", RobotModel::Epuck1).is_none());
    }

    #[test]
    fn camera_plans() {
        let cfg = LinkConfig::default();
        let p = camera_plan(RobotModel::Epuck1, Protocol::Sercom, &cfg).unwrap();
        assert_eq!(
            p.geometry,
            CameraGeometry {
                mode: 1,
                width: 15,
                height: 3,
                zoom: 15
            }
        );
        let p = camera_plan(RobotModel::Epuck2, Protocol::Sercom, &cfg).unwrap();
        assert_eq!((p.geometry.width, p.geometry.zoom), (56, 4));
        let big = LinkConfig {
            camera_width: 60,
            camera_height: 40,
            ..LinkConfig::default()
        };
        let e = camera_plan(RobotModel::Epuck1, Protocol::Sercom, &big).unwrap_err();
        assert!(e.to_string().contains("60x40"), "{e}");
    }
}
