//! The telemetry file of the built binary: the session header line and its fields, wall-clock
//! time and pose in every line, run numbers continuing after a restart without a state file,
//! and the heartbeat line in the log.

mod daemon_support;

use std::path::Path;
use std::process::{Command, Output};

fn epuckd(dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["--fast"];
    args.extend_from_slice(extra);
    epuckd_paced(dir, &args)
}

/// The daemon with `extra` flags and no pace of its own (`--fast` or `--speed` in `extra`).
fn epuckd_paced(dir: &Path, extra: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_epuckd"))
        .args(["--config", "epuckd.toml", "--telemetry", "t.jsonl"])
        .args(extra)
        .current_dir(dir)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .output()
        .expect("run epuckd");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn setup(dir: &Path, heartbeat_s: f64) {
    daemon_support::write_seeds(&dir.join("seeds.json"), 3);
    std::fs::write(
        dir.join("epuckd.toml"),
        format!(
            "[daemon]\ntransport = \"sim\"\nseeds = \"seeds.json\"\nmax_run_time_s = 12.0\nheartbeat_s = {heartbeat_s}\n"
        ),
    )
    .unwrap();
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The fields docs/telemetry.md documents for lines of `kind`: the first column of the table
/// under the heading "## `kind`".
fn documented(kind: &str) -> Vec<String> {
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/telemetry.md")).unwrap();
    let heading = format!("## `{kind}`");
    let section = doc
        .split("\n## ")
        .find(|s| format!("## {s}").starts_with(&heading))
        .unwrap_or_else(|| panic!("no section {heading}"));
    let fields: Vec<String> = section
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_owned)
        .collect();
    assert!(fields.len() > 5, "{kind}: {fields:?}");
    fields
}

fn keys(v: &serde_json::Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
    k.sort();
    k
}

/// The line has exactly the documented fields (docs/telemetry.md documents every field).
fn expect_keys(v: &serde_json::Value, fields: &[String]) {
    let mut want = fields.to_vec();
    want.sort();
    assert_eq!(keys(v), want, "{v}");
}

#[test]
fn header_fields_and_run_numbers_continue_after_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    setup(dir.path(), 0.0);
    epuckd(dir.path(), &["--runs", "2"]);
    epuckd(dir.path(), &["--runs", "1"]);
    let l = lines(&dir.path().join("t.jsonl"));
    let (session_fields, cycle_fields, run_fields) = (
        documented("session"),
        documented("cycle"),
        documented("run"),
    );

    let sessions: Vec<&serde_json::Value> = l.iter().filter(|v| v["kind"] == "session").collect();
    assert_eq!(sessions.len(), 2);
    assert_eq!(l[0]["kind"], "session", "the header is the first line");
    for s in &sessions {
        expect_keys(s, &session_fields);
        assert_eq!(s["schema"], epuckd::observe::telemetry::TELEMETRY_SCHEMA);
        assert_eq!(s["robot"], "epuck1");
        assert_eq!(s["link"], "sim:pen");
        assert_eq!(s["system"], "sie");
        assert_eq!(s["seeds_digest"].as_str().unwrap().len(), 16);
        assert_eq!(s["config_digest"].as_str().unwrap().len(), 16);
        assert!(s["start"].as_str().unwrap().ends_with('Z'));
        assert!(
            s["firmware"].is_string(),
            "the virtual e-puck sends a banner"
        );
    }
    assert_eq!(sessions[0]["first_run"], 1);
    assert_eq!(
        sessions[1]["first_run"], 3,
        "no state file, yet run 3 follows runs 1-2"
    );
    // The digest covers the effective configuration, command line included (--runs 2 vs 1);
    // the seeds file is the same.
    assert_ne!(sessions[0]["config_digest"], sessions[1]["config_digest"]);
    assert_eq!(sessions[0]["seeds_digest"], sessions[1]["seeds_digest"]);

    let runs: Vec<u64> = l
        .iter()
        .filter(|v| v["kind"] == "run")
        .map(|v| v["run"].as_u64().unwrap())
        .collect();
    assert_eq!(runs, [1, 2, 3]);
    let mut last_time = String::new();
    for v in &l {
        match v["kind"].as_str().unwrap() {
            "cycle" => {
                expect_keys(v, &cycle_fields);
                let p = &v["pose"];
                assert!(p["x"].is_f64() && p["y"].is_f64() && p["heading"].is_f64());
            }
            "run" => expect_keys(v, &run_fields),
            // Under --fast the session clock follows virtual time, so it may run ahead of
            // the next session's start: time is monotonic within a session.
            "session" => last_time.clear(),
            k => panic!("unknown kind {k}"),
        }
        let t = v
            .get("time")
            .or_else(|| v.get("start"))
            .and_then(|t| t.as_str())
            .unwrap()
            .to_owned();
        // RFC 3339 with milliseconds sorts as text.
        assert!(t >= last_time, "{t} < {last_time}");
        last_time = t;
    }
}

#[test]
fn the_heartbeat_line_appears_with_a_short_interval() {
    let dir = tempfile::tempdir().unwrap();
    // Not under --fast (no heartbeat in virtual time): ten times real time, a beat every 0.2 s.
    setup(dir.path(), 0.2);
    let out = epuckd_paced(dir.path(), &["--speed", "10", "--runs", "1"]);
    let log = String::from_utf8_lossy(&out.stderr);
    let beats: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("heartbeat: run 1,"))
        .collect();
    // A 12 s run (1.2 s of wall time, or shorter when the target is found), a beat every 0.2 s.
    assert!(!beats.is_empty(), "{log}");
    let b = beats[0];
    assert!(b.contains(" INFO "), "{b}");
    for part in [
        "cycles",
        "antigens [",
        "collisions ",
        "α ",
        "β ",
        "difference rate ",
    ] {
        assert!(b.contains(part), "{part:?} not in {b}");
    }
}
