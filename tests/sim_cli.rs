//! `epuckd sim render`: writes a PNG, and bad input fails with one line naming the problem.

use std::process::Command;

fn epuckd() -> Command {
    Command::new(env!("CARGO_BIN_EXE_epuckd"))
}

#[test]
fn render_writes_a_png() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let out = dir.path().join("pen.png");
    let o = epuckd()
        .args([
            "sim",
            "render",
            "--world",
            "pen",
            "--seconds",
            "20",
            "--px-per-m",
            "50",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = std::fs::read(&out).unwrap_or_default();
    assert!(png.starts_with(b"\x89PNG"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("world=pen") && stdout.contains("contacts="),
        "{stdout}"
    );
}

#[test]
fn bad_worlds_fail_with_one_line() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let bad = dir.path().join("bad.toml");
    let text = "name = \"x\"\n[robot]\nat = [0, 0]\n[[walls]]\na = [1, 0]\nb = [1, 1]\nfoo = 1\n";
    std::fs::write(&bad, text).unwrap_or_else(|e| panic!("{e}"));
    for world in [
        bad.to_string_lossy().into_owned(),
        "no-such-world".to_string(),
    ] {
        let o = epuckd()
            .args(["sim", "render", "--world", &world, "--out"])
            .arg(dir.path().join("x.png"))
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(
            err.contains("foo") || err.contains("no-such-world"),
            "{err}"
        );
    }
}

#[test]
fn render_runs_on_the_rapier_backend_and_rejects_unknown_physics() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let out = dir.path().join("pen.png");
    let run = |physics: &str| {
        epuckd()
            .args(["sim", "render", "--world", "pen", "--seconds", "20"])
            .args(["--px-per-m", "50", "--physics", physics, "--out"])
            .arg(&out)
            .output()
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let o = run("rapier");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("physics=rapier"), "{stdout}");
    let o = run("bullet");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("kinematic or rapier"), "{err}");
}

#[test]
fn render_system_draws_a_framed_run_and_needs_seeds_for_seeded_systems() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let seeds = concat!(env!("CARGO_MANIFEST_DIR"), "/config/seeds.json");
    let render = |args: &[&str], out: &std::path::Path| {
        epuckd()
            .args(["sim", "render", "--world", "pen", "--seconds", "30"])
            .args(["--px-per-m", "100"])
            .args(args)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let plain = dir.path().join("plain.png");
    let o = render(&[], &plain);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (args, name) in [
        (vec!["--system", "sie", "--seeds", seeds], "sie"),
        (vec!["--system", "hdc", "--colour", "antigen"], "hdc"),
    ] {
        let out = dir.path().join(format!("{name}.png"));
        let o = render(&args, &out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains(&format!("system={name}")) && stdout.contains("difference_rate="),
            "{stdout}"
        );
        // Framed like the plain world render (axes, scale bar, legend): the same canvas size
        // for the same world and scale.
        let fig = image::open(&out).unwrap_or_else(|e| panic!("{e}"));
        let base = image::open(&plain).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(fig.width(), base.width(), "{name}");
        assert!(fig.height() >= base.height(), "{name}");
    }
    let o = render(&["--system", "srl"], &dir.path().join("x.png"));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--seeds"), "{err}");
}
