//! The built `epuckd` binary: bad input exits ≠ 0 with one line naming the problem.

mod daemon_support;

use std::path::Path;
use std::process::{Command, Output};

fn epuckd(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_epuckd"))
        .args(args)
        .current_dir(dir)
        .env("RUST_LOG", "off")
        .output()
        .expect("run epuckd")
}

/// Exit code ≠ 0 and exactly one line on stderr, which contains every `needle`.
fn assert_one_line_error(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "expected failure, got {:?}",
        out.status
    );
    assert_eq!(stderr.trim_end().lines().count(), 1, "stderr: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "{n:?} not in {stderr:?}");
    }
}

#[test]
fn bad_seeds_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let seeds = dir.path().join("seeds.json");
    daemon_support::write_seeds(&seeds, 1);
    // An out-of-limit speed in set 2, antigen 5.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&seeds).unwrap()).unwrap();
    v["sets"][2]["antibodies"][5]["S"] = serde_json::json!(9999);
    std::fs::write(&seeds, v.to_string()).unwrap();
    let out = epuckd(dir.path(), &["--transport", "sim", "--seeds", "seeds.json"]);
    assert_one_line_error(&out, &["seeds.json", "sets[2].antibodies[5]", "9999"]);

    // Truncated.
    std::fs::write(&seeds, "{\"format\": \"epuckd-seeds/1\", \"sets\": [").unwrap();
    let out = epuckd(dir.path(), &["--transport", "sim", "--seeds", "seeds.json"]);
    assert_one_line_error(&out, &["seeds.json"]);

    // Missing.
    let out = epuckd(dir.path(), &["--transport", "sim", "--seeds", "nope.json"]);
    assert_one_line_error(&out, &["nope.json"]);
}

#[test]
fn bad_state_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    daemon_support::write_seeds(&dir.path().join("seeds.json"), 1);
    std::fs::write(dir.path().join("state.json"), "{\"format\": 3}").unwrap();
    let out = epuckd(
        dir.path(),
        &[
            "--transport",
            "sim",
            "--seeds",
            "seeds.json",
            "--state",
            "state.json",
        ],
    );
    assert_one_line_error(&out, &["state.json"]);
}

#[test]
fn unknown_config_key_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("bad.toml");
    std::fs::write(&cfg, "[daemon]\ntransport = \"sim\"\nperid_ms = 192\n").unwrap();
    let out = epuckd(dir.path(), &["--config", cfg.to_str().unwrap()]);
    assert_one_line_error(&out, &["bad.toml:3:1", "daemon.perid_ms", "unknown field"]);
}

#[test]
fn wrong_config_type_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("bad.toml");
    std::fs::write(
        &cfg,
        "[daemon]\ntransport = \"sim\"\nmax_collisions = \"many\"\n",
    )
    .unwrap();
    let out = epuckd(dir.path(), &["--config", cfg.to_str().unwrap()]);
    assert_one_line_error(&out, &["bad.toml:3:", "daemon.max_collisions"]);
}

#[test]
fn invalid_config_value_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("bad.toml");
    std::fs::write(&cfg, "[daemon]\ntransport = \"sim\"\nperiod_ms = 0\n").unwrap();
    let out = epuckd(dir.path(), &["--config", cfg.to_str().unwrap()]);
    assert_one_line_error(&out, &["bad.toml", "daemon.period_ms", "0 is outside"]);
}

/// A bad `[sim]` value (the simulator's knobs) is refused at start like any other knob: one
/// line naming the file, `sim.key = value` and the allowed interval.
#[test]
fn invalid_sim_value_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("bad.toml");
    for (sim, want) in [
        (
            "camera_range = -1.0",
            "sim.camera_range = -1 is outside its allowed interval (0, ∞)",
        ),
        (
            "speed_limit = 0",
            "sim.speed_limit = 0 is outside its allowed interval [1, 1100]",
        ),
        (
            "ir_rays = 0",
            "sim.ir_rays = 0 is outside its allowed interval [1, 255]",
        ),
        (
            "camera_height = nan",
            "sim.camera_height = NaN must be a finite number",
        ),
    ] {
        std::fs::write(
            &cfg,
            format!("[daemon]\ntransport = \"sim\"\n[sim]\n{sim}\n"),
        )
        .unwrap();
        let out = epuckd(dir.path(), &["--config", cfg.to_str().unwrap()]);
        assert_one_line_error(&out, &["bad.toml", want]);
    }
}

#[test]
fn missing_config_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = epuckd(dir.path(), &["--config", "nope.toml", "--transport", "sim"]);
    assert_one_line_error(&out, &["nope.toml"]);
}

#[test]
fn no_robot_is_explained() {
    let dir = tempfile::tempdir().unwrap();
    let out = epuckd(dir.path(), &[]);
    assert_one_line_error(&out, &["--port", "--transport sim"]);
}

#[test]
fn bad_speed_on_the_command_line_names_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let out = epuckd(dir.path(), &["--transport", "sim", "--speed", "-3"]);
    assert_one_line_error(&out, &["--speed", "-3"]);
    let out = epuckd(dir.path(), &["--port", "/dev/null", "--fast"]);
    assert_one_line_error(&out, &["--fast", "sim"]);
}

#[test]
fn shipped_config_documents_the_daemon_defaults() {
    let text = include_str!("../config/epuckd.toml");
    let cfg: epuckd::config::Config = toml::from_str(text).expect("config/epuckd.toml parses");
    assert_eq!(cfg.daemon, epuckd::daemon::DaemonConfig::default());
}

#[test]
fn command_line_overrides_the_file() {
    // The file says sim with 3 runs of the HDC; the command line asks for 1 run: the run
    // count comes from the command line, the rest from the file.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("epuckd.toml");
    std::fs::write(
        &cfg,
        "[daemon]\ntransport = \"sim\"\nsystem = \"hdc\"\nruns = 3\nfast = true\n",
    )
    .unwrap();
    let out = epuckd(
        dir.path(),
        &["--config", cfg.to_str().unwrap(), "--runs", "1"],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        stdout.lines().filter(|l| l.starts_with("run ")).count(),
        1,
        "{stdout}"
    );
    assert!(stdout.contains("total: runs=1"), "{stdout}");
}

/// The README's first command (from a checkout: config/epuckd.toml and the shipped
/// config/seeds.json), in virtual time: one summary line per run, each within the §6.4 caps,
/// then the total. (Whether the shipped seeds find the ball is the GA's business; the SIE
/// finding it is tested in daemon_link.rs.)
#[test]
fn readme_first_command_with_the_shipped_seeds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = epuckd(root, &["--transport", "sim", "--fast", "--runs", "2"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let runs: Vec<&str> = stdout.lines().filter(|l| l.starts_with("run ")).collect();
    assert_eq!(runs.len(), 2, "{stdout}");
    for (i, r) in runs.iter().enumerate() {
        assert!(r.starts_with(&format!("run {} ", i + 1)), "{r}");
        assert!(
            [" found: ", " time_cap: ", " collision_cap: "]
                .iter()
                .any(|o| r.contains(o)),
            "{r}"
        );
    }
    assert!(stdout.contains("total: runs=2 "), "{stdout}");
}

/// Type=notify: READY, watchdog pings from the loop, STATUS with the run summary, STOPPING —
/// received on a stand-in for systemd's notify socket.
#[test]
fn systemd_notifications() {
    use std::os::unix::net::UnixDatagram;
    let dir = tempfile::tempdir().unwrap();
    let sock_path = dir.path().join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(std::time::Duration::from_secs(60)))
        .unwrap();
    // Read as the daemon writes (a full socket queue would block the sender).
    let reader = std::thread::spawn(move || {
        let mut msgs = Vec::new();
        let mut buf = [0u8; 4096];
        while let Ok(n) = sock.recv(&mut buf) {
            let m = String::from_utf8_lossy(&buf[..n]).into_owned();
            let last = m.contains("STOPPING=1");
            msgs.push(m);
            if last {
                break;
            }
        }
        msgs
    });
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_epuckd"))
        .args(["--transport", "sim", "--fast", "--runs", "1"])
        .current_dir(root)
        .env("RUST_LOG", "off")
        .env("NOTIFY_SOCKET", &sock_path)
        .env("WATCHDOG_USEC", "2000000")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let msgs = reader.join().unwrap();
    let all = msgs.join("\n");
    assert!(msgs[0].contains("READY=1"), "{all}");
    assert!(msgs.iter().any(|m| m.contains("WATCHDOG=1")), "{all}");
    assert!(all.contains("STATUS=run 1 "), "{all}");
    assert!(msgs.last().unwrap().contains("STOPPING=1"), "{all}");
}

/// `--state` across a restart with the *shipped* seeds (which contain §6.4 STL reverse turns,
/// S 300–400).
#[test]
fn state_survives_a_restart_with_the_shipped_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("state.json");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let args = [
        "--transport",
        "sim",
        "--fast",
        "--runs",
        "1",
        "--state",
        state.to_str().unwrap(),
    ];
    let first = epuckd(root, &args);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let second = epuckd(root, &args);
    assert!(
        second.status.success(),
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );
    assert!(String::from_utf8_lossy(&second.stdout).starts_with("run 2 "));
}

/// Permanent problems with the robot's endpoint exit with status 1 at once, with one line
/// naming the path or address and what to do (before: retried forever, an endless restart
/// under systemd).
#[test]
fn permanent_link_errors_exit_1_within_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let regular = dir.path().join("not-a-device");
    std::fs::write(&regular, "x").unwrap();
    let regular = regular.to_str().unwrap().to_string();
    daemon_support::write_seeds(&dir.path().join("seeds.json"), 1);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--port", "/does/not/exist"],
            vec!["/does/not/exist", "rfcomm bind"],
        ),
        (
            vec!["--port", "/dev/null"],
            vec!["/dev/null", "not a terminal"],
        ),
        (
            vec!["--port", &regular],
            vec!["not-a-device", "not a serial device"],
        ),
        (
            vec!["--host", "127.0.0.1:99999"],
            vec!["99999", "1..=65535"],
        ),
        (
            vec!["--host", "127.0.0.1", "--robot", "epuck1"],
            vec!["--robot", "epuck2"],
        ),
    ];
    for (args, needles) in cases {
        let t0 = std::time::Instant::now();
        let mut args = args;
        args.extend(["--seeds", "seeds.json"]);
        let out = epuckd(dir.path(), &args);
        let took = t0.elapsed();
        assert_one_line_error(&out, &needles);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        assert!(
            took < std::time::Duration::from_secs(1),
            "{args:?} took {took:?}"
        );
    }
}

/// An unresolvable host exits 1 (the name lookup's own time is not bounded by us).
#[test]
fn an_unresolvable_host_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = epuckd(dir.path(), &["--host", "no-such-robot.invalid"]);
    assert_one_line_error(&out, &["no-such-robot.invalid", "resolve"]);
    assert_eq!(out.status.code(), Some(1));
}

/// A state file the daemon could not save is found at start, not after a whole run.
#[test]
fn an_unwritable_state_path_is_refused_at_start() {
    let dir = tempfile::tempdir().unwrap();
    daemon_support::write_seeds(&dir.path().join("seeds.json"), 1);
    let out = epuckd(
        dir.path(),
        &[
            "--transport",
            "sim",
            "--seeds",
            "seeds.json",
            "--state",
            "no/such/dir/state.json",
        ],
    );
    assert_one_line_error(&out, &["no/such/dir/state.json", "not writable"]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn bad_foxglove_address_is_named() {
    let dir = tempfile::tempdir().unwrap();
    daemon_support::write_seeds(&dir.path().join("seeds.json"), 1);
    let out = epuckd(
        dir.path(),
        &[
            "--transport",
            "sim",
            "--seeds",
            "seeds.json",
            "--foxglove",
            "localhost",
        ],
    );
    assert_one_line_error(&out, &["--foxglove", "localhost", "IP:PORT"]);
}
