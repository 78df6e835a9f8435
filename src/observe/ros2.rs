//! The ROS 2 node (`--ros2`, feature `ros2`): one more observer of the loop, on the pure-Rust
//! `ros2-client` (RustDDS), so no ROS installation is needed; stock ROS 2 tools
//! (`ros2 topic echo`, RViz, `ros2 bag record`, Foxglove's ROS 2 connection) see standard
//! message types. `docs/ros2.md` lists every topic and field.
//!
//! [`Ros2Node`] mirrors [`super::Observer`]: `start`, `run_start`, `cycle`, `run_end`,
//! `close`, `wants_matrices`. The loop's side only copies what a cycle produced into a
//! bounded queue (`try_send`: never waits; when the node falls behind, the oldest work is
//! not waited for and the drop is counted). A thread of its own owns the DDS participant,
//! turns the copies into messages and publishes them, and receives `cmd_vel` for
//! `--system teleop` into the pilot's [`CmdVelSlot`] (the pilot time-stamps it with the
//! loop's clock). Publishing therefore never blocks or slows the 192 ms loop.
//!
//! Stamps: on a robot, the session's wall clock ([`super::SessionClock`]); on the simulator,
//! simulated time from the session's start (published on `clock`, so ROS tools run with
//! `use_sim_time`).

use std::net::{IpAddr, Ipv4Addr};
use std::time::Duration;

use epuck_sim::ir::{IR_POSES, IrTable};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, NodeName, NodeOptions, Publisher, QosProfile, Subscription,
};
use serde::Serialize;
use tokio::sync::mpsc;

use crate::frame::{CameraImage, RobotModel};
use crate::record::{CycleRecord, Matrices};
use crate::runs::RunSummary;
use crate::teleop::{AXLE_M, CmdVel, CmdVelSlot, metres_per_step};

use msg::*;

/// Why the node could not start.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    /// A `ROS_*` environment variable is unusable.
    #[error("ros2: {0}")]
    Env(String),
    /// The namespace is not a valid ROS 2 namespace.
    #[error("ros2: namespace {0}")]
    Namespace(String),
    /// The DDS participant, node, topics or endpoints could not be created.
    #[error("ros2: {0}")]
    Start(String),
}

/// How the DDS participant is set up, from the ROS 2 environment variables.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DdsEnv {
    /// `ROS_DOMAIN_ID` (default 0).
    pub domain_id: u16,
    /// Discovery and traffic on the loopback interface only.
    pub localhost_only: bool,
    /// What was asked for but cannot be done (logged as warnings).
    pub warnings: Vec<String>,
}

impl DdsEnv {
    /// Read the process environment.
    pub fn from_env() -> Result<DdsEnv, Ros2Error> {
        DdsEnv::parse(|k| std::env::var(k).ok())
    }

    /// Read the variables through `get` (tests).
    ///
    /// * `ROS_DOMAIN_ID`: 0..=232 (the largest domain whose RTPS ports fit), empty = 0;
    /// * `ROS_AUTOMATIC_DISCOVERY_RANGE`: `LOCALHOST` → loopback only; `SUBNET` or
    ///   `SYSTEM_DEFAULT` → every interface; `OFF` cannot be done by RustDDS (it always
    ///   discovers), so it becomes `LOCALHOST` with a warning;
    /// * `ROS_LOCALHOST_ONLY=1` (before Jazzy): loopback only, when the range is unset;
    /// * `ROS_STATIC_PEERS`: not supported (warning).
    pub fn parse(get: impl Fn(&str) -> Option<String>) -> Result<DdsEnv, Ros2Error> {
        let mut env = DdsEnv::default();
        if let Some(v) = get("ROS_DOMAIN_ID").filter(|v| !v.trim().is_empty()) {
            env.domain_id = v
                .trim()
                .parse::<u16>()
                .ok()
                .filter(|d| *d <= 232)
                .ok_or_else(|| {
                    Ros2Error::Env(format!("ROS_DOMAIN_ID={v:?} is not an integer in 0..=232"))
                })?;
        }
        let range = get("ROS_AUTOMATIC_DISCOVERY_RANGE").filter(|v| !v.trim().is_empty());
        match range.as_deref().map(str::trim) {
            None => {
                env.localhost_only = get("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1");
            }
            Some("LOCALHOST") => env.localhost_only = true,
            Some("SUBNET" | "SYSTEM_DEFAULT") => {}
            Some("OFF") => {
                env.localhost_only = true;
                env.warnings.push(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: RustDDS cannot switch discovery off; \
                     using LOCALHOST instead"
                        .to_owned(),
                );
            }
            Some(other) => {
                return Err(Ros2Error::Env(format!(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE={other:?} is not one of LOCALHOST, SUBNET, \
                     OFF, SYSTEM_DEFAULT"
                )));
            }
        }
        if get("ROS_STATIC_PEERS").is_some_and(|v| !v.trim().is_empty()) {
            env.warnings.push(
                "ROS_STATIC_PEERS is not supported by RustDDS and is ignored (discovery is by \
                 multicast)"
                    .to_owned(),
            );
        }
        Ok(env)
    }
}

/// What the node is started with.
#[derive(Debug, Clone)]
pub struct Ros2Options {
    /// `[ros2] enabled` / `--ros2`: without it [`Ros2Node::start`] returns `None` and no DDS
    /// traffic happens.
    pub enabled: bool,
    /// The node's namespace (`/`: none).
    pub namespace: String,
    /// The DDS domain and discovery range.
    pub env: DdsEnv,
    /// The robot (for `diagnostics`).
    pub model: RobotModel,
    /// `sim:WORLD`, `serial:PATH`, `tcp:HOST:PORT` (`diagnostics` hardware id).
    pub hardware_id: String,
    /// On the simulator: stamps are simulated time, published on `clock`.
    pub sim: bool,
    /// The IR calibration table inverted for `ps*` distances.
    pub ir_table: IrTable,
    /// The IR sensors' field of view, rad (`[sim] ir_aperture_rad`, the Webots model's 0.1).
    pub ir_fov_rad: f32,
    /// Horizontal field of view of the image the loop reads, rad.
    pub camera_fov_rad: f64,
    /// Camera position ahead of the robot's centre and above the floor, m.
    pub camera_xz: [f64; 2],
    /// `--system teleop`: the slot `cmd_vel` is written to (`None`: not subscribed).
    pub cmd_vel: Option<CmdVelSlot>,
    /// The controller has P and C matrices (`ais/p`, `ais/c`).
    pub matrices: bool,
}

/// Link health figures the loop keeps (`diagnostics`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkHealth {
    /// Link faults in the session.
    pub link_faults: u32,
    /// Control deadlines missed in the session.
    pub missed_ticks: u64,
    /// Time the link was down in the session, s.
    pub link_down_s: f64,
}

/// Height of the IR sensors above the floor, m (approximately, on the e-puck's ring).
const IR_HEIGHT_M: f64 = 0.033;
/// Illuminance frames are the IR frames: the ambient reading comes from the same sensor.
const LS_FRAMES: [&str; 8] = ["ls0", "ls1", "ls2", "ls3", "ls4", "ls5", "ls6", "ls7"];
const PS_FRAMES: [&str; 8] = ["ps0", "ps1", "ps2", "ps3", "ps4", "ps5", "ps6", "ps7"];
/// Work items queued between the loop and the node's thread.
const QUEUE: usize = 64;

/// One cycle as the node's thread needs it (owned copies: the loop's record is borrowed).
#[derive(Debug, Clone)]
struct CycleCopy {
    stamp: Time,
    proximity: [u16; 8],
    ambient: Option<[u16; 8]>,
    image: Option<CameraImage>,
    steps: Option<[i64; 2]>,
    antigen: Option<u8>,
    alpha: Option<u8>,
    beta: Option<u8>,
    matrices: Option<Matrices>,
    diagnostics: Option<DiagnosticArray>,
}

#[derive(Debug)]
enum Work {
    Cycle(Box<CycleCopy>),
    Run(String),
    Clock(Time),
}

/// The ROS 2 node: see the module documentation.
pub struct Ros2Node {
    tx: Option<mpsc::Sender<Work>>,
    thread: Option<std::thread::JoinHandle<()>>,
    sim: bool,
    matrices: bool,
    hardware_id: String,
    model: RobotModel,
    /// Simulated time of the runs before the current one.
    sim_offset: Duration,
    /// The current run's time, last seen.
    run_time: Duration,
    dropped: u64,
    health: LinkHealth,
    next_diag_ns: u64,
    latency_max_ms: f64,
    last_faults: u32,
    last_missed: u64,
}

impl std::fmt::Debug for Ros2Node {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros2Node")
            .field("sim", &self.sim)
            .field("dropped", &self.dropped)
            .finish_non_exhaustive()
    }
}

impl Ros2Node {
    /// Start the node when `opts.enabled` (else `Ok(None)`: nothing is created, nothing
    /// sent). Everything is created before this returns, so a failure is reported at start.
    pub async fn start(opts: Ros2Options) -> Result<Option<Ros2Node>, Ros2Error> {
        if !opts.enabled {
            return Ok(None);
        }
        crate::config::daemon::check_namespace(&opts.namespace).map_err(Ros2Error::Namespace)?;
        for w in &opts.env.warnings {
            tracing::warn!("ros2: {w}");
        }
        let (tx, rx) = mpsc::channel(QUEUE);
        let (ready_tx, ready_rx) = tokio::sync::oneshot::channel();
        let thread_opts = opts.clone();
        let thread = std::thread::Builder::new()
            .name("ros2".to_owned())
            .spawn(move || node_thread(thread_opts, rx, ready_tx))
            .map_err(|e| Ros2Error::Start(format!("thread: {e}")))?;
        match ready_rx.await {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(e);
            }
            Err(_) => {
                let _ = thread.join();
                return Err(Ros2Error::Start(
                    "the node thread ended at start".to_owned(),
                ));
            }
        }
        tracing::info!(
            "ros2: node {}epuckd on domain {}{}",
            if opts.namespace == "/" {
                "/".to_owned()
            } else {
                format!("{}/", opts.namespace)
            },
            opts.env.domain_id,
            if opts.env.localhost_only {
                ", localhost only"
            } else {
                ""
            }
        );
        if opts.cmd_vel.is_none() {
            tracing::info!(
                "ros2: cmd_vel is not subscribed: the controller drives the robot (use \
                 --system teleop to drive it from cmd_vel)"
            );
        }
        Ok(Some(Ros2Node {
            tx: Some(tx),
            thread: Some(thread),
            sim: opts.sim,
            matrices: opts.matrices,
            hardware_id: opts.hardware_id,
            model: opts.model,
            sim_offset: Duration::ZERO,
            run_time: Duration::ZERO,
            dropped: 0,
            health: LinkHealth::default(),
            next_diag_ns: 0,
            latency_max_ms: 0.0,
            last_faults: 0,
            last_missed: 0,
        }))
    }

    /// True when the controller's P and C matrices should be handed to [`Ros2Node::cycle`].
    pub fn wants_matrices(&self) -> bool {
        self.matrices
    }

    /// Work items that could not be queued because the node's thread was behind.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    fn send(&mut self, w: Work) {
        if let Some(tx) = &self.tx
            && tx.try_send(w).is_err()
        {
            self.dropped += 1;
        }
    }

    /// The header stamp for a cycle: simulated time on the simulator, else the session's
    /// wall clock.
    fn stamp_ns(&self, rec: &CycleRecord<'_>) -> u64 {
        if self.sim {
            u64::try_from((self.sim_offset + rec.run_time).as_nanos()).unwrap_or(u64::MAX)
        } else {
            rec.stamp_ns
        }
    }

    /// The loop's session counters, for the next `diagnostics` message.
    pub fn link_health(&mut self, h: LinkHealth) {
        self.health = h;
    }

    /// A run begins.
    pub fn run_start(&mut self, run: u32, stamp_ns: u64) {
        self.sim_offset += std::mem::take(&mut self.run_time);
        let line = serde_json::json!({
            "event": "run_start",
            "run": run,
            "stamp_ns": stamp_ns,
            "sim_time_s": self.sim.then_some(self.sim_offset.as_secs_f64()),
        });
        self.send(Work::Run(line.to_string()));
    }

    /// One finished cycle.
    pub fn cycle(&mut self, rec: &CycleRecord<'_>) {
        self.run_time = rec.run_time;
        let ns = self.stamp_ns(rec);
        let stamp = Time::from_ns(ns);
        if rec.timings.latency_ms.is_finite() {
            self.latency_max_ms = self.latency_max_ms.max(rec.timings.latency_ms);
        }
        let diagnostics = (ns >= self.next_diag_ns).then(|| {
            self.next_diag_ns = ns.saturating_add(1_000_000_000);
            let d = self.diagnostics(stamp, rec);
            self.latency_max_ms = 0.0;
            d
        });
        if self.sim {
            self.send(Work::Clock(stamp));
        }
        let copy = CycleCopy {
            stamp,
            proximity: rec.frame.proximity,
            ambient: rec.frame.ambient,
            image: rec.frame.image.clone(),
            steps: rec.frame.steps,
            antigen: rec.step.antigen,
            alpha: rec.step.alpha,
            beta: rec.step.beta,
            matrices: rec.matrices.cloned(),
            diagnostics,
        };
        self.send(Work::Cycle(Box::new(copy)));
    }

    fn diagnostics(&mut self, stamp: Time, rec: &CycleRecord<'_>) -> DiagnosticArray {
        let h = self.health;
        let new_faults = h.link_faults > self.last_faults;
        let new_missed = h.missed_ticks > self.last_missed;
        self.last_faults = h.link_faults;
        self.last_missed = h.missed_ticks;
        let (level, message) = if new_faults {
            (DIAG_WARN, "link fault in the last second")
        } else if new_missed {
            (DIAG_WARN, "missed control deadlines in the last second")
        } else {
            (DIAG_OK, "running")
        };
        let kv = |k: &str, v: String| KeyValue {
            key: k.to_owned(),
            value: v,
        };
        let finite = |x: f64| {
            if x.is_finite() {
                format!("{x:.3}")
            } else {
                "n/a".to_owned()
            }
        };
        DiagnosticArray {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            status: vec![DiagnosticStatus {
                level,
                name: "epuckd: link".to_owned(),
                message: message.to_owned(),
                hardware_id: self.hardware_id.clone(),
                values: vec![
                    kv(
                        "robot",
                        match self.model {
                            RobotModel::Epuck1 => "e-puck1",
                            RobotModel::Epuck2 => "e-puck2",
                        }
                        .to_owned(),
                    ),
                    kv("run", rec.run.to_string()),
                    kv("cycle", rec.cycle.to_string()),
                    kv("latency_ms", finite(rec.timings.latency_ms)),
                    kv("latency_max_ms_1s", finite(self.latency_max_ms)),
                    kv("link_faults", h.link_faults.to_string()),
                    kv("missed_ticks", h.missed_ticks.to_string()),
                    kv("link_down_s", finite(h.link_down_s)),
                    kv("collisions", rec.collisions.to_string()),
                    kv("ros2_dropped", self.dropped.to_string()),
                ],
            }],
        }
    }

    /// A run ended.
    pub fn run_end(&mut self, summary: &RunSummary) {
        let mut v = serde_json::to_value(summary).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert("event".to_owned(), "run_end".into());
        }
        self.send(Work::Run(v.to_string()));
    }

    /// Flush what is queued and stop the node.
    pub async fn close(mut self) -> Result<(), Ros2Error> {
        drop(self.tx.take());
        if let Some(t) = self.thread.take() {
            tokio::task::spawn_blocking(move || t.join())
                .await
                .map_err(|e| Ros2Error::Start(format!("closing: {e}")))?
                .map_err(|_| Ros2Error::Start("the node thread panicked".to_owned()))?;
        }
        if self.dropped > 0 {
            tracing::warn!(
                "ros2: {} messages were not queued (the node was behind)",
                self.dropped
            );
        }
        Ok(())
    }
}

/// The ROS 2 node as one sink of the loop.
impl crate::record::Sink for Ros2Node {
    fn name(&self) -> String {
        "ros2 node".into()
    }
    fn wants_matrices(&self) -> bool {
        Ros2Node::wants_matrices(self)
    }
    fn wants_full_frame(&self) -> bool {
        true
    }
    fn run_start(
        &mut self,
        start: &crate::record::RunStart<'_>,
    ) -> Result<(), crate::record::SinkError> {
        Ros2Node::run_start(self, start.run, start.stamp_ns);
        Ok(())
    }
    fn cycle(&mut self, rec: &CycleRecord<'_>) -> Result<(), crate::record::SinkError> {
        self.link_health(LinkHealth {
            link_faults: rec.link.link_faults,
            missed_ticks: rec.link.missed_ticks,
            link_down_s: rec.link.link_down_s,
        });
        Ros2Node::cycle(self, rec);
        Ok(())
    }
    fn run_end(&mut self, end: &crate::record::RunEnd<'_>) -> Result<(), crate::record::SinkError> {
        Ros2Node::run_end(self, end.summary);
        Ok(())
    }
    fn close(self: Box<Self>) -> crate::record::Closing {
        Box::pin(async move { Ros2Node::close(*self).await.map_err(Into::into) })
    }
}

impl Drop for Ros2Node {
    fn drop(&mut self) {
        // Without close(): let the thread end by itself (the sender closing ends it).
        drop(self.tx.take());
    }
}

// ---------------------------------------------------------------------------------------
// Conversions (pure: unit-tested without DDS).

/// The shortest distance a `ps*` Range reports, m (the table's first row: touching).
pub fn ir_min_range(table: IrTable) -> f32 {
    table.rows()[0].0 as f32
}

/// The longest distance a `ps*` Range reports, m (the table's last row).
pub fn ir_max_range(table: IrTable) -> f32 {
    table.range() as f32
}

/// An IR reading as a distance (m) by the inverted calibration table: `+inf` (REP-117:
/// nothing detected) below the last row's value, the table's first distance at or above
/// its first value (saturated: touching), linear between rows.
pub fn ir_distance(table: IrTable, value: u16) -> f32 {
    let rows = table.rows();
    let v = f64::from(value);
    if v >= rows[0].1 {
        return rows[0].0 as f32;
    }
    match table.distance_of(v) {
        Some(d) if d.is_finite() => d as f32,
        _ => f32::INFINITY,
    }
}

/// The `ps*` Range message of sensor `i`.
pub fn range_msg(table: IrTable, fov: f32, i: usize, value: u16, stamp: Time) -> Range {
    Range {
        header: Header {
            stamp,
            frame_id: PS_FRAMES[i % 8].to_owned(),
        },
        radiation_type: RANGE_INFRARED,
        field_of_view: fov,
        min_range: ir_min_range(table),
        max_range: ir_max_range(table),
        range: ir_distance(table, value),
    }
}

/// The `rgb8` image of a camera frame.
pub fn image_msg(img: &CameraImage, stamp: Time) -> Image {
    Image {
        header: Header {
            stamp,
            frame_id: "camera".to_owned(),
        },
        height: u32::from(img.height),
        width: u32::from(img.width),
        encoding: "rgb8".to_owned(),
        is_bigendian: 0,
        step: 3 * u32::from(img.width),
        data: img.rgb.iter().flatten().copied().collect(),
    }
}

/// A pinhole model of the camera: focal length from the horizontal field of view, square
/// pixels, principal point at the image centre, no distortion.
pub fn camera_info_msg(width: u16, height: u16, hfov: f64, stamp: Time) -> CameraInfo {
    let (w, h) = (f64::from(width), f64::from(height));
    let f = if hfov.is_finite() && hfov > 0.0 && hfov < std::f64::consts::PI {
        (w / 2.0) / (hfov / 2.0).tan()
    } else {
        w
    };
    let (cx, cy) = (w / 2.0, h / 2.0);
    CameraInfo {
        header: Header {
            stamp,
            frame_id: "camera".to_owned(),
        },
        height: u32::from(height),
        width: u32::from(width),
        distortion_model: "plumb_bob".to_owned(),
        d: vec![0.0; 5],
        k: [f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest::default(),
    }
}

/// `layout` of a row-major `sets × antigens` matrix.
pub fn matrix_msg(sets: usize, antigens: usize, data: &[f64]) -> Option<Float32MultiArray> {
    if data.len() != sets * antigens || data.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let s = u32::try_from(sets).ok()?;
    let a = u32::try_from(antigens).ok()?;
    let f32s: Vec<f32> = data.iter().map(|&x| x as f32).collect();
    if f32s.iter().any(|x| !x.is_finite()) {
        return None;
    }
    Some(Float32MultiArray {
        layout: MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "set".to_owned(),
                    size: s,
                    stride: s * a,
                },
                MultiArrayDimension {
                    label: "antigen".to_owned(),
                    size: a,
                    stride: a,
                },
            ],
            data_offset: 0,
        },
        data: f32s,
    })
}

/// The static transforms: `base_link` → `ps0..ps7` (x along each sensor's axis) and
/// `base_link` → `camera` (an optical frame: z forward, x right, y down).
pub fn static_transforms(camera_xz: [f64; 2], stamp: Time) -> TfMessage {
    let mut transforms: Vec<TransformStamped> = IR_POSES
        .iter()
        .zip(PS_FRAMES)
        .map(|(p, name)| TransformStamped {
            header: Header {
                stamp,
                frame_id: "base_link".to_owned(),
            },
            child_frame_id: name.to_owned(),
            transform: Transform {
                translation: Vector3 {
                    x: p.x,
                    y: p.y,
                    z: IR_HEIGHT_M,
                },
                rotation: Quaternion::yaw(p.yaw_deg.to_radians()),
            },
        })
        .collect();
    transforms.push(TransformStamped {
        header: Header {
            stamp,
            frame_id: "base_link".to_owned(),
        },
        child_frame_id: "camera".to_owned(),
        transform: Transform {
            translation: Vector3 {
                x: camera_xz[0],
                y: 0.0,
                z: camera_xz[1],
            },
            // Body (x forward, y left, z up) to optical (z forward, x right, y down).
            rotation: Quaternion {
                x: -0.5,
                y: 0.5,
                z: -0.5,
                w: 0.5,
            },
        },
    });
    TfMessage { transforms }
}

/// Wheel odometry from the step counters, integrated at the mid-point heading.
#[derive(Debug, Clone, Default)]
pub struct WheelOdometry {
    last: Option<([i64; 2], f64)>,
    x: f64,
    y: f64,
    theta: f64,
    v: f64,
    w: f64,
}

/// A jump larger than this many steps in one reading is a counter reset (a reconnect), not
/// motion: the reference is taken again without moving.
const STEP_JUMP: i64 = 5_000;

impl WheelOdometry {
    /// Take a reading of the counters at `t_s` seconds; returns pose (x, y, θ) and twist
    /// (v, ω).
    pub fn update(&mut self, steps: [i64; 2], t_s: f64) -> ([f64; 3], [f64; 2]) {
        if let Some((prev, t0)) = self.last {
            let dl = steps[0] - prev[0];
            let dr = steps[1] - prev[1];
            if dl.abs() <= STEP_JUMP && dr.abs() <= STEP_JUMP {
                let m = metres_per_step();
                let (sl, sr) = (dl as f64 * m, dr as f64 * m);
                let ds = (sl + sr) / 2.0;
                let dth = (sr - sl) / AXLE_M;
                let mid = self.theta + dth / 2.0;
                self.x += ds * mid.cos();
                self.y += ds * mid.sin();
                self.theta = (self.theta + dth + std::f64::consts::PI)
                    .rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
                let dt = t_s - t0;
                if dt > 1e-6 && dt.is_finite() {
                    self.v = ds / dt;
                    self.w = dth / dt;
                }
            } else {
                self.v = 0.0;
                self.w = 0.0;
            }
        }
        self.last = Some((steps, t_s));
        ([self.x, self.y, self.theta], [self.v, self.w])
    }
}

/// The `odom` message and the `odom` → `base_link` transform for a pose and twist.
pub fn odometry_msgs(pose: [f64; 3], twist: [f64; 2], stamp: Time) -> (Odometry, TransformStamped) {
    let header = Header {
        stamp,
        frame_id: "odom".to_owned(),
    };
    let orientation = Quaternion::yaw(pose[2]);
    let position = Point {
        x: pose[0],
        y: pose[1],
        z: 0.0,
    };
    // Planar: z, roll and pitch are not estimated (large variance); x, y, yaw grow with
    // distance in truth, a fixed guess here.
    let pose_cov = Covariance::diagonal([1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2]);
    let twist_cov = Covariance::diagonal([1e-4, 1e6, 1e6, 1e6, 1e6, 1e-3]);
    let odom = Odometry {
        header: header.clone(),
        child_frame_id: "base_link".to_owned(),
        pose: PoseWithCovariance {
            pose: Pose {
                position,
                orientation,
            },
            covariance: pose_cov,
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: twist[0],
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: twist[1],
                },
            },
            covariance: twist_cov,
        },
    };
    let tf = TransformStamped {
        header,
        child_frame_id: "base_link".to_owned(),
        transform: Transform {
            translation: position,
            rotation: orientation,
        },
    };
    (odom, tf)
}

/// A `cmd_vel` Twist as the teleop pilot's command (only `linear.x` and `angular.z` mean
/// anything to a differential drive).
pub fn cmd_vel_of(t: &Twist) -> CmdVel {
    CmdVel {
        linear_x: t.linear.x,
        angular_z: t.angular.z,
    }
}

// ---------------------------------------------------------------------------------------
// The node's thread.

fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 5 })
}

fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .history(History::KeepLast { depth })
}

fn latched_qos(depth: usize) -> QosProfile {
    reliable_qos(depth).durability(Durability::TransientLocal)
}

struct Pubs {
    ps: Vec<Publisher<Range>>,
    ls: Vec<Publisher<Illuminance>>,
    image: Publisher<Image>,
    camera_info: Publisher<CameraInfo>,
    odom: Publisher<Odometry>,
    tf: Publisher<TfMessage>,
    tf_static: Publisher<TfMessage>,
    antigen: Publisher<Int32>,
    alpha: Publisher<Int32>,
    beta: Publisher<Int32>,
    p: Option<Publisher<Float32MultiArray>>,
    c: Option<Publisher<Float32MultiArray>>,
    run: Publisher<StringMsg>,
    diagnostics: Publisher<DiagnosticArray>,
    clock: Option<Publisher<Clock>>,
}

struct NodeParts {
    // Dropped last (the node and participant outlive the endpoints).
    pubs: Pubs,
    cmd_vel: Option<Subscription<Twist>>,
    node: ros2_client::Node,
    _ctx: Context,
}

/// The absolute name of topic `rel` in namespace `ns`. (ros2-client 0.12 makes a relative
/// name in the root namespace `rt//name`, which no other implementation matches: the names
/// are therefore always given absolute.)
fn topic_name(ns: &str, rel: &str) -> Result<Name, Ros2Error> {
    let full = if ns == "/" || ns.is_empty() {
        format!("/{rel}")
    } else {
        format!("{}/{rel}", ns.trim_end_matches('/'))
    };
    Name::parse(&full).map_err(|e| start_err(&full, format!("{e:?}")))
}

fn start_err(what: &str, e: impl std::fmt::Display) -> Ros2Error {
    Ros2Error::Start(format!("{what}: {e}"))
}

fn build_node(opts: &Ros2Options) -> Result<NodeParts, Ros2Error> {
    let mut b = ros2_client::dds::rustdds::DomainParticipantBuilder::new(opts.env.domain_id);
    if opts.env.localhost_only {
        b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let dp = b.build().map_err(|e| start_err("DDS participant", e))?;
    let ctx = Context::from_domain_participant(dp).map_err(|e| start_err("ROS context", e))?;
    let name = NodeName::new(&opts.namespace, "epuckd")
        .map_err(|e| Ros2Error::Namespace(format!("{:?}: {e:?}", opts.namespace)))?;
    let mut node = ctx
        .new_node(
            name,
            // Nothing flows back into the loop but cmd_vel: no parameter services, no rosout.
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .map_err(|e| start_err("node", e))?;
    fn publisher<M: Serialize>(
        node: &mut ros2_client::Node,
        topic: &str,
        pkg: &str,
        ty: &str,
        qos: &QosProfile,
    ) -> Result<Publisher<M>, Ros2Error> {
        let n = topic_name(node.namespace(), topic)?;
        let t = node
            .create_topic(&n, MessageTypeName::new(pkg, ty), qos)
            .map_err(|e| start_err(topic, e))?;
        node.create_publisher(&t, None)
            .map_err(|e| start_err(topic, e))
    }
    let sensor = sensor_qos();
    let reliable = reliable_qos(10);
    let mut ps = Vec::new();
    let mut ls = Vec::new();
    for i in 0..8 {
        ps.push(publisher(
            &mut node,
            PS_FRAMES[i],
            "sensor_msgs",
            "Range",
            &sensor,
        )?);
        ls.push(publisher(
            &mut node,
            LS_FRAMES[i],
            "sensor_msgs",
            "Illuminance",
            &sensor,
        )?);
    }
    let pubs = Pubs {
        ps,
        ls,
        image: publisher(&mut node, "image_raw", "sensor_msgs", "Image", &sensor)?,
        camera_info: publisher(
            &mut node,
            "camera_info",
            "sensor_msgs",
            "CameraInfo",
            &sensor,
        )?,
        odom: publisher(&mut node, "odom", "nav_msgs", "Odometry", &reliable)?,
        tf: publisher(&mut node, "tf", "tf2_msgs", "TFMessage", &reliable_qos(100))?,
        tf_static: publisher(
            &mut node,
            "tf_static",
            "tf2_msgs",
            "TFMessage",
            &latched_qos(1),
        )?,
        antigen: publisher(&mut node, "ais/antigen", "std_msgs", "Int32", &reliable)?,
        alpha: publisher(&mut node, "ais/alpha", "std_msgs", "Int32", &reliable)?,
        beta: publisher(&mut node, "ais/beta", "std_msgs", "Int32", &reliable)?,
        p: if opts.matrices {
            Some(publisher(
                &mut node,
                "ais/p",
                "std_msgs",
                "Float32MultiArray",
                &reliable,
            )?)
        } else {
            None
        },
        c: if opts.matrices {
            Some(publisher(
                &mut node,
                "ais/c",
                "std_msgs",
                "Float32MultiArray",
                &reliable,
            )?)
        } else {
            None
        },
        run: publisher(&mut node, "run", "std_msgs", "String", &latched_qos(10))?,
        diagnostics: publisher(
            &mut node,
            "diagnostics",
            "diagnostic_msgs",
            "DiagnosticArray",
            &reliable,
        )?,
        clock: if opts.sim {
            Some(publisher(
                &mut node,
                "clock",
                "rosgraph_msgs",
                "Clock",
                &sensor_qos().history(History::KeepLast { depth: 1 }),
            )?)
        } else {
            None
        },
    };
    let cmd_vel = match &opts.cmd_vel {
        Some(_) => {
            let n = topic_name(node.namespace(), "cmd_vel")?;
            // Best effort accepts both reliable and best-effort publishers
            // (`ros2 topic pub` and teleop_twist_keyboard are reliable).
            let qos = QosProfile::subscription_default().history(History::KeepLast { depth: 1 });
            let t = node
                .create_topic(&n, MessageTypeName::new("geometry_msgs", "Twist"), &qos)
                .map_err(|e| start_err("cmd_vel", e))?;
            Some(
                node.create_subscription::<Twist>(&t, None)
                    .map_err(|e| start_err("cmd_vel", e))?,
            )
        }
        None => None,
    };
    Ok(NodeParts {
        pubs,
        cmd_vel,
        node,
        _ctx: ctx,
    })
}

struct Publishing {
    opts: Ros2Options,
    odom: WheelOdometry,
    static_sent: bool,
    failures: u64,
}

impl Publishing {
    fn check<E: std::fmt::Display>(&mut self, topic: &str, r: Result<(), E>) {
        if let Err(e) = r {
            self.failures += 1;
            if self.failures == 1 || self.failures.is_power_of_two() {
                tracing::warn!("ros2: publishing {topic}: {e} ({} failures)", self.failures);
            }
        }
    }

    fn cycle(&mut self, p: &Pubs, c: CycleCopy) {
        let stamp = c.stamp;
        if !self.static_sent {
            self.static_sent = true;
            let r = p
                .tf_static
                .publish(static_transforms(self.opts.camera_xz, stamp))
                .map_err(|e| e.to_string());
            self.check("tf_static", r);
        }
        let fov = self.opts.ir_fov_rad;
        for (i, &v) in c.proximity.iter().enumerate() {
            let r = p.ps[i]
                .publish(range_msg(self.opts.ir_table, fov, i, v, stamp))
                .map_err(|e| e.to_string());
            self.check(PS_FRAMES[i], r);
        }
        if let Some(a) = c.ambient {
            for (i, &v) in a.iter().enumerate() {
                let m = Illuminance {
                    header: Header {
                        stamp,
                        frame_id: PS_FRAMES[i].to_owned(),
                    },
                    illuminance: f64::from(v),
                    variance: 0.0,
                };
                let r = p.ls[i].publish(m).map_err(|e| e.to_string());
                self.check(LS_FRAMES[i], r);
            }
        }
        if let Some(img) = &c.image {
            let r = p
                .image
                .publish(image_msg(img, stamp))
                .map_err(|e| e.to_string());
            self.check("image_raw", r);
            let info = camera_info_msg(img.width, img.height, self.opts.camera_fov_rad, stamp);
            let r = p.camera_info.publish(info).map_err(|e| e.to_string());
            self.check("camera_info", r);
        }
        if let Some(steps) = c.steps {
            let (pose, twist) = self.odom.update(steps, stamp.as_secs_f64());
            if pose.iter().chain(twist.iter()).all(|x| x.is_finite()) {
                let (odom, tf) = odometry_msgs(pose, twist, stamp);
                let r = p.odom.publish(odom).map_err(|e| e.to_string());
                self.check("odom", r);
                let r =
                    p.tf.publish(TfMessage {
                        transforms: vec![tf],
                    })
                    .map_err(|e| e.to_string());
                self.check("tf", r);
            }
        }
        for (value, publ, topic) in [
            (c.antigen, &p.antigen, "ais/antigen"),
            (c.alpha, &p.alpha, "ais/alpha"),
            (c.beta, &p.beta, "ais/beta"),
        ] {
            if let Some(v) = value {
                let r = publ
                    .publish(Int32 { data: i32::from(v) })
                    .map_err(|e| e.to_string());
                self.check(topic, r);
            }
        }
        if let Some(m) = &c.matrices {
            for (data, publ, topic) in [(&m.p, &p.p, "ais/p"), (&m.c, &p.c, "ais/c")] {
                if let (Some(publ), Some(msg)) = (publ, matrix_msg(m.sets, m.antigens, data)) {
                    let r = publ.publish(msg).map_err(|e| e.to_string());
                    self.check(topic, r);
                }
            }
        }
        if let Some(d) = c.diagnostics {
            let r = p.diagnostics.publish(d).map_err(|e| e.to_string());
            self.check("diagnostics", r);
        }
    }
}

fn node_thread(
    opts: Ros2Options,
    mut rx: mpsc::Receiver<Work>,
    ready: tokio::sync::oneshot::Sender<Result<(), Ros2Error>>,
) {
    let rt = match tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            let _ = ready.send(Err(start_err("runtime", e)));
            return;
        }
    };
    let mut parts = match build_node(&opts) {
        Ok(p) => p,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let spinner = parts.node.spinner();
    let _ = ready.send(Ok(()));
    let slot = opts.cmd_vel.clone();
    let mut publishing = Publishing {
        opts,
        odom: WheelOdometry::default(),
        static_sent: false,
        failures: 0,
    };
    let NodeParts {
        pubs,
        cmd_vel,
        node,
        _ctx,
    } = parts;
    rt.block_on(async {
        let spin = async {
            match spinner {
                Ok(s) => {
                    if let Err(e) = s.spin().await {
                        tracing::warn!("ros2: node spinner: {e}");
                    }
                }
                Err(e) => tracing::warn!("ros2: no node spinner (graph info): {e}"),
            }
            std::future::pending::<()>().await;
        };
        tokio::pin!(spin);
        let mut poll = tokio::time::interval(Duration::from_millis(10));
        poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        loop {
            tokio::select! {
                w = rx.recv() => match w {
                    Some(Work::Cycle(c)) => publishing.cycle(&pubs, *c),
                    Some(Work::Run(line)) => {
                        let r = pubs.run.publish(StringMsg { data: line }).map_err(|e| e.to_string());
                        publishing.check("run", r);
                    }
                    Some(Work::Clock(t)) => {
                        if let Some(c) = &pubs.clock {
                            let r = c.publish(Clock { clock: t }).map_err(|e| e.to_string());
                            publishing.check("clock", r);
                        }
                    }
                    None => break,
                },
                _ = poll.tick(), if cmd_vel.is_some() => {
                    if let (Some(sub), Some(slot)) = (&cmd_vel, &slot) {
                        // Drain: only the latest command matters.
                        let mut latest = None;
                        loop {
                            match sub.take() {
                                Ok(Some((t, _))) => latest = Some(t),
                                Ok(None) => break,
                                Err(e) => {
                                    tracing::warn!("ros2: cmd_vel: {e}");
                                    break;
                                }
                            }
                        }
                        if let Some(t) = latest {
                            slot.set(cmd_vel_of(&t));
                        }
                    }
                }
                () = &mut spin => {}
            }
        }
        // Give reliable, transient-local samples (the last `run` line) a moment to go out.
        tokio::time::sleep(Duration::from_millis(200)).await;
        // The node goes while its spinner still runs (it tells the spinner to stop).
        drop(pubs);
        drop(cmd_vel);
        drop(node);
        tokio::select! {
            () = &mut spin => {}
            () = tokio::time::sleep(Duration::from_millis(50)) => {}
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_names_are_absolute_in_the_namespace() {
        let dds = |ns: &str, rel: &str| {
            let node = NodeName::new(ns, "epuckd").unwrap();
            topic_name(ns, rel).unwrap().to_dds_name("rt", &node, "")
        };
        assert_eq!(dds("/", "ps0"), "rt/ps0");
        assert_eq!(dds("/", "ais/antigen"), "rt/ais/antigen");
        assert_eq!(dds("/epuck1", "ps0"), "rt/epuck1/ps0");
        assert_eq!(dds("/lab/epuck1", "ais/p"), "rt/lab/epuck1/ais/p");
    }

    #[test]
    fn environment() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            DdsEnv::parse(move |k| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| (*v).to_owned())
            })
        };
        assert_eq!(env(&[]).unwrap(), DdsEnv::default());
        let e = env(&[("ROS_DOMAIN_ID", "42"), ("ROS_LOCALHOST_ONLY", "1")]).unwrap();
        assert_eq!((e.domain_id, e.localhost_only), (42, true));
        let e = env(&[
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
            ("ROS_LOCALHOST_ONLY", "1"),
        ])
        .unwrap();
        assert!(!e.localhost_only);
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]).unwrap();
        assert!(e.localhost_only && e.warnings.len() == 1);
        assert!(
            env(&[("ROS_DOMAIN_ID", "233")])
                .unwrap_err()
                .to_string()
                .contains("0..=232")
        );
        assert!(env(&[("ROS_DOMAIN_ID", "x")]).is_err());
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "lan")]).is_err());
    }

    #[test]
    fn ir_inversion_follows_the_table() {
        let t = IrTable::Old;
        assert_eq!(ir_distance(t, 4095), 0.0);
        assert!((ir_distance(t, 2211) - 0.010).abs() < 1e-6);
        assert!((ir_distance(t, 306) - 0.030).abs() < 1e-6);
        // Halfway between 676 (2 cm) and 306 (3 cm).
        assert!((ir_distance(t, 491) - 0.025).abs() < 1e-4);
        assert_eq!(ir_distance(t, 34), 0.070);
        assert_eq!(ir_distance(t, 10), f32::INFINITY);
        assert_eq!(ir_max_range(t), 0.070);
        // Monotone: more light, closer.
        let mut last = f32::INFINITY;
        for v in (0..=4095u16).step_by(7) {
            let d = ir_distance(t, v);
            assert!(d <= last, "{v}");
            last = d;
        }
        let r = range_msg(IrTable::New, 0.1, 3, 1465, Time::from_ns(1_500_000_000));
        assert_eq!(r.header.frame_id, "ps3");
        assert_eq!(
            r.header.stamp,
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(r.radiation_type, RANGE_INFRARED);
        assert!((r.range - 0.010).abs() < 1e-4);
    }

    #[test]
    fn odometry_straight_and_turning() {
        let mut o = WheelOdometry::default();
        o.update([0, 0], 0.0);
        // One wheel revolution on both wheels: 2π·0.0205 m straight ahead.
        let (p, t) = o.update([1000, 1000], 1.0);
        assert!((p[0] - 0.128_805).abs() < 1e-5 && p[1].abs() < 1e-12 && p[2] == 0.0);
        assert!((t[0] - 0.128_805).abs() < 1e-5);
        // Turn in place by π/2: each wheel travels π/4·axle.
        let s = (std::f64::consts::FRAC_PI_4 * AXLE_M / metres_per_step()).round() as i64;
        let (p, _) = o.update([1000 - s, 1000 + s], 2.0);
        assert!((p[2] - std::f64::consts::FRAC_PI_2).abs() < 2e-3);
        // A counter reset does not teleport the robot.
        let (q, t) = o.update([-40_000, 30_000], 3.0);
        assert_eq!(q, p);
        assert_eq!(t, [0.0, 0.0]);
        // ...and the next reading counts from the new reference.
        let (q, _) = o.update([-40_000 + 100, 30_000 + 100], 4.0);
        assert!((q[1] - p[1] - 100.0 * metres_per_step()).abs() < 1e-3);
    }

    #[test]
    fn matrices_and_images() {
        let m = matrix_msg(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        assert_eq!(m.layout.dim[0].label, "set");
        assert_eq!((m.layout.dim[0].size, m.layout.dim[0].stride), (2, 6));
        assert_eq!(m.layout.dim[1].label, "antigen");
        assert_eq!((m.layout.dim[1].size, m.layout.dim[1].stride), (3, 3));
        assert!(matrix_msg(1, 1, &[f64::NAN]).is_none());
        assert!(matrix_msg(1, 1, &[1e300]).is_none());
        assert!(matrix_msg(1, 2, &[1.0]).is_none());
        let img = CameraImage {
            width: 2,
            height: 1,
            rgb: vec![[1, 2, 3], [4, 5, 6]],
        };
        let i = image_msg(&img, Time::default());
        assert_eq!((i.width, i.height, i.step), (2, 1, 6));
        assert_eq!(i.data, vec![1, 2, 3, 4, 5, 6]);
        let ci = camera_info_msg(15, 3, 0.3, Time::default());
        let f = 7.5 / 0.15f64.tan();
        assert!((ci.k[0] - f).abs() < 1e-9 && ci.k[2] == 7.5 && ci.k[5] == 1.5);
        let tf = static_transforms([0.03, 0.03], Time::default());
        assert_eq!(tf.transforms.len(), 9);
        assert_eq!(tf.transforms[8].child_frame_id, "camera");
    }
}

/// The ROS 2 message types the node publishes and subscribes, written from the field lists
/// of the standard interface packages (`builtin_interfaces`, `std_msgs`, `geometry_msgs`,
/// `sensor_msgs`, `nav_msgs`, `tf2_msgs`, `diagnostic_msgs`, `rosgraph_msgs`).
///
/// The DDS wire form is CDR of the fields in declaration order: a struct is its fields one
/// after the other, a `string` a length-prefixed NUL-terminated byte string, an unbounded
/// sequence (`T[]`) a `u32` count then the elements, a fixed array (`T[N]`) just the N
/// elements. serde's derived `Serialize` with RustDDS's CDR serializer gives exactly that,
/// so the field order below must stay the definitions' order. The one exception: serde has
/// no impls for arrays longer than 32, so the 6 × 6 covariances are [`Covariance`].
pub mod msg {
    use serde::{Deserialize, Serialize};

    /// `builtin_interfaces/Time`: seconds and nanoseconds since the epoch of the clock in use
    /// (the Unix epoch on a robot, the simulation's start on the simulator).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Time {
        /// Whole seconds.
        pub sec: i32,
        /// Nanoseconds, 0..1e9.
        pub nanosec: u32,
    }

    impl Time {
        /// From ns since the clock's epoch (seconds saturate at `i32::MAX`, year 2038).
        pub fn from_ns(ns: u64) -> Time {
            Time {
                sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
                nanosec: (ns % 1_000_000_000) as u32,
            }
        }

        /// Seconds as a float.
        pub fn as_secs_f64(&self) -> f64 {
            f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
        }
    }

    /// `std_msgs/Header`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Header {
        /// When the data was taken.
        pub stamp: Time,
        /// The coordinate frame the data is in.
        pub frame_id: String,
    }

    /// `geometry_msgs/Vector3`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Vector3 {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
    }

    /// `geometry_msgs/Point` (same layout as [`Vector3`]).
    pub type Point = Vector3;

    /// `geometry_msgs/Quaternion`.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct Quaternion {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
        /// w.
        pub w: f64,
    }

    impl Default for Quaternion {
        fn default() -> Self {
            Quaternion::yaw(0.0)
        }
    }

    impl Quaternion {
        /// A rotation by `yaw` rad about z.
        pub fn yaw(yaw: f64) -> Quaternion {
            Quaternion {
                x: 0.0,
                y: 0.0,
                z: (yaw / 2.0).sin(),
                w: (yaw / 2.0).cos(),
            }
        }
    }

    /// `geometry_msgs/Pose`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Pose {
        /// Position, m.
        pub position: Point,
        /// Orientation.
        pub orientation: Quaternion,
    }

    /// A row-major 6 × 6 covariance (`float64[36]`; x, y, z, rotation about x, y, z).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Covariance(pub [f64; 36]);

    impl Default for Covariance {
        fn default() -> Self {
            Covariance([0.0; 36])
        }
    }

    impl Covariance {
        /// A diagonal covariance.
        pub fn diagonal(d: [f64; 6]) -> Covariance {
            let mut c = [0.0; 36];
            for (i, v) in d.into_iter().enumerate() {
                c[i * 7] = v;
            }
            Covariance(c)
        }
    }

    impl Serialize for Covariance {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeTuple;
            let mut t = s.serialize_tuple(36)?;
            for v in &self.0 {
                t.serialize_element(v)?;
            }
            t.end()
        }
    }

    impl<'de> Deserialize<'de> for Covariance {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct V;
            impl<'de> serde::de::Visitor<'de> for V {
                type Value = Covariance;
                fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                    f.write_str("36 numbers")
                }
                fn visit_seq<A: serde::de::SeqAccess<'de>>(
                    self,
                    mut a: A,
                ) -> Result<Covariance, A::Error> {
                    let mut c = [0.0; 36];
                    for (i, slot) in c.iter_mut().enumerate() {
                        *slot = a
                            .next_element()?
                            .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                    }
                    Ok(Covariance(c))
                }
            }
            d.deserialize_tuple(36, V)
        }
    }

    /// `geometry_msgs/PoseWithCovariance`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct PoseWithCovariance {
        /// The pose.
        pub pose: Pose,
        /// Its uncertainty.
        pub covariance: Covariance,
    }

    /// `geometry_msgs/Twist`: linear (m/s) and angular (rad/s) velocity.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Twist {
        /// Linear velocity, m/s.
        pub linear: Vector3,
        /// Angular velocity, rad/s.
        pub angular: Vector3,
    }

    /// `geometry_msgs/TwistWithCovariance`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct TwistWithCovariance {
        /// The twist.
        pub twist: Twist,
        /// Its uncertainty.
        pub covariance: Covariance,
    }

    /// `nav_msgs/Odometry`: the pose in `header.frame_id`, the twist in `child_frame_id`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Odometry {
        /// Stamp and the pose's frame (`odom`).
        pub header: Header,
        /// The twist's frame (`base_link`).
        pub child_frame_id: String,
        /// Pose estimate.
        pub pose: PoseWithCovariance,
        /// Velocity estimate.
        pub twist: TwistWithCovariance,
    }

    /// `geometry_msgs/Transform`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Transform {
        /// Translation, m.
        pub translation: Vector3,
        /// Rotation.
        pub rotation: Quaternion,
    }

    /// `geometry_msgs/TransformStamped`: `child_frame_id` expressed in `header.frame_id`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct TransformStamped {
        /// Stamp and parent frame.
        pub header: Header,
        /// Child frame.
        pub child_frame_id: String,
        /// The child's pose in the parent.
        pub transform: Transform,
    }

    /// `tf2_msgs/TFMessage`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct TfMessage {
        /// The transforms.
        pub transforms: Vec<TransformStamped>,
    }

    /// `sensor_msgs/Range` radiation type: ultrasound.
    pub const RANGE_ULTRASOUND: u8 = 0;
    /// `sensor_msgs/Range` radiation type: infrared.
    pub const RANGE_INFRARED: u8 = 1;

    /// `sensor_msgs/Range`: one distance along the frame's x axis (REP-117: +inf = nothing
    /// detected within `max_range`, -inf = closer than `min_range`).
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Range {
        /// Stamp and the sensor frame.
        pub header: Header,
        /// [`RANGE_INFRARED`] or [`RANGE_ULTRASOUND`].
        pub radiation_type: u8,
        /// Arc of the detection cone, rad.
        pub field_of_view: f32,
        /// Shortest measurable distance, m.
        pub min_range: f32,
        /// Longest measurable distance, m.
        pub max_range: f32,
        /// The distance, m.
        pub range: f32,
    }

    /// `sensor_msgs/Illuminance` (the field is lux in the definition; see docs/ros2.md for the
    /// e-puck's uncalibrated units).
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Illuminance {
        /// Stamp and the sensor frame.
        pub header: Header,
        /// The reading.
        pub illuminance: f64,
        /// Its variance (0: unknown).
        pub variance: f64,
    }

    /// `sensor_msgs/Image`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Image {
        /// Capture stamp and the camera's optical frame.
        pub header: Header,
        /// Rows.
        pub height: u32,
        /// Columns.
        pub width: u32,
        /// Pixel encoding (`rgb8`).
        pub encoding: String,
        /// 1 when multi-byte values are big-endian.
        pub is_bigendian: u8,
        /// Bytes per row.
        pub step: u32,
        /// `step × height` bytes.
        pub data: Vec<u8>,
    }

    /// `sensor_msgs/RegionOfInterest`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct RegionOfInterest {
        /// Leftmost pixel.
        pub x_offset: u32,
        /// Topmost pixel.
        pub y_offset: u32,
        /// Rows (0: full resolution).
        pub height: u32,
        /// Columns (0: full resolution).
        pub width: u32,
        /// Whether a rectified subwindow is meant.
        pub do_rectify: bool,
    }

    /// `sensor_msgs/CameraInfo`: calibration of the camera that took the matching image.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct CameraInfo {
        /// Stamp and the optical frame (as the image's).
        pub header: Header,
        /// Image rows.
        pub height: u32,
        /// Image columns.
        pub width: u32,
        /// `plumb_bob` etc.
        pub distortion_model: String,
        /// Distortion parameters.
        pub d: Vec<f64>,
        /// Intrinsic matrix, row-major 3 × 3.
        pub k: [f64; 9],
        /// Rectification rotation, row-major 3 × 3.
        pub r: [f64; 9],
        /// Projection matrix, row-major 3 × 4.
        pub p: [f64; 12],
        /// Horizontal binning.
        pub binning_x: u32,
        /// Vertical binning.
        pub binning_y: u32,
        /// Region of interest.
        pub roi: RegionOfInterest,
    }

    /// `std_msgs/Int32`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Int32 {
        /// The value.
        pub data: i32,
    }

    /// `std_msgs/String`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct StringMsg {
        /// The text.
        pub data: String,
    }

    /// `std_msgs/MultiArrayDimension`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct MultiArrayDimension {
        /// Name of the dimension.
        pub label: String,
        /// Number of elements along it.
        pub size: u32,
        /// Elements spanned by one step of the dimension above it (the first dimension's stride
        /// is the whole array).
        pub stride: u32,
    }

    /// `std_msgs/MultiArrayLayout`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct MultiArrayLayout {
        /// Outermost dimension first.
        pub dim: Vec<MultiArrayDimension>,
        /// Padding elements before the data.
        pub data_offset: u32,
    }

    /// `std_msgs/Float32MultiArray`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Float32MultiArray {
        /// How `data` is laid out.
        pub layout: MultiArrayLayout,
        /// The values.
        pub data: Vec<f32>,
    }

    /// `diagnostic_msgs/KeyValue`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct KeyValue {
        /// Key.
        pub key: String,
        /// Value.
        pub value: String,
    }

    /// `diagnostic_msgs/DiagnosticStatus` level OK.
    pub const DIAG_OK: u8 = 0;
    /// `diagnostic_msgs/DiagnosticStatus` level WARN.
    pub const DIAG_WARN: u8 = 1;

    /// `diagnostic_msgs/DiagnosticStatus`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct DiagnosticStatus {
        /// [`DIAG_OK`], [`DIAG_WARN`], ERROR (2) or STALE (3).
        pub level: u8,
        /// What is being reported on.
        pub name: String,
        /// A one-line summary.
        pub message: String,
        /// Which device.
        pub hardware_id: String,
        /// The figures.
        pub values: Vec<KeyValue>,
    }

    /// `diagnostic_msgs/DiagnosticArray`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct DiagnosticArray {
        /// Stamp (no frame).
        pub header: Header,
        /// One status per component.
        pub status: Vec<DiagnosticStatus>,
    }

    /// `rosgraph_msgs/Clock`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Clock {
        /// The current simulated time.
        pub clock: Time,
    }
}
