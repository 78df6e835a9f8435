//! Two processes through a real pseudo-terminal: `epuckd --port <path>` against
//! `epuckd virtual-robot --listen pty:<path>`, in real time; SIGTERM ends the daemon with
//! exit code 0 after a stop.

mod daemon_support;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_epuckd");

use daemon_support::{Reaper, wait_for};

fn lines(p: &Path) -> usize {
    std::fs::read_to_string(p).map_or(0, |s| s.lines().count())
}

#[test]
fn daemon_drives_the_virtual_robot_over_a_pty() {
    let dir = tempfile::tempdir().unwrap();
    let pty = dir.path().join("epuck");
    let seeds = dir.path().join("seeds.json");
    let telemetry = dir.path().join("telemetry.jsonl");
    let state = dir.path().join("state.json");
    daemon_support::write_seeds(&seeds, 7);

    let (robot, _) = daemon_support::pty_robot(dir.path(), &["--world", "pen", "--seed", "3"]);

    let mut daemon = Reaper(
        Command::new(BIN)
            .arg("--port")
            .arg(&pty)
            .arg("--seeds")
            .arg(&seeds)
            .arg("--telemetry")
            .arg(&telemetry)
            .arg("--state")
            .arg(&state)
            .current_dir(dir.path())
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the daemon"),
    );
    // A couple of seconds of 192 ms cycles over the pty.
    // (The session header, then 10 cycle lines.)
    wait_for("11 telemetry lines", Duration::from_secs(60), || {
        lines(&telemetry) >= 11
    });
    let status = Command::new("kill")
        .arg("-TERM")
        .arg(daemon.0.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
    let t0 = Instant::now();
    let exit = loop {
        if let Some(s) = daemon.0.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "daemon did not stop"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut out = String::new();
    daemon
        .0
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    let mut err = String::new();
    daemon
        .0
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(exit.success(), "exit {exit:?}; stderr:\n{err}");
    assert!(
        out.contains("run 1 interrupted:"),
        "stdout:\n{out}\nstderr:\n{err}"
    );
    assert!(out.contains("total: runs=0"), "stdout:\n{out}");
    assert!(err.contains("SIGTERM"), "stderr:\n{err}");
    assert!(
        err.contains("Version"),
        "the firmware string was logged: {err}"
    );
    // Every telemetry line is complete JSON; the state was saved on exit.
    let text = std::fs::read_to_string(&telemetry).unwrap();
    for (i, l) in text.lines().enumerate() {
        let v: serde_json::Value = serde_json::from_str(l).expect("a JSON line");
        if i == 0 {
            // The session header (docs/telemetry.md), with the firmware banner.
            assert_eq!(v["kind"], "session");
            assert!(v["firmware"].as_str().unwrap().contains("Version"));
        } else {
            assert!(v["kind"] == "cycle" || v["kind"] == "run");
        }
    }
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap();
    assert_eq!(st["runs_completed"], 0);
    assert!(st["controller"]["counters"]["readings"].as_u64().unwrap() >= 10);
    drop(robot);
}
