//! The tools' command lines for newcomers: `bench --help`, and `experiments run` refusing to
//! write into a directory that already holds results.

use std::process::Command;

#[test]
fn bench_help_lists_the_benchmarks() {
    let out = Command::new(env!("CARGO_BIN_EXE_bench"))
        .arg("--help")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    for b in ["ais", "sim", "link", "loop", "all"] {
        assert!(text.contains(&format!("\n  {b} ")), "{b} missing:\n{text}");
    }
}

#[test]
fn experiments_refuse_a_non_empty_out_without_force() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("report.md"), "an earlier run").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_experiments"))
        .args(["run", "--only", "stl", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("not empty") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("report.md")).unwrap(),
        "an earlier run"
    );
}
