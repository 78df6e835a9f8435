//! MCAP recording and the Foxglove live view: one [`foxglove::Context`] with an MCAP file
//! sink (`--record FILE.mcap`) and/or a Foxglove WebSocket server (`--foxglove ADDR`), so the
//! file and the live view carry exactly the same channels.
//!
//! Channels (see `docs/live-view.md` for every field):
//!
//! | topic | schema | when |
//! |---|---|---|
//! | `/session` | `epuckd.Session` (JSON) | start, then with every `/sim/world` |
//! | `/epuck/ir` | `epuckd.Ir` (JSON) | every cycle |
//! | `/epuck/camera` | `foxglove.RawImage` (rgb8, 15 × 3 on the e-puck) | cycles that read the camera |
//! | `/ais/cycle` | `epuckd.AisCycle` (JSON) | every cycle |
//! | `/ais/matrices` | `epuckd.Matrices` (JSON) | every cycle (AIS systems) |
//! | `/ais/p_image`, `/ais/c_image` | `foxglove.RawImage` heat-maps (1 px per cell) | every cycle (AIS systems) |
//! | `/robot/wheels` | `epuckd.Wheels` (JSON) | every cycle |
//! | `/link/timing` | `epuckd.LinkTiming` (JSON) | every cycle |
//! | `/run/start`, `/run/end` | `epuckd.RunStart`, `epuckd.RunEnd` (JSON) | per run |
//! | `/tf` | `foxglove.FrameTransform` (`world` → `robot`) | every cycle (sim) |
//! | `/sim/bodies` | `foxglove.SceneUpdate` (robot, wanderers) | every cycle (sim) |
//! | `/sim/trail` | `foxglove.SceneUpdate` (the run's path) | every [`WORLD_EVERY`] cycles (sim) |
//! | `/sim/world` | `foxglove.SceneUpdate` (walls, obstacles, target) | run start, then every [`WORLD_EVERY`] cycles (sim) |
//!
//! The WebSocket server advertises no capability: clients can subscribe, nothing else (no
//! client publishing, no services, no parameters), and nothing flows from an observer back
//! into the loop. The protocol has no authentication, so [`ObserveOptions::foxglove`] should
//! be a loopback address; any other address is logged as a warning.

use std::fs::File;
use std::io::BufWriter;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ::foxglove::messages::{FrameTransform, RawImage, SceneUpdate, Timestamp};
use ::foxglove::websocket::{ChannelView, Client, ServerListener};
use ::foxglove::{
    Channel, Context, McapWriteOptions, McapWriterHandle, PartialMetadata, RawChannel, Schema,
    WebSocketServerHandle,
};
use epuck_sim::sim::Static;
use serde::Serialize;
use serde_json::json;
use std::sync::Mutex;

use super::scene::{self, ArenaPose};
use super::session::SessionClock;
use crate::record::{Closing, RunEnd, RunStart, Sink, SinkError};
use crate::record::{CycleRecord, Matrices};
use crate::runs::RunSummary;

/// How often (in cycles) the world, the trail and the session header are re-sent, so a
/// Foxglove client that connects mid-run sees them within about 5 s (26 × 192 ms), and doors
/// that open or close are redrawn.
pub const WORLD_EVERY: u64 = 26;
/// At most this many trail points per run; beyond it every other point is dropped.
const TRAIL_MAX: usize = 4096;

/// What to observe and where to.
#[derive(Debug, Clone, Default)]
pub struct ObserveOptions {
    /// Record to this MCAP file (written as `FILE.part`, renamed when closed).
    pub record: Option<PathBuf>,
    /// Serve the Foxglove WebSocket protocol here (port 0: any free port).
    pub foxglove: Option<SocketAddr>,
    /// The session header (robot, firmware, system, digests, start time), sent on `/session`
    /// and stored as MCAP metadata `epuckd.session`.
    pub session: serde_json::Value,
    /// The controller has P and C matrices (the AIS systems).
    pub matrices: bool,
    /// On the simulator: the world's name (the pose and scene channels exist).
    pub sim_world: Option<String>,
}

impl ObserveOptions {
    /// True when anything is to be observed.
    pub fn is_on(&self) -> bool {
        self.record.is_some() || self.foxglove.is_some()
    }
}

/// Why observing could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum ObserveError {
    /// The recording could not be created or finished.
    #[error("record {path}: {message}")]
    Record {
        /// The MCAP file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The live-view server could not start.
    #[error("foxglove {addr}: {message}")]
    Serve {
        /// The address asked for.
        addr: SocketAddr,
        /// What went wrong.
        message: String,
    },
}

struct Recording {
    handle: McapWriterHandle<BufWriter<File>>,
    path: PathBuf,
    part: PathBuf,
}

struct SimChannels {
    tf: Channel<FrameTransform>,
    bodies: Channel<SceneUpdate>,
    trail: Channel<SceneUpdate>,
    world: Channel<SceneUpdate>,
}

struct Channels {
    session: Arc<RawChannel>,
    ir: Arc<RawChannel>,
    camera: Channel<RawImage>,
    ais: Arc<RawChannel>,
    matrices: Option<(Arc<RawChannel>, Channel<RawImage>, Channel<RawImage>)>,
    wheels: Arc<RawChannel>,
    timing: Arc<RawChannel>,
    run_start: Arc<RawChannel>,
    run_end: Arc<RawChannel>,
    sim: Option<SimChannels>,
}

/// The observers of a session: MCAP recording and/or the live view.
pub struct Observer {
    ctx: Arc<Context>,
    clock: SessionClock,
    recording: Option<Recording>,
    server: Option<WebSocketServerHandle>,
    ch: Channels,
    session: Vec<u8>,
    world_label: String,
    statics: Vec<Static>,
    trail: Vec<[f64; 2]>,
    buf: Vec<u8>,
    latest_run_start: Arc<LatestRunStart>,
}

/// The current run's `/run/start` message, for live-view clients that subscribe after it was
/// sent: the server hands it to the new subscriber alone, so the recording keeps one
/// `/run/start` per run.
#[derive(Default)]
struct LatestRunStart {
    slot: Mutex<Option<SentMessage>>,
}

/// A message as it was logged: its channel, bytes and log time (ns).
type SentMessage = (Arc<RawChannel>, Vec<u8>, u64);

impl ServerListener for LatestRunStart {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        if channel.topic() != "/run/start" {
            return;
        }
        let Ok(slot) = self.slot.lock() else {
            return;
        };
        if let Some((ch, msg, ns)) = slot.as_ref() {
            ch.log_with_meta_to_sink(msg, meta(*ns), client.sink_id());
        }
    }
}

impl std::fmt::Debug for Observer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Observer")
            .field("record", &self.recording.as_ref().map(|r| &r.path))
            .field("port", &self.server.as_ref().map(|s| s.port()))
            .finish_non_exhaustive()
    }
}

fn json_schema(name: &str, schema: serde_json::Value) -> Schema {
    Schema::new(
        name,
        "jsonschema",
        serde_json::to_vec(&schema).unwrap_or_default(),
    )
}

fn raw(ctx: &Arc<Context>, topic: &str, name: &str, schema: serde_json::Value) -> Arc<RawChannel> {
    ctx.channel_builder(topic)
        .message_encoding("json")
        .schema(json_schema(name, schema))
        .build_raw()
        // Topics are unique constants; the builder only fails on a duplicate topic.
        .unwrap_or_else(|_| unreachable!("duplicate topic {topic}"))
}

fn num() -> serde_json::Value {
    json!({"type": "number"})
}
fn opt_num() -> serde_json::Value {
    json!({"type": ["number", "null"]})
}
fn int() -> serde_json::Value {
    json!({"type": "integer"})
}
fn opt_int() -> serde_json::Value {
    json!({"type": ["integer", "null"]})
}
fn ints(n: usize) -> serde_json::Value {
    json!({"type": "array", "items": {"type": "integer"}, "minItems": n, "maxItems": n})
}
fn object(props: serde_json::Value) -> serde_json::Value {
    json!({"type": "object", "properties": props})
}
fn matrix() -> serde_json::Value {
    json!({"type": "array", "items": {"type": "array", "items": {"type": "number"}}})
}

impl Channels {
    fn new(ctx: &Arc<Context>, opts: &ObserveOptions) -> Channels {
        let matrices = opts.matrices.then(|| {
            (
                raw(
                    ctx,
                    "/ais/matrices",
                    "epuckd.Matrices",
                    object(json!({
                        "run": int(), "cycle": int(), "sets": int(), "antigens": int(),
                        "p": matrix(), "c": matrix(),
                    })),
                ),
                ctx.channel_builder("/ais/p_image").build::<RawImage>(),
                ctx.channel_builder("/ais/c_image").build::<RawImage>(),
            )
        });
        let sim = opts.sim_world.as_ref().map(|_| SimChannels {
            tf: ctx.channel_builder("/tf").build(),
            bodies: ctx.channel_builder("/sim/bodies").build(),
            trail: ctx.channel_builder("/sim/trail").build(),
            world: ctx.channel_builder("/sim/world").build(),
        });
        Channels {
            session: raw(
                ctx,
                "/session",
                "epuckd.Session",
                json!({"type": "object", "description": "the telemetry session header"}),
            ),
            ir: raw(
                ctx,
                "/epuck/ir",
                "epuckd.Ir",
                object(json!({
                    "run": int(), "cycle": int(), "proximity": ints(8),
                    "ambient": {"type": ["array", "null"], "items": {"type": "integer"}},
                    "max_proximity": int(),
                })),
            ),
            camera: ctx.channel_builder("/epuck/camera").build(),
            ais: raw(
                ctx,
                "/ais/cycle",
                "epuckd.AisCycle",
                object(json!({
                    "run": int(), "cycle": int(), "t": num(), "antigen": opt_int(),
                    "alpha": opt_int(), "beta": opt_int(), "difference": {"type": "boolean"},
                    "score": opt_num(), "p": {"type": "array", "items": {"type": "number"}},
                    "concentration": {"type": "array", "items": {"type": "number"}},
                    "collisions": int(), "camera": {"type": "boolean"},
                })),
            ),
            matrices,
            wheels: raw(
                ctx,
                "/robot/wheels",
                "epuckd.Wheels",
                object(json!({"run": int(), "cycle": int(), "left": int(), "right": int()})),
            ),
            timing: raw(
                ctx,
                "/link/timing",
                "epuckd.LinkTiming",
                object(json!({
                    "run": int(), "cycle": int(), "sense_ms": num(), "camera_ms": opt_num(),
                    "actuate_ms": num(), "latency_ms": num(), "late_ms": num(),
                })),
            ),
            run_start: raw(
                ctx,
                "/run/start",
                "epuckd.RunStart",
                object(json!({"run": int(), "time": {"type": "string"}})),
            ),
            run_end: raw(
                ctx,
                "/run/end",
                "epuckd.RunEnd",
                json!({"type": "object", "description": "the run summary (telemetry kind \"run\")"}),
            ),
            sim,
        }
    }
}

#[derive(Serialize)]
struct IrMsg<'a> {
    run: u32,
    cycle: u64,
    proximity: &'a [u16; 8],
    ambient: Option<&'a [u16; 8]>,
    max_proximity: u16,
}

#[derive(Serialize)]
struct AisMsg<'a> {
    run: u32,
    cycle: u64,
    t: f64,
    antigen: Option<u8>,
    alpha: Option<u8>,
    beta: Option<u8>,
    difference: bool,
    score: Option<f64>,
    p: &'a [f64],
    concentration: &'a [f64],
    collisions: u32,
    camera: bool,
}

#[derive(Serialize)]
struct MatricesMsg {
    run: u32,
    cycle: u64,
    sets: usize,
    antigens: usize,
    p: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
}

fn stamp(ns: u64) -> Option<Timestamp> {
    Some(Timestamp::new(
        u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
        (ns % 1_000_000_000) as u32,
    ))
}

/// A matrix as an rgb8 heat-map, one pixel per cell (rows = sets, columns = antigens),
/// normalised to its own minimum and maximum (a colour ramp from dark blue to yellow).
pub fn heat_map(m: &Matrices, values: &[f64], ns: u64, frame: &str) -> RawImage {
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut data = Vec::with_capacity(values.len() * 3);
    for &v in values {
        let x = if v.is_finite() {
            ((v - lo) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        data.extend_from_slice(&epuck_plot::ramp(x));
    }
    RawImage {
        timestamp: stamp(ns),
        frame_id: frame.to_owned(),
        width: m.antigens as u32,
        height: m.sets as u32,
        encoding: "rgb8".to_owned(),
        step: (m.antigens * 3) as u32,
        data: data.into(),
    }
}

impl Observer {
    /// Open the recording and/or start the server (on the current tokio runtime); `None`
    /// when `opts` asks for neither.
    pub async fn start(opts: ObserveOptions) -> Result<Option<Observer>, ObserveError> {
        if !opts.is_on() {
            return Ok(None);
        }
        let ctx = Context::new();
        let latest_run_start = Arc::new(LatestRunStart::default());
        let recording = match &opts.record {
            Some(path) => Some(open_recording(&ctx, path, &opts.session)?),
            None => None,
        };
        let server = match opts.foxglove {
            Some(addr) => {
                if !addr.ip().is_loopback() {
                    tracing::warn!(
                        "foxglove live view on {addr}: not a loopback address, and the protocol has no authentication — anyone who can reach it sees the robot's data (clients cannot send anything)"
                    );
                }
                let handle = ctx
                    .websocket_server()
                    .name("epuckd")
                    .listener(latest_run_start.clone())
                    .bind(addr.ip().to_string(), addr.port())
                    .start()
                    .await
                    .map_err(|e| ObserveError::Serve {
                        addr,
                        message: e.to_string(),
                    })?;
                tracing::info!(
                    "foxglove live view on ws://{}:{} (subscribe only)",
                    addr.ip(),
                    handle.port()
                );
                Some(handle)
            }
            None => None,
        };
        let ch = Channels::new(&ctx, &opts);
        let obs = Observer {
            ctx,
            clock: SessionClock::start(),
            recording,
            server,
            ch,
            session: serde_json::to_vec(&opts.session).unwrap_or_default(),
            world_label: opts.sim_world.clone().unwrap_or_default(),
            statics: Vec::new(),
            trail: Vec::new(),
            buf: Vec::with_capacity(2048),
            latest_run_start,
        };
        let now = obs.clock.now_ns();
        obs.ch.session.log_with_meta(&obs.session, meta(now));
        Ok(Some(obs))
    }

    /// The session clock (stamps of every message).
    pub fn clock(&self) -> &SessionClock {
        &self.clock
    }

    /// The live view's port, when serving.
    pub fn port(&self) -> Option<u16> {
        self.server.as_ref().map(WebSocketServerHandle::port)
    }

    /// Whether P and C matrices are wanted each cycle.
    pub fn wants_matrices(&self) -> bool {
        self.ch.matrices.is_some()
    }

    /// A run starts; `statics` is the simulator's world for it.
    pub fn run_start(&mut self, run: u32, statics: Option<Vec<Static>>) {
        let ns = self.clock.now_ns();
        send_json(
            &mut self.buf,
            &self.ch.run_start,
            &json!({"run": run, "time": super::session::rfc3339(ns)}),
            ns,
        );
        if let Ok(mut slot) = self.latest_run_start.slot.lock() {
            *slot = Some((self.ch.run_start.clone(), self.buf.clone(), ns));
        }
        self.trail.clear();
        if let Some(s) = statics {
            self.statics = s;
            self.send_world(ns);
        }
    }

    fn send_world(&mut self, ns: u64) {
        if let Some(sim) = &self.ch.sim {
            sim.world
                .log_with_time(&scene::world(&self.statics, &self.world_label, ns), ns);
        }
    }

    /// A run ended.
    pub fn run_end(&mut self, summary: &RunSummary) {
        let ns = self.clock.now_ns();
        send_json(&mut self.buf, &self.ch.run_end, summary, ns);
    }

    /// Doors opened or closed: the next world message carries the new shapes.
    pub fn update_statics(&mut self, statics: Vec<Static>) {
        self.statics = statics;
    }

    /// One control cycle on every channel.
    pub fn cycle(&mut self, rec: &CycleRecord<'_>) {
        let ns = rec.stamp_ns;
        let (run, cycle) = (rec.run, rec.cycle);
        let f = rec.frame;
        let s = rec.step;
        let ir = IrMsg {
            run,
            cycle,
            proximity: &f.proximity,
            ambient: f.ambient.as_ref(),
            max_proximity: f.proximity.iter().copied().max().unwrap_or(0),
        };
        send_json(&mut self.buf, &self.ch.ir, &ir, ns);
        if let Some(img) = &f.image {
            let mut data = Vec::with_capacity(img.rgb.len() * 3);
            for p in &img.rgb {
                data.extend_from_slice(p);
            }
            self.ch.camera.log_with_time(
                &RawImage {
                    timestamp: stamp(ns),
                    frame_id: scene::ROBOT_FRAME.to_owned(),
                    width: u32::from(img.width),
                    height: u32::from(img.height),
                    encoding: "rgb8".to_owned(),
                    step: u32::from(img.width) * 3,
                    data: data.into(),
                },
                ns,
            );
        }
        let ais = AisMsg {
            run,
            cycle,
            t: rec.run_time.as_secs_f64(),
            antigen: s.antigen,
            alpha: s.alpha,
            beta: s.beta,
            difference: s.idiotypic_difference(),
            score: s.score,
            p: &s.p,
            concentration: &s.concentration,
            collisions: rec.collisions,
            camera: f.image.is_some(),
        };
        send_json(&mut self.buf, &self.ch.ais, &ais, ns);
        if let (Some((mch, pimg, cimg)), Some(m)) = (&self.ch.matrices, rec.matrices) {
            let msg = MatricesMsg {
                run,
                cycle,
                sets: m.sets,
                antigens: m.antigens,
                p: m.rows(&m.p),
                c: m.rows(&m.c),
            };
            send_json(&mut self.buf, mch, &msg, ns);
            pimg.log_with_time(&heat_map(m, &m.p, ns, "p"), ns);
            cimg.log_with_time(&heat_map(m, &m.c, ns, "c"), ns);
        }
        send_json(
            &mut self.buf,
            &self.ch.wheels,
            &json!({"run": run, "cycle": cycle, "left": s.command.left, "right": s.command.right}),
            ns,
        );
        let t = rec.timings;
        send_json(
            &mut self.buf,
            &self.ch.timing,
            &json!({
                "run": run, "cycle": cycle, "sense_ms": t.sense_ms, "camera_ms": t.camera_ms,
                "actuate_ms": t.actuate_ms, "latency_ms": t.latency_ms, "late_ms": t.late_ms,
            }),
            ns,
        );
        if let Some(p) = rec.pose {
            self.sim_cycle(p, cycle, ns);
        }
        if cycle > 0 && cycle.is_multiple_of(WORLD_EVERY) {
            let session = std::mem::take(&mut self.session);
            self.ch.session.log_with_meta(&session, meta(ns));
            self.session = session;
        }
    }

    fn sim_cycle(&mut self, p: &ArenaPose, cycle: u64, ns: u64) {
        let Some(sim) = &self.ch.sim else {
            return;
        };
        sim.tf.log_with_time(&scene::robot_transform(p, ns), ns);
        sim.bodies.log_with_time(&scene::bodies(p, ns), ns);
        let here = [p.robot.x, p.robot.y];
        let moved = self
            .trail
            .last()
            .is_none_or(|l| (l[0] - here[0]).hypot(l[1] - here[1]) >= 0.005);
        if moved {
            if self.trail.len() >= TRAIL_MAX {
                let mut i = 0;
                self.trail.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
            }
            self.trail.push(here);
        }
        if cycle.is_multiple_of(WORLD_EVERY) {
            sim.trail.log_with_time(&scene::trail(&self.trail, ns), ns);
            if cycle > 0 {
                self.send_world(ns);
            }
        }
    }

    /// Finish the recording (index and summary written, `FILE.part` renamed to `FILE`) and
    /// stop the server.
    pub async fn close(mut self) -> Result<(), ObserveError> {
        let rec = self.recording.take();
        if let Some(server) = self.server.take() {
            server.stop().wait().await;
        }
        let Some(r) = rec else {
            return Ok(());
        };
        let fail = |message: String| ObserveError::Record {
            path: r.path.clone(),
            message,
        };
        let w = r.handle.close().map_err(|e| fail(e.to_string()))?;
        let file = w.into_inner().map_err(|e| fail(e.error().to_string()))?;
        file.sync_all().map_err(|e| fail(e.to_string()))?;
        drop(file);
        std::fs::rename(&r.part, &r.path).map_err(|e| fail(e.to_string()))?;
        tracing::info!("recording {} written", r.path.display());
        drop(self.ctx);
        Ok(())
    }
}

/// The recording and the live view as one sink of the loop.
impl Sink for Observer {
    fn name(&self) -> String {
        match (&self.recording, self.port()) {
            (Some(r), Some(p)) => format!("recording {} and live view :{p}", r.path.display()),
            (Some(r), None) => format!("recording {}", r.path.display()),
            (None, p) => format!("live view :{}", p.unwrap_or(0)),
        }
    }
    fn wants_matrices(&self) -> bool {
        Observer::wants_matrices(self)
    }
    fn wants_pose(&self) -> bool {
        self.ch.sim.is_some()
    }
    fn run_start(&mut self, start: &RunStart<'_>) -> Result<(), SinkError> {
        Observer::run_start(self, start.run, start.statics.map(<[Static]>::to_vec));
        Ok(())
    }
    fn cycle(&mut self, rec: &CycleRecord<'_>) -> Result<(), SinkError> {
        Observer::cycle(self, rec);
        Ok(())
    }
    fn run_end(&mut self, end: &RunEnd<'_>) -> Result<(), SinkError> {
        Observer::run_end(self, end.summary);
        Ok(())
    }
    fn close(self: Box<Self>) -> Closing {
        Box::pin(async move { Observer::close(*self).await.map_err(Into::into) })
    }
}

/// Log `v` as JSON on `ch` (through a reused buffer).
fn send_json<T: Serialize>(buf: &mut Vec<u8>, ch: &RawChannel, v: &T, ns: u64) {
    buf.clear();
    if serde_json::to_writer(&mut *buf, v).is_ok() {
        ch.log_with_meta(buf, meta(ns));
    }
}

fn meta(ns: u64) -> PartialMetadata {
    PartialMetadata { log_time: Some(ns) }
}

/// `FILE.mcap` → `FILE.mcap.part`.
pub fn part_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".part");
    PathBuf::from(s)
}

fn open_recording(
    ctx: &Arc<Context>,
    path: &Path,
    session: &serde_json::Value,
) -> Result<Recording, ObserveError> {
    let fail = |message: String| ObserveError::Record {
        path: path.to_owned(),
        message,
    };
    let part = part_path(path);
    let file = File::create(&part).map_err(|e| fail(format!("{}: {e}", part.display())))?;
    // zstd-compressed chunks, indexed, so Foxglove seeks in it without reading it all.
    let options = McapWriteOptions::new()
        .compression(Some(foxglove::McapCompression::Zstd))
        .profile("")
        .library(format!("epuckd {}", env!("CARGO_PKG_VERSION")));
    let handle = ctx
        .mcap_writer_with_options(options)
        .create(BufWriter::new(file))
        .map_err(|e| fail(e.to_string()))?;
    let mut md = std::collections::BTreeMap::new();
    if let serde_json::Value::Object(m) = session {
        for (k, v) in m {
            let text = match v {
                serde_json::Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            md.insert(k.clone(), text);
        }
    }
    handle
        .write_metadata("epuckd.session", md)
        .map_err(|e| fail(e.to_string()))?;
    Ok(Recording {
        handle,
        path: path.to_owned(),
        part,
    })
}
