//! `epuckd evolve` for newcomers: STL-only worlds are refused with an explanation, and Ctrl-C
//! says how to continue with `--resume`.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_epuckd");

#[test]
fn stl_worlds_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    for world in ["world3", "world4", "pen"] {
        let out = Command::new(BIN)
            .args(["evolve", "--world", world, "--out", "s.json"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{world}: {err}");
        assert!(
            err.contains(&format!("--world {world}: no finish line")),
            "{err}"
        );
        assert!(err.contains("world1, world2"), "{err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(!dir.path().join("s.json").exists());
    }
}

#[test]
fn ctrl_c_tells_how_to_resume() {
    let dir = tempfile::tempdir().unwrap();
    let child = Command::new(BIN)
        .args([
            "evolve",
            "--world",
            "world1",
            "--populations",
            "2",
            "--size",
            "4",
            "--out",
            "s.json",
        ])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let cp = dir.path().join("s.json.checkpoint.json");
    let t0 = Instant::now();
    while !cp.exists() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint");
        std::thread::sleep(Duration::from_millis(50));
    }
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // Either interrupted (130, with the resume command) or it had just finished (0).
    if out.status.code() == Some(130) {
        assert!(err.contains("s.json.checkpoint.json"), "{err}");
        assert!(err.contains("--out s.json --resume"), "{err}");
    } else {
        assert_eq!(out.status.code(), Some(0), "{err}");
    }
}
