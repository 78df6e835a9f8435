//! `epuckd check` against the virtual robot in a second process, over a real
//! pseudo-terminal and over TCP: a healthy robot exits 0; a robot that does not answer, the
//! wrong `--robot` and a greyscale-only camera exit 1 with a message naming the problem.

mod daemon_support;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_epuckd");

use daemon_support::Reaper;

/// A virtual robot on a pty at `dir/epuck` in the pen, with extra flags.
fn pty_robot(dir: &Path, extra: &[&str]) -> (Reaper, std::path::PathBuf) {
    let mut args = vec!["--world", "pen", "--seed", "3"];
    args.extend_from_slice(extra);
    daemon_support::pty_robot(dir, &args)
}

fn check(dir: &Path, args: &[&str]) -> (Output, String) {
    let out = Command::new(BIN)
        .arg("check")
        .args(["--samples", "5", "--frames", "1", "--timeout-ms", "1000"])
        .args(args)
        .current_dir(dir)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run epuckd check");
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out, text)
}

#[test]
fn healthy_robot_over_a_pty_passes() {
    let dir = tempfile::tempdir().unwrap();
    let (_robot, pty) = pty_robot(dir.path(), &[]);
    let (out, text) = check(
        dir.path(),
        &["--port", pty.to_str().unwrap(), "--large-frame"],
    );
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("Version 1.2.2"), "{text}");
    assert!(text.contains("e-puck1 advanced sercom"), "{text}");
    assert!(text.contains("IR7: min"), "{text}");
    assert!(text.contains("a7: min"), "{text}");
    assert!(text.contains("8 out / 109 in"), "{text}");
    assert!(text.contains("latency: p50"), "{text}");
    assert!(text.contains("result: OK"), "{text}");
    for png in ["camera-1.png", "camera-large.png"] {
        let p = dir.path().join("epuckd-check").join(png);
        let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(img.width() > 0);
    }
}

#[test]
fn healthy_epuck2_over_tcp_passes_and_reports_the_battery() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(BIN)
        .args([
            "virtual-robot",
            "--robot",
            "epuck2",
            "--listen",
            "tcp:127.0.0.1:0",
            "--world",
            "pen",
        ])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start the virtual robot");
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let _robot = Reaper(child);
    let addr = first
        .trim()
        .rsplit("tcp:")
        .next()
        .expect("the robot's address")
        .to_string();
    let (out, text) = check(dir.path(), &["--host", &addr, "--move"]);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("e-puck2 WiFi"), "{text}");
    assert!(text.contains("battery: raw 3400"), "{text}");
    assert!(text.contains("spin: 200/-200"), "{text}");
}

#[test]
fn a_robot_that_does_not_answer_fails() {
    let dir = tempfile::tempdir().unwrap();
    // Every byte lost: the robot is there (the device opens) but never answers.
    let (_robot, pty) = pty_robot(dir.path(), &["--drop-rate", "1"]);
    let (out, text) = check(dir.path(), &["--port", pty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("did not answer"), "{text}");
    assert!(text.contains("selector"), "{text}");

    // A TCP peer that accepts and says nothing.
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap().to_string();
    let (out, text) = check(dir.path(), &["--host", &addr]);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("did not answer"), "{text}");
    drop(l);
}

#[test]
fn the_wrong_robot_type_fails_with_a_hint() {
    let dir = tempfile::tempdir().unwrap();
    let (_robot, pty) = pty_robot(dir.path(), &[]);
    let (out, text) = check(
        dir.path(),
        &["--port", pty.to_str().unwrap(), "--robot", "epuck2"],
    );
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains("which is an e-puck1") && text.contains("use --robot epuck1"),
        "{text}"
    );
}

#[test]
fn a_greyscale_camera_fails() {
    let dir = tempfile::tempdir().unwrap();
    let (_robot, pty) = pty_robot(dir.path(), &["--grey-camera"]);
    let (out, text) = check(dir.path(), &["--port", pty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains("greyscale") && text.contains("cannot deliver the configured grid"),
        "{text}"
    );
}

#[test]
fn the_simulator_drives_and_counts_steps() {
    let dir = tempfile::tempdir().unwrap();
    let (out, text) = check(dir.path(), &["--transport", "sim", "--move"]);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("forward: 200/200"), "{text}");
    assert!(text.contains("back: -200/-200"), "{text}");
}

#[test]
fn expect_obstacle_fails_a_sensor_that_never_sees_one() {
    // The pen's robot starts in free space and nobody holds an obstacle: IR0 is reported.
    let dir = tempfile::tempdir().unwrap();
    let (out, text) = check(
        dir.path(),
        &[
            "--transport",
            "sim",
            "--world",
            "pen",
            "--expect-obstacle",
            "--obstacle-timeout-s",
            "1",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains("hold an object 1-2 cm in front of IR0"),
        "{text}"
    );
    assert!(
        text.contains("IR0 did not see the obstacle within 1 s"),
        "{text}"
    );
}
