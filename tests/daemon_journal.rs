//! Under systemd (`JOURNAL_STREAM` set) every log line carries its syslog priority for
//! journald: a link fault is logged at warning priority (`<4>`), so `journalctl -p warning`
//! finds it; every event is one line with a priority prefix.

mod daemon_support;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_epuckd");

use daemon_support::{Reaper, wait_for};

#[test]
fn a_link_fault_reaches_the_journal_at_warning_priority() {
    let dir = tempfile::tempdir().unwrap();
    let pty = dir.path().join("epuck");
    // The robot's link drops every 1.5 s (the pty is replaced).
    let (_robot, _) =
        daemon_support::pty_robot(dir.path(), &["--world", "pen", "--disconnect-every", "1.5"]);

    let mut daemon = Reaper(
        Command::new(BIN)
            .arg("--port")
            .arg(&pty)
            .current_dir(dir.path())
            .env("JOURNAL_STREAM", "8:12345")
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the daemon"),
    );
    let lines = Arc::new(Mutex::new(Vec::<String>::new()));
    let sink = lines.clone();
    let stderr = daemon.0.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        for l in BufReader::new(stderr).lines().map_while(Result::ok) {
            sink.lock().unwrap().push(l);
        }
    });
    wait_for(
        "a link fault at warning priority",
        Duration::from_secs(60),
        || {
            lines
                .lock()
                .unwrap()
                .iter()
                .any(|l| l.starts_with("<4>link fault"))
        },
    );
    let status = Command::new("kill")
        .arg("-TERM")
        .arg(daemon.0.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
    let _ = daemon.0.wait();
    reader.join().unwrap();
    let lines = lines.lock().unwrap();
    let text = lines.join("\n");
    for l in lines.iter() {
        assert!(
            ["<3>", "<4>", "<6>", "<7>"]
                .iter()
                .any(|p| l.starts_with(p)),
            "a line without a journal priority: {l:?}\n{text}"
        );
        assert!(
            !l.contains("Epuck1"),
            "Debug formatting reached the log: {l}"
        );
    }
    // One line per event: the robot's answer is logged once per connection, by the daemon.
    assert_eq!(
        lines
            .iter()
            .filter(|l| l.contains("robot answered"))
            .count(),
        1,
        "{text}"
    );
    // ... and a recovered fault is one warning, not a warning plus the session's own lines.
    assert!(!text.contains("reconnected"), "{text}");
    assert!(!text.contains("recovering"), "{text}");
    assert!(text.contains("<6>SIGTERM: stopping"), "{text}");
}
