//! `epuckd check`: bring-up of one robot before the AIS drives it.
//!
//! Connects through the same [`Session`] the daemon uses (the handshake stops the robot
//! first), then prints the firmware banner and the robot type it implies, reads the IR and
//! ambient sensors N times (per-sensor min / mean / max, stuck-at-0 and saturated sensors
//! flagged), grabs camera frames (the AIS's 15 × 3 colour grid and, with `--large-frame`,
//! the largest frame the robot's image buffer allows) and saves them as PNG beside the
//! blue-test mask and the antigen they would give (the daemon's own
//! [`Perception`](epuckd::antigen::Perception)), measures exchange latency and bytes per
//! control cycle, optionally drives a short forward / back / spin (`--move`) checking the
//! step counters, and reports the battery where the protocol gives it.
//!
//! Exit code 0 when every check passed, 1 with the list of what failed.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, anyhow};
use epuck_sim::{Sim, SimConfig, World};
use image::{Rgb, RgbImage};
use tokio::time::Instant;

use epuckd::antigen::Perception;
use epuckd::config::daemon::Endpoint;
use epuckd::frame::{CameraImage, RobotModel, SensorFrame, SensorRequest, WheelCommand};
use epuckd::link::{LinkConfig, LinkCounters, Session, Transport};
use epuckd::proto::Protocol;
use epuckd::proto::camera::{MODE_GREY, SENSOR_FOV_RAD, SENSOR_WIDTH};
use epuckd::proto::sercom::{EPUCK1_IMAGE_BUFFER, EPUCK2_IMAGE_BUFFER};
use epuckd::virtual_robot::{self, Options, VirtualRobot};

use super::run as runcli;

/// Check the link, sensors and camera of one robot before running the daemon on it.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The config file (same search as the daemon; its [daemon] endpoint and [perception] blue
    /// test are used) and the robot.
    #[command(flatten)]
    pub target: runcli::TargetArgs,
    /// Simulator world (--transport sim only).
    #[arg(long, value_name = "NAME|FILE")]
    pub world: Option<String>,
    /// Simulator seed (--transport sim only).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// IR + ambient reads for the per-sensor statistics.
    #[arg(long, default_value_t = 20, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub samples: u32,
    /// Camera frames (15 × 3 grid) to grab and save.
    #[arg(long, default_value_t = 3, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=100))]
    pub frames: u32,
    /// Also grab the largest frame the robot's image buffer allows.
    #[arg(long)]
    pub large_frame: bool,
    /// Directory for the PNG files (created if missing).
    #[arg(long, default_value = "epuckd-check", value_name = "DIR")]
    pub out: PathBuf,
    /// Drive the robot: 1 s forward, 1 s back, 1 s spin on the spot, checking the step
    /// counters. The robot needs ~10 cm free all round.
    #[arg(long = "move")]
    pub drive: bool,
    /// Test every IR sensor with an obstacle: after the free-space reads, check asks for an
    /// object (a hand, a box) 1–2 cm in front of IR0, IR1, … in turn and waits until that
    /// sensor sees it. A sensor that never does fails the check. Without this flag a
    /// sensor that reads 0 throughout is reported as seeing nothing: the robots report
    /// calibrated readings (the e-puck2 calibrates at boot), 0 in free space.
    #[arg(long)]
    pub expect_obstacle: bool,
    /// With --expect-obstacle: how long to wait for each sensor, s.
    #[arg(long, default_value_t = 15, value_name = "S",
          value_parser = clap::value_parser!(u64).range(1..=600))]
    pub obstacle_timeout_s: u64,
    /// Deadline of one exchange, ms (a Bluetooth link can stall for seconds).
    #[arg(long, default_value_t = 2000, value_name = "MS")]
    pub timeout_ms: u64,
}

/// The paper's control period: the pace of the sensor reads.
const CYCLE: Duration = Duration::from_millis(192);

/// What the checks found.
#[derive(Debug, Default)]
struct Findings {
    failures: Vec<String>,
    warnings: Vec<String>,
}

impl Findings {
    fn fail(&mut self, msg: impl Into<String>) {
        let m = msg.into();
        say(&format!("  FAIL: {m}"));
        self.failures.push(m);
    }
    fn warn(&mut self, msg: impl Into<String>) {
        let m = msg.into();
        say(&format!("  warning: {m}"));
        self.warnings.push(m);
    }
}

/// One line on stdout; a closed stdout is not an error.
fn say(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}").and_then(|()| out.flush());
}

/// The robot generation a `V` banner implies, and what the firmware is.
pub fn implied_model(banner: &str) -> Option<(RobotModel, &'static str)> {
    if banner.contains("WiFi") {
        return Some((RobotModel::Epuck2, "e-puck2 WiFi"));
    }
    let v = banner.split("Version ").nth(1)?;
    if v.starts_with("2.0.0 January 2008") {
        // The e-puck1 BTcom firmware: ASCII only, no advanced sercom.
        return Some((RobotModel::Epuck1, "e-puck1 BTcom (not advanced sercom)"));
    }
    if v.starts_with("1.") {
        return Some((RobotModel::Epuck1, "e-puck1 advanced sercom"));
    }
    if v.starts_with("2.") {
        return Some((RobotModel::Epuck2, "e-puck2 asercom2"));
    }
    None
}

fn model_name(m: RobotModel) -> &'static str {
    match m {
        RobotModel::Epuck1 => "epuck1",
        RobotModel::Epuck2 => "epuck2",
    }
}

/// Per-sensor minimum, mean and maximum over the reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorStats {
    /// Smallest reading.
    pub min: u16,
    /// Mean reading.
    pub mean: f64,
    /// Largest reading.
    pub max: u16,
}

/// Statistics of each of the 8 sensors over `reads` (empty → all zero).
pub fn sensor_stats(reads: &[[u16; 8]]) -> [SensorStats; 8] {
    std::array::from_fn(|i| {
        let v = reads.iter().map(|r| r[i]);
        let n = reads.len().max(1) as f64;
        SensorStats {
            min: v.clone().min().unwrap_or(0),
            mean: v.clone().map(f64::from).sum::<f64>() / n,
            max: v.max().unwrap_or(0),
        }
    })
}

/// The nearest-rank `p` quantile (0..=1) of `xs` (sorted here).
pub fn quantile(xs: &mut [Duration], p: f64) -> Duration {
    if xs.is_empty() {
        return Duration::ZERO;
    }
    xs.sort_unstable();
    let rank = ((p * xs.len() as f64).ceil() as usize).clamp(1, xs.len());
    xs[rank - 1]
}

/// The image (scaled up) over its blue-test mask (white = blue), as one PNG picture.
pub fn picture(img: &CameraImage, perception: &Perception) -> RgbImage {
    let (w, h) = (u32::from(img.width), u32::from(img.height));
    let scale = (480 / w.max(1)).clamp(4, 32);
    let gap = 4;
    let mut out = RgbImage::from_pixel(w * scale, 2 * h * scale + gap, Rgb([128, 128, 128]));
    for y in 0..h {
        for x in 0..w {
            let p = img.pixel(x as u16, y as u16).unwrap_or([0, 0, 0]);
            let m = if perception.is_blue(p) {
                [255, 255, 255]
            } else {
                [0, 0, 0]
            };
            for dy in 0..scale {
                for dx in 0..scale {
                    out.put_pixel(x * scale + dx, y * scale + dy, Rgb(p));
                    out.put_pixel(x * scale + dx, (h + y) * scale + gap + dy, Rgb(m));
                }
            }
        }
    }
    out
}

fn save_png(path: &Path, img: &RgbImage) -> anyhow::Result<()> {
    let png = epuck_sim::render::encode_png(img).context("encoding the PNG")?;
    epuckd::atomic::write(path, &png).with_context(|| format!("{}: writing", path.display()))
}

/// Where the robot is, resolved like the daemon does.
struct Target {
    endpoint: Endpoint,
    model: RobotModel,
    /// The model came from --robot or the config file, not the endpoint's default.
    model_given: bool,
    perception: Perception,
    world: String,
    seed: u64,
    reconnect_min_ms: u64,
    reconnect_max_ms: u64,
}

fn resolve(a: &Args) -> anyhow::Result<Target> {
    let run_args = runcli::Args {
        target: a.target.clone(),
        world: a.world.clone(),
        seed: a.seed,
        ..runcli::Args::default()
    };
    let r = runcli::resolve(&run_args)?;
    let d = &r.config.daemon;
    let endpoint = d.endpoint().map_err(|e| anyhow!("{}", e.message))?;
    Ok(Target {
        model: d.robot_model(&endpoint),
        model_given: d.robot.is_some(),
        endpoint,
        perception: Perception::new(r.config.perception.clone()),
        world: d.world.clone(),
        seed: d.seed,
        reconnect_min_ms: d.reconnect_backoff_min_ms,
        reconnect_max_ms: d.reconnect_backoff_max_ms,
    })
}

/// Entry point of `epuckd check`.
pub fn main(a: Args) -> anyhow::Result<ExitCode> {
    let target = resolve(&a)?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    let findings = rt.block_on(run(&a, &target))?;
    if findings.failures.is_empty() {
        let w = findings.warnings.len();
        say(&if w == 0 {
            "result: OK".to_string()
        } else {
            format!("result: OK ({w} warning{})", if w == 1 { "" } else { "s" })
        });
        Ok(ExitCode::SUCCESS)
    } else {
        say(&format!("result: FAILED: {}", findings.failures.join("; ")));
        Ok(ExitCode::FAILURE)
    }
}

fn link_config(a: &Args, t: &Target) -> LinkConfig {
    LinkConfig {
        exchange_timeout_ms: a.timeout_ms.max(1),
        reconnect_initial_ms: t.reconnect_min_ms,
        reconnect_max_ms: t.reconnect_max_ms,
        // A fault during a check is a finding, not something to wait out.
        reconnect_attempts: 2,
        ..LinkConfig::default()
    }
}

/// The camera settings of the largest square RGB565 frame the robot's image buffer holds
/// (e-puck1: 41 × 41 at zoom 8; e-puck2: 45 × 45 at zoom 4; WiFi: the whole 160 × 120).
fn large_frame_config(base: &LinkConfig, model: RobotModel, protocol: Protocol) -> LinkConfig {
    let (w, h, zoom) = match (protocol, model) {
        (Protocol::Wifi, _) => (
            epuckd::proto::wifi::IMAGE_WIDTH,
            epuckd::proto::wifi::IMAGE_HEIGHT,
            0u16,
        ),
        (Protocol::Sercom, RobotModel::Epuck1) => {
            let side = (((EPUCK1_IMAGE_BUFFER - 3) / 2) as f64).sqrt() as u16;
            (side, side, 8u16)
        }
        (Protocol::Sercom, RobotModel::Epuck2) => {
            let side = ((EPUCK2_IMAGE_BUFFER / 2) as f64).sqrt() as u16;
            (side, side, 4)
        }
    };
    let fov = if zoom == 0 {
        SENSOR_FOV_RAD
    } else {
        f32::from(w) * f32::from(zoom) / f32::from(SENSOR_WIDTH) * SENSOR_FOV_RAD
    };
    LinkConfig {
        camera_width: w,
        camera_height: h,
        camera_fov_rad: fov.min(SENSOR_FOV_RAD),
        ..base.clone()
    }
}

/// Open a session to the target (for `--transport sim`, a fresh virtual robot each time).
async fn open(
    t: &Target,
    link: &LinkConfig,
    sim: &Option<virtual_robot::SharedRobot<Sim>>,
) -> Result<Session, epuckd::link::LinkError> {
    match &t.endpoint {
        Endpoint::Serial(p) => {
            Session::open(
                Transport::serial(p.clone()),
                t.model,
                Protocol::Sercom,
                link,
            )
            .await
        }
        Endpoint::Tcp(addr) => {
            Session::open(Transport::tcp(addr.clone()), t.model, Protocol::Wifi, link).await
        }
        Endpoint::Sim => {
            let robot = sim.clone().ok_or(epuckd::link::LinkError::Eof)?;
            let c = virtual_robot::loopback(robot, |s| s);
            Session::open(c, t.model, Protocol::Sercom, link).await
        }
    }
}

fn no_answer_hint(t: &Target) -> &'static str {
    match (&t.endpoint, t.model) {
        (Endpoint::Tcp(_), _) => {
            "is the e-puck2 on, its selector on 15 (WiFi) and the address the one it shows?"
        }
        (_, RobotModel::Epuck1) => {
            "is the e-puck1 switched on with the selector on 3 (advanced sercom), paired and bound (docs/bringup.md)?"
        }
        (_, RobotModel::Epuck2) => {
            "is the e-puck2 switched on with the selector on 3 (Bluetooth) or 8 (USB) (docs/bringup.md)?"
        }
    }
}

async fn run(a: &Args, t: &Target) -> anyhow::Result<Findings> {
    let mut f = Findings::default();
    let link = link_config(a, t);
    let protocol = match t.endpoint {
        Endpoint::Tcp(_) => Protocol::Wifi,
        _ => Protocol::Sercom,
    };
    let sim = match t.endpoint {
        Endpoint::Sim => {
            let world = World::load(&t.world).map_err(|e| anyhow!("--world {}: {e}", t.world))?;
            let cfg = SimConfig {
                speed_limit: t.model.speed_limit(),
                record_trajectory: false,
                ..SimConfig::default()
            };
            let body = Sim::with_config(&world, t.seed, cfg);
            Some(virtual_robot::shared(VirtualRobot::new(
                body,
                t.model,
                Protocol::Sercom,
                Options::default(),
            )))
        }
        _ => None,
    };
    say(&format!(
        "epuckd check: {} as {} ({protocol})",
        t.endpoint,
        model_name(t.model)
    ));

    // 1. Connect: drain, V probe, camera, stop.
    let t0 = Instant::now();
    let mut s = match open(t, &link, &sim).await {
        Ok(s) => s,
        // The session refuses a robot of the other generation (its `V` banner) and a camera
        // that cannot give the colour grid: its message names the problem and the fix.
        Err(e @ epuckd::link::LinkError::WrongRobot(_)) => {
            say("link");
            f.fail(format!("wrong robot or camera on {}: {e}", t.endpoint));
            return Ok(f);
        }
        Err(e) => {
            say("link");
            f.fail(format!(
                "the robot did not answer on {}: {e}; {}",
                t.endpoint,
                no_answer_hint(t)
            ));
            return Ok(f);
        }
    };
    say(&format!(
        "link: connected and stopped in {:.2} s",
        t0.elapsed().as_secs_f64()
    ));

    // 2. Banner and robot type.
    let banner = s.firmware().unwrap_or("").to_string();
    say(&format!("firmware: {banner}"));
    match implied_model(&banner) {
        Some((m, what)) => {
            say(&format!("robot type: {what} ({})", model_name(m)));
            if what.contains("BTcom") {
                f.fail(
                    "the BTcom firmware answers only ASCII; flash the GCtronic standard firmware (advanced sercom, selector 3)",
                );
            }
            if m != t.model {
                let why = if t.model_given {
                    format!("--robot {}", model_name(t.model))
                } else {
                    format!("the default for this link is {}", model_name(t.model))
                };
                f.fail(format!(
                    "robot type: the banner says {}, but {why}; use --robot {} (here and for the daemon)",
                    model_name(m),
                    model_name(m)
                ));
                let _ = s.close().await;
                return Ok(f);
            }
        }
        None => f.warn(format!(
            "robot type: the banner {banner:?} names no known firmware; checking as {}",
            model_name(t.model)
        )),
    }

    // 3. Camera setting.
    let g = s.camera_geometry();
    say(&format!("camera: {g}"));
    if g.mode == MODE_GREY {
        f.fail(
            "camera: the robot gives greyscale only (it answered I with mode 0 to J,1,...); the AIS's blue test needs colour",
        );
    }

    let mut latencies = Vec::new();
    let result = async {
        sensors(&mut s, a, &mut f, &mut latencies).await?;
        camera(&mut s, a, t, &mut f, &mut latencies).await?;
        cycle_bytes(&mut s, &mut f).await?;
        battery(&mut s, &mut f).await?;
        if a.drive {
            drive(&mut s, &mut f).await?;
        } else {
            say("move: skipped (--move drives 1 s forward, 1 s back and 1 s spin)");
        }
        Ok::<(), epuckd::link::LinkError>(())
    };
    let r = tokio::select! {
        r = result => Some(r),
        _ = tokio::signal::ctrl_c() => None,
    };
    match r {
        Some(Ok(())) => {}
        Some(Err(e)) => f.fail(format!("link: {e}")),
        None => f.fail("interrupted (Ctrl-C); the robot is being stopped"),
    }
    let c = s.counters();
    say(&format!(
        "latency: p50 {:.1} ms, p99 {:.1} ms over {} exchanges",
        quantile(&mut latencies, 0.5).as_secs_f64() * 1e3,
        quantile(&mut latencies, 0.99).as_secs_f64() * 1e3,
        latencies.len()
    ));
    if c.timeouts + c.garbage + c.reconnects > 0 {
        f.fail(format!(
            "link faults: {} timeouts, {} garbage replies, {} reconnects",
            c.timeouts, c.garbage, c.reconnects
        ));
    }
    if let Err(e) = s.close().await {
        f.fail(format!("stop at the end: {e}"));
    }

    if a.large_frame && f.failures.is_empty() {
        let big = large_frame_config(&link, t.model, protocol);
        // The serial reader thread of the first session may still hold the port a moment.
        let mut reopened = open(t, &big, &sim).await;
        for _ in 0..10 {
            match reopened {
                Err(epuckd::link::LinkError::Connect { .. }) => {
                    tokio::time::sleep(Duration::from_millis(200)).await;
                    reopened = open(t, &big, &sim).await;
                }
                _ => break,
            }
        }
        match reopened {
            Ok(mut s) => {
                match s.sense(SensorRequest::PROXIMITY_CAMERA).await {
                    Ok(frame) => save_frame(&frame, a, t, "large", &mut f),
                    Err(e) => f.fail(format!("large frame: {e}")),
                }
                if let Err(e) = s.close().await {
                    f.fail(format!("stop at the end: {e}"));
                }
            }
            Err(e) => f.fail(format!("large frame: reconnecting: {e}")),
        }
    }
    Ok(f)
}

async fn timed(
    s: &mut Session,
    req: SensorRequest,
    latencies: &mut Vec<Duration>,
) -> Result<SensorFrame, epuckd::link::LinkError> {
    let t0 = Instant::now();
    let frame = s.sense(req).await?;
    latencies.push(t0.elapsed());
    Ok(frame)
}

async fn sensors(
    s: &mut Session,
    a: &Args,
    f: &mut Findings,
    latencies: &mut Vec<Duration>,
) -> Result<(), epuckd::link::LinkError> {
    let req = SensorRequest {
        proximity: true,
        ambient: true,
        camera: false,
        steps: true,
    };
    let (mut prox, mut amb) = (Vec::new(), Vec::new());
    // At the daemon's pace (192 ms), so that the readings are independent samples.
    let mut tick = tokio::time::interval(CYCLE);
    for _ in 0..a.samples {
        tick.tick().await;
        let frame = timed(s, req, latencies).await?;
        prox.push(frame.proximity);
        if let Some(am) = frame.ambient {
            amb.push(am);
        }
    }
    say(&format!(
        "proximity: {} reads, one per {} ms (0 = nothing near .. 4095 = touching)",
        prox.len(),
        CYCLE.as_millis()
    ));
    for (i, st) in sensor_stats(&prox).iter().enumerate() {
        let flag = if st.max == 0 {
            // Calibrated readings: 0 is free space on a healthy robot, and a dead sensor
            // reads the same. Only an obstacle tells them apart (--expect-obstacle).
            "  <- nothing near (0 in free space; --expect-obstacle tests the sensor)"
        } else if st.min >= 4095 {
            f.failures.push(format!(
                "IR{i} reads 4095 every time (saturated: blinded, or the robot is touching something)"
            ));
            "  <- saturated"
        } else if st.min == st.max && prox.len() >= 5 {
            f.warnings.push(format!(
                "IR{i} reads {} every time: a live sensor is noisy (stuck?)",
                st.min
            ));
            "  <- constant"
        } else {
            ""
        };
        say(&format!(
            "  IR{i}: min {:4} mean {:7.1} max {:4}{flag}",
            st.min, st.mean, st.max
        ));
    }
    if a.expect_obstacle {
        let free: Vec<u16> = sensor_stats(&prox).iter().map(|st| st.max).collect();
        obstacles(s, a, &free, f, latencies).await?;
    }
    if amb.is_empty() {
        say("ambient: not reported on this link");
    } else {
        say(&format!(
            "ambient: {} reads (0 = bright .. 4095 = dark)",
            amb.len()
        ));
        for (i, st) in sensor_stats(&amb).iter().enumerate() {
            let flag = if st.max == 0 {
                f.failures
                    .push(format!("ambient {i} reads 0 every time (stuck at 0)"));
                "  <- stuck at 0"
            } else {
                ""
            };
            say(&format!(
                "  a{i}: min {:4} mean {:7.1} max {:4}{flag}",
                st.min, st.mean, st.max
            ));
        }
    }
    Ok(())
}

/// How far above its free-space maximum a sensor must read to count as seeing the obstacle.
const OBSTACLE_RISE: u16 = 200;

/// `--expect-obstacle`: each sensor in turn must rise [`OBSTACLE_RISE`] above its
/// free-space maximum within the timeout while the user holds an object in front of it.
async fn obstacles(
    s: &mut Session,
    a: &Args,
    free: &[u16],
    f: &mut Findings,
    latencies: &mut Vec<Duration>,
) -> Result<(), epuckd::link::LinkError> {
    let req = SensorRequest {
        proximity: true,
        ambient: false,
        camera: false,
        steps: false,
    };
    let wait = Duration::from_secs(a.obstacle_timeout_s);
    let mut tick = tokio::time::interval(CYCLE);
    for (i, &base) in free.iter().enumerate() {
        let want = base.saturating_add(OBSTACLE_RISE);
        say(&format!(
            "obstacle: hold an object 1-2 cm in front of IR{i} (waiting up to {} s for a reading >= {want})",
            wait.as_secs()
        ));
        let end = tokio::time::Instant::now() + wait;
        let mut best = 0u16;
        loop {
            tick.tick().await;
            let v = timed(s, req, latencies).await?.proximity[i];
            best = best.max(v);
            if v >= want {
                say(&format!("  IR{i}: sees it ({v})"));
                break;
            }
            if tokio::time::Instant::now() >= end {
                say(&format!(
                    "  IR{i}: never reached {want} (best {best})  <- dead?"
                ));
                f.failures.push(format!(
                    "IR{i} did not see the obstacle within {} s (best {best}, free space {base}): a dead sensor?",
                    wait.as_secs()
                ));
                break;
            }
        }
    }
    Ok(())
}

fn save_frame(frame: &SensorFrame, a: &Args, t: &Target, name: &str, f: &mut Findings) {
    let Some(img) = &frame.image else {
        f.fail(format!("camera {name}: no image in the reply"));
        return;
    };
    let percept = t.perception.classify(frame);
    let view = t.perception.find_target(img);
    let path = a.out.join(format!("camera-{name}.png"));
    let saved = std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: creating", a.out.display()))
        .and_then(|()| save_png(&path, &picture(img, &t.perception)));
    let blob = match view.centroid {
        Some(c) => format!("largest blob {} px at column {c:.1}", view.blob_px),
        None => "no blob".into(),
    };
    say(&format!(
        "  {name}: {}x{}, {} blue px, {blob} -> antigen {} ({}); {}",
        img.width,
        img.height,
        view.blue_px,
        percept.antigen,
        percept.kind,
        match &saved {
            Ok(()) => format!("saved {}", path.display()),
            Err(e) => format!("not saved: {e:#}"),
        }
    ));
    if let Err(e) = saved {
        f.fail(format!("camera {name}: {e:#}"));
    }
}

async fn camera(
    s: &mut Session,
    a: &Args,
    t: &Target,
    f: &mut Findings,
    latencies: &mut Vec<Duration>,
) -> Result<(), epuckd::link::LinkError> {
    say(&format!(
        "camera frames (the AIS's grid; PNG: the image over its blue-test mask) in {}:",
        a.out.display()
    ));
    for i in 1..=a.frames {
        let frame = timed(s, SensorRequest::PROXIMITY_CAMERA, latencies).await?;
        save_frame(&frame, a, t, &i.to_string(), f);
    }
    Ok(())
}

/// Bytes of one AIS control cycle: proximity + camera in, one wheel command out (the second
/// of two cycles: the first also sets the LEDs).
async fn cycle_bytes(s: &mut Session, f: &mut Findings) -> Result<(), epuckd::link::LinkError> {
    let mut before: LinkCounters = s.counters();
    for _ in 0..2 {
        before = s.counters();
        s.sense(SensorRequest::PROXIMITY_CAMERA).await?;
        s.actuate(WheelCommand::STOP).await?;
    }
    let after = s.counters();
    let (out, inn) = (
        after.bytes_out - before.bytes_out,
        after.bytes_in - before.bytes_in,
    );
    say(&format!(
        "bytes per cycle: {out} out / {inn} in (proximity + camera, one wheel command)"
    ));
    if out == 0 || inn == 0 {
        f.fail("bytes per cycle: nothing exchanged");
    }
    Ok(())
}

async fn battery(s: &mut Session, f: &mut Findings) -> Result<(), epuckd::link::LinkError> {
    if s.model() == RobotModel::Epuck1 {
        say("battery: not reported by the e-puck1 protocol (its red LED lights when low)");
        return Ok(());
    }
    let frame = s.sense(SensorRequest::PROXIMITY).await?;
    match frame.epuck2 {
        Some(x) => {
            let v = f64::from(x.battery_raw) / 819.2;
            say(&format!(
                "battery: raw {} ≈ {v:.2} V; selector {}",
                x.battery_raw, x.selector
            ));
            if v < 3.5 {
                f.warn(format!(
                    "battery low ({v:.2} V): charge it before long runs"
                ));
            }
        }
        None => say("battery: not reported on this link"),
    }
    Ok(())
}

/// The expected step-counter change for `speed` steps/s over `secs` — within 40 % and of the
/// right sign.
fn steps_ok(delta: i64, speed: i16, secs: f64) -> bool {
    let want = f64::from(speed) * secs;
    let got = delta as f64;
    got.signum() == want.signum() && (got - want).abs() <= 0.4 * want.abs()
}

async fn drive(s: &mut Session, f: &mut Findings) -> Result<(), epuckd::link::LinkError> {
    say("move: WARNING: the robot drives now (1 s forward, 1 s back, 1 s spin; Ctrl-C stops it)");
    const V: i16 = 200;
    let steps_req = SensorRequest {
        proximity: true,
        ambient: false,
        camera: false,
        steps: true,
    };
    for (name, l, r) in [("forward", V, V), ("back", -V, -V), ("spin", V, -V)] {
        let start = s.sense(steps_req).await?.steps.unwrap_or([0, 0]);
        let t0 = Instant::now();
        s.actuate(WheelCommand::speeds(l, r)).await?;
        tokio::time::sleep(Duration::from_secs(1)).await;
        s.actuate(WheelCommand::STOP).await?;
        let secs = t0.elapsed().as_secs_f64();
        let end = s.sense(steps_req).await?.steps.unwrap_or([0, 0]);
        let d = [end[0] - start[0], end[1] - start[1]];
        let ok = steps_ok(d[0], l, secs) && steps_ok(d[1], r, secs);
        say(&format!(
            "  {name}: {l}/{r} steps/s for {secs:.2} s: steps moved {}/{} (expected ≈ {:.0}/{:.0}){}",
            d[0],
            d[1],
            f64::from(l) * secs,
            f64::from(r) * secs,
            if ok { "" } else { "  <- wrong" }
        ));
        if !ok {
            f.fail(format!(
                "move {name}: the step counters moved {}/{}, expected about {:.0}/{:.0}",
                d[0],
                d[1],
                f64::from(l) * secs,
                f64::from(r) * secs
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn banners() {
        let m = |b| implied_model(b).map(|x| x.0);
        assert_eq!(
            m("v,Version 1.2.2 August 2008 GCtronic / HW version: x"),
            Some(RobotModel::Epuck1)
        );
        assert_eq!(
            m("v,Version 2.0 January 2018 GCtronic"),
            Some(RobotModel::Epuck2)
        );
        assert_eq!(m("v,Version 2.0.0 January 2008"), Some(RobotModel::Epuck1));
        assert_eq!(m("e-puck2 WiFi (TCP)"), Some(RobotModel::Epuck2));
        assert_eq!(m("hello"), None);
    }

    #[test]
    fn stats_and_quantiles() {
        let mut reads = vec![[0u16; 8]; 3];
        reads[0][1] = 10;
        reads[1][1] = 20;
        reads[2][1] = 60;
        let s = sensor_stats(&reads);
        assert_eq!((s[1].min, s[1].max), (10, 60));
        assert!((s[1].mean - 30.0).abs() < 1e-9);
        assert_eq!((s[0].min, s[0].max), (0, 0));
        let mut xs: Vec<Duration> = (1..=100).rev().map(Duration::from_millis).collect();
        assert_eq!(quantile(&mut xs, 0.5), Duration::from_millis(50));
        assert_eq!(quantile(&mut xs, 0.99), Duration::from_millis(99));
        assert_eq!(quantile(&mut [], 0.5), Duration::ZERO);
    }

    #[test]
    fn step_tolerance() {
        assert!(steps_ok(200, 200, 1.0));
        assert!(steps_ok(-190, -200, 1.0));
        assert!(!steps_ok(0, 200, 1.0));
        assert!(!steps_ok(-200, 200, 1.0));
        assert!(!steps_ok(400, 200, 1.0));
    }

    #[test]
    fn large_frames_fit_the_buffers() {
        let base = LinkConfig::default();
        let c = large_frame_config(&base, RobotModel::Epuck1, Protocol::Sercom);
        assert_eq!((c.camera_width, c.camera_height), (41, 41));
        let bytes = 2 * usize::from(c.camera_width) * usize::from(c.camera_height);
        assert!(bytes <= EPUCK1_IMAGE_BUFFER - 3);
        c.validate().unwrap();
        let c = large_frame_config(&base, RobotModel::Epuck2, Protocol::Sercom);
        assert_eq!((c.camera_width, c.camera_height), (45, 45));
        c.validate().unwrap();
        let c = large_frame_config(&base, RobotModel::Epuck2, Protocol::Wifi);
        assert_eq!((c.camera_width, c.camera_height), (160, 120));
        c.validate().unwrap();
    }
}
