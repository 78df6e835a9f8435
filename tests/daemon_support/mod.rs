//! Shared helpers of the daemon tests: a seeds file built through the learning core's API.
#![allow(dead_code)]

use std::path::Path;
use std::process::Child;
use std::time::Duration;

use epuckd::antibody::{Antibody, AntibodyLimits, AntibodyType, Direction, LimitsKind};
use epuckd::antigen::AntigenScheme;
use epuckd::seeds::{FORMAT, SeedAntibody, SeedSet, SeedsFile};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A plausible seeds file (five sets, Table 1 antigens, §6.4 STL limits): for each antigen a
/// behaviour of a sensible type — wander when nothing is seen, track the target when it is,
/// turn away from obstacles, spin away from collisions — with attributes drawn within the
/// limits, so the sets differ. Stands in for the GA's output in tests.
///
/// (No reverse turns: the STL reverse speeds 300–400 lie outside Table 2's 500–800, which
/// the core's state restore checks against.)
pub fn plausible_seeds(rng_seed: u64) -> SeedsFile {
    use AntibodyType::*;
    let limits = AntibodyLimits::stl();
    let mut rng = ChaCha8Rng::seed_from_u64(rng_seed);
    // antigen → (type, direction): 0 unseen, 1 seen, 2-4 near right/rear/left,
    // 5-7 collision right/rear/left (Table 1).
    let plan: [(AntibodyType, Option<Direction>); 8] = [
        (WanderBoth, None),
        (TrackMarkers, None),
        (ForwardTurn, Some(Direction::L)),
        (WanderSingle, Some(Direction::L)),
        (ForwardTurn, Some(Direction::R)),
        (StaticTurn, Some(Direction::L)),
        (WanderBoth, None),
        (StaticTurn, Some(Direction::R)),
    ];
    let sets = (0..5u32)
        .map(|i| SeedSet {
            t: 250.0 + 40.0 * f64::from(i),
            c: 5 + 3 * i,
            antibodies: plan
                .iter()
                .enumerate()
                .map(|(j, &(u, d))| {
                    let mut ab = Antibody::random_of_type(u, &limits, &mut rng);
                    if ab.d.is_some() {
                        ab.d = d;
                    }
                    Some(SeedAntibody {
                        antigen: j as u8,
                        antibody: ab,
                        e: 20.0 + 5.0 * f64::from(i) + j as f64,
                    })
                })
                .collect(),
        })
        .collect();
    SeedsFile {
        format: FORMAT.into(),
        antigens: AntigenScheme::Eight,
        world: "world1".into(),
        limits: LimitsKind::Stl,
        rng_seed,
        generations: 0,
        knobs: serde_json::json!({ "source": "tests/daemon_support plausible_seeds" }),
        attempts: Vec::new(),
        sets,
    }
}

/// Write [`plausible_seeds`] to `path`.
pub fn write_seeds(path: &Path, rng_seed: u64) {
    plausible_seeds(rng_seed).save(path).expect("write seeds");
}

use epuck_sim::Body;
use epuckd::daemon::{LinkFault, RobotIo};
use epuckd::frame::{CameraImage, SensorFrame, SensorRequest, WheelCommand};
use tokio::time::Instant;

/// The robot without a wire: reads and drives a [`Body`] directly, advancing it by the
/// (tokio) time elapsed since the previous call — the virtual robot's link-time rule
/// (`epuckd::virtual_robot`) without the bytes.
pub struct DirectIo<B> {
    pub body: B,
    last: Instant,
    pub commands: Vec<WheelCommand>,
}

impl<B: Body> DirectIo<B> {
    pub fn new(body: B) -> Self {
        DirectIo {
            body,
            last: Instant::now(),
            commands: Vec::new(),
        }
    }

    fn catch_up(&mut self) {
        let now = Instant::now();
        let dt = now - self.last;
        if !dt.is_zero() {
            self.body.advance(dt);
        }
        self.last = now;
    }
}

impl<B: Body> RobotIo for DirectIo<B> {
    async fn sense(&mut self, req: SensorRequest) -> Result<SensorFrame, LinkFault> {
        self.catch_up();
        let mut f = SensorFrame::default();
        if req.proximity {
            f.proximity = self.body.proximity();
        }
        if req.camera {
            let px = self.body.camera(15, 3, 0.3);
            f.image = Some(CameraImage {
                width: 15,
                height: 3,
                rgb: px
                    .iter()
                    .map(|&p| CameraImage::rgb565_to_rgb888((p >> 8) as u8, p as u8))
                    .collect(),
            });
        }
        Ok(f)
    }
    async fn actuate(&mut self, cmd: WheelCommand) -> Result<(), LinkFault> {
        self.catch_up();
        self.body.set_wheel_speeds(cmd.left, cmd.right);
        self.commands.push(cmd);
        Ok(())
    }
    async fn reconnect(&mut self) -> Result<(), LinkFault> {
        self.actuate(WheelCommand::STOP).await
    }
    async fn close(&mut self) -> Result<(), LinkFault> {
        self.actuate(WheelCommand::STOP).await
    }
}

/// Kills a child process when the test ends, however it ends.
pub struct Reaper(pub Child);

impl Drop for Reaper {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Poll `ok` every 50 ms until it holds; fail the test naming `what` after `limit`.
pub fn wait_for(what: &str, limit: Duration, mut ok: impl FnMut() -> bool) {
    let t0 = std::time::Instant::now();
    while !ok() {
        assert!(t0.elapsed() < limit, "gave up waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A virtual robot (`epuckd virtual-robot`) on a pseudo-terminal at `dir/epuck`, started with
/// `args` after `--listen pty:…`, once its pty link exists. Killed when the [`Reaper`] drops.
pub fn pty_robot(dir: &Path, args: &[&str]) -> (Reaper, std::path::PathBuf) {
    let pty = dir.join("epuck");
    let robot = Reaper(
        std::process::Command::new(env!("CARGO_BIN_EXE_epuckd"))
            .args(["virtual-robot", "--listen"])
            .arg(format!("pty:{}", pty.display()))
            .args(args)
            .env("RUST_LOG", "warn")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("start the virtual robot"),
    );
    wait_for("the pty symlink", Duration::from_secs(30), || pty.exists());
    (robot, pty)
}
