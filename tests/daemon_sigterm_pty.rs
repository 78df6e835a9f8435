//! The acceptance test of "the robot always stops" (docs/safety.md): `epuckd --port PTY` as
//! a real process against a robot end in this process that records every byte arriving on
//! the pseudo-terminal's master — where the bytes leave the daemon. SIGTERM at 100 phases
//! of the 192 ms cycle, with a robot that answers 40 ms late (so that many signals land in
//! the middle of an exchange), and a quarter of the runs killed while the daemon reconnects
//! after the robot's pty went away. Every time, the last command on the wire is a complete,
//! terminated stop, the robot's parser is outside any batch or line, its wheels stand still,
//! and the daemon exits 0 well within a second or so.
//!
//! Ten daemons run at a time (each is a separate process with its own pty), so the 100 runs
//! take about as long as ten sequential ones.

mod daemon_support;
mod link_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use epuckd::frame::RobotModel;
use epuckd::link::serial::Pty;
use epuckd::virtual_robot::SercomFirmware;
use link_support::{RobotEnd, Wire, WireLog, lock, stop_is_first, stop_is_last};
use tokio::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_epuckd");
const RUNS: usize = 100;
const PARALLEL: usize = 10;
const PERIOD: Duration = Duration::from_millis(192);
/// Reconnect runs: the kill comes this long after the pty was replaced, spread over
/// `RECONNECT_FROM`..+1.5 s (backoff sleep, open, stop, drain, `V`, camera set-up).
const RECONNECT_SPAN: Duration = Duration::from_millis(1500);
/// The old pty's master is closed within the bridge's 20 ms poll of the swap; a stop the
/// daemon writes before that goes down the dying link (as on a Bluetooth link that drops
/// with a stop in flight) and proves nothing either way.
const RECONNECT_FROM: Duration = Duration::from_millis(30);

#[derive(Debug)]
struct RunResult {
    k: usize,
    reconnect: bool,
    /// Time from the start of the last request before the signal to the signal.
    phase: Option<Duration>,
    mid_exchange: bool,
    exit_after: Duration,
    problem: Option<String>,
}

fn serve(
    pty_stream: epuckd::link::serial::SerialStream,
    fw: Arc<Mutex<SercomFirmware>>,
) -> (WireLog, tokio::task::JoinHandle<()>) {
    let log = WireLog::default();
    let l = log.clone();
    let end = RobotEnd {
        reply_delay: Duration::from_millis(40),
        ..RobotEnd::epuck1()
    };
    let h = tokio::spawn(async move {
        let _ = end.serve(pty_stream, link_support::body(), fw, l).await;
    });
    (log, h)
}

async fn one_run(k: usize, dir: PathBuf, seeds: PathBuf) -> RunResult {
    let reconnect = k % 4 == 3;
    let path = dir.join(format!("epuck{k}"));
    let fw = Arc::new(Mutex::new(SercomFirmware::new(RobotModel::Epuck1)));
    let (pty, stream) = Pty::create(&path).expect("create a pty");
    let (log, robot) = serve(stream, fw.clone());
    let err_path = dir.join(format!("stderr{k}.txt"));
    let mut daemon = link_support::Child(
        Command::new(BIN)
            .arg("--port")
            .arg(&path)
            .arg("--seeds")
            .arg(&seeds)
            .args(["--robot", "epuck1"])
            .current_dir(&dir)
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&err_path).unwrap())
            .spawn()
            .expect("start the daemon"),
    );
    let fail = |problem: String| RunResult {
        k,
        reconnect,
        phase: None,
        mid_exchange: false,
        exit_after: Duration::ZERO,
        problem: Some(problem),
    };
    // The first sensor request: the loop is running.
    let t0 = Instant::now();
    let first = loop {
        if let Some(&t) = lock(&log).requests.first() {
            break t;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            return fail("no sensor request within 60 s".into());
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    };
    let (kill_at, logs, _guards) = if reconnect {
        // The robot's pty goes away after two cycles; a new one takes its place at once.
        tokio::time::sleep_until(first + PERIOD * 2 + Duration::from_millis(50)).await;
        let (pty2, stream2) = Pty::create(&path).expect("replace the pty");
        let swapped = Instant::now();
        robot.abort();
        drop(pty);
        let (log2, robot2) = serve(stream2, fw.clone());
        let delay = RECONNECT_SPAN.mul_f64((k / 4) as f64 / (RUNS / 4) as f64);
        (
            swapped + RECONNECT_FROM + delay,
            vec![log, log2],
            (Some(pty2), robot2),
        )
    } else {
        let phase = PERIOD.mul_f64(k as f64 / RUNS as f64);
        (first + PERIOD * 2 + phase, vec![log], (Some(pty), robot))
    };
    tokio::time::sleep_until(kill_at).await;
    let signalled = Instant::now();
    let status = Command::new("kill")
        .arg("-TERM")
        .arg(daemon.0.id().to_string())
        .status()
        .expect("run kill");
    assert!(status.success());
    let exit = loop {
        if let Some(s) = daemon.0.try_wait().unwrap() {
            break s;
        }
        if signalled.elapsed() > Duration::from_secs(10) {
            return fail("the daemon did not exit within 10 s of SIGTERM".into());
        }
        tokio::time::sleep(Duration::from_millis(2)).await;
    };
    let exit_after = signalled.elapsed();
    // Let the last bytes cross the pty to the robot end.
    tokio::time::sleep(Duration::from_millis(150)).await;
    let stderr = std::fs::read_to_string(&err_path).unwrap_or_default();
    let mut problem = None;
    if !exit.success() {
        problem = Some(format!("exit {exit:?}"));
    }
    if !stderr.contains("final stop on the wire") {
        problem.get_or_insert("no 'final stop on the wire' in the log".to_string());
    }
    // The connection that saw bytes last must end with the stop.
    let last = logs
        .iter()
        .rev()
        .find(|l| !lock(l).received.is_empty())
        .expect("some bytes");
    let bytes = lock(last).bytes();
    if let Err(e) = stop_is_last(RobotModel::Epuck1, &bytes) {
        problem.get_or_insert(e);
    }
    for (i, l) in logs.iter().enumerate() {
        let b = lock(l).bytes();
        if !b.is_empty()
            && let Err(e) = stop_is_first(RobotModel::Epuck1, &b)
        {
            problem.get_or_insert(format!("connection {i}: {e}"));
        }
    }
    let speeds = fw.lock().unwrap().speeds();
    if speeds != [0, 0] {
        problem.get_or_insert(format!("the robot drives on at {speeds:?}"));
    }
    if let Some(p) = problem.as_mut() {
        p.push_str(&format!("\nstderr:\n{stderr}"));
    }
    let w: &Wire = &lock(&logs[0]);
    let last_req = w.requests.iter().rev().find(|&&r| r <= signalled).copied();
    let last_reply = w.replied.iter().rev().find(|&&r| r <= signalled).copied();
    RunResult {
        k,
        reconnect,
        phase: last_req.map(|r| signalled - r),
        mid_exchange: !reconnect && last_req.is_some_and(|q| last_reply.is_none_or(|p| p < q)),
        exit_after,
        problem,
    }
}

fn seeds(dir: &Path) -> PathBuf {
    let p = dir.join("seeds.json");
    daemon_support::write_seeds(&p, 7);
    p
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_at_100_phases_leaves_a_complete_stop_last_on_the_pty() {
    let dir = tempfile::tempdir().unwrap();
    let seeds = seeds(dir.path());
    let permits = Arc::new(tokio::sync::Semaphore::new(PARALLEL));
    let mut runs = Vec::new();
    for k in 0..RUNS {
        let permits = permits.clone();
        let (d, s) = (dir.path().to_path_buf(), seeds.clone());
        runs.push(tokio::spawn(async move {
            let _p = permits.acquire_owned().await.unwrap();
            one_run(k, d, s).await
        }));
    }
    let mut results = Vec::new();
    for r in runs {
        results.push(r.await.expect("a run panicked"));
    }
    let bad: Vec<String> = results
        .iter()
        .filter_map(|r| {
            r.problem
                .as_ref()
                .map(|p| format!("run {} (reconnect: {}): {p}", r.k, r.reconnect))
        })
        .collect();
    let mid = results.iter().filter(|r| r.mid_exchange).count();
    let reconnects = results.iter().filter(|r| r.reconnect).count();
    let bins: std::collections::BTreeSet<u128> = results
        .iter()
        .filter(|r| !r.reconnect)
        .filter_map(|r| r.phase.map(|p| p.as_millis() % PERIOD.as_millis() / 8))
        .collect();
    let max_exit = results.iter().map(|r| r.exit_after).max().unwrap();
    println!(
        "runs={RUNS} failures={} mid_exchange={mid} during_reconnect={reconnects} \
         phase_bins_8ms={}/24 max_exit_after_sigterm_ms={}",
        bad.len(),
        bins.len(),
        max_exit.as_millis()
    );
    assert!(
        bad.is_empty(),
        "{} of {RUNS} runs failed:\n{}",
        bad.len(),
        bad.join("\n\n")
    );
    // The signals really were spread over the cycle and hit exchanges in flight.
    assert!(mid >= 5, "only {mid} signals landed mid-exchange");
    assert!(
        bins.len() >= 12,
        "phases cover only {} of 24 8-ms bins",
        bins.len()
    );
    assert!(
        max_exit < Duration::from_secs(3),
        "an exit took {max_exit:?} after SIGTERM"
    );
}

/// `--robot epuck2` against an e-puck1: the `V` banner says which robot it is, and the
/// daemon exits 1 with the hint instead of looping on "bad image header".
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn wrong_robot_for_the_protocol_exits_1_with_a_hint() {
    let dir = tempfile::tempdir().unwrap();
    let seeds = seeds(dir.path());
    let path = dir.path().join("epuck");
    let fw = Arc::new(Mutex::new(SercomFirmware::new(RobotModel::Epuck1)));
    let (_pty, stream) = Pty::create(&path).unwrap();
    let (_log, _robot) = serve(stream, fw);
    let out = tokio::task::spawn_blocking(move || {
        Command::new(BIN)
            .arg("--port")
            .arg(&path)
            .arg("--seeds")
            .arg(&seeds)
            .args(["--robot", "epuck2"])
            .env("RUST_LOG", "off")
            .output()
            .unwrap()
    })
    .await
    .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--robot epuck1"), "{stderr}");
}
