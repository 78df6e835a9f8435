//! The installed binary works from anywhere: copied into a temporary prefix (as
//! `cargo install --path . --root PREFIX` would put it, without a second release build) and
//! started from `/`, it finds its built-in config and the shipped seeds embedded in it.

use std::path::Path;
use std::process::{Command, Output};
use std::sync::Mutex;

const BIN: &str = env!("CARGO_BIN_EXE_epuckd");

/// Held while a binary is copied and while a child is forked. Without it a test's fork can
/// inherit the write descriptor of another test's copy in progress, and that test's exec of
/// its fresh copy then fails with ETXTBSY ("Text file busy") until the forked child has
/// exec'd: a race the parallel tests of this file lost about once in 30 runs.
static FORK: Mutex<()> = Mutex::new(());

fn install(prefix: &Path) -> std::path::PathBuf {
    let bin = prefix.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let dst = bin.join("epuckd");
    let _fork = FORK.lock().unwrap_or_else(|e| e.into_inner());
    std::fs::copy(BIN, &dst).expect("copy the binary into the prefix");
    dst
}

/// `cmd.output()`, forked under [`FORK`] (the wait is outside it).
fn output(cmd: &mut Command) -> Output {
    let child = {
        let _fork = FORK.lock().unwrap_or_else(|e| e.into_inner());
        cmd.stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("start the binary")
    };
    child.wait_with_output().expect("wait for the binary")
}

#[test]
fn installed_binary_runs_the_simulator_from_the_root_directory() {
    let prefix = tempfile::tempdir().unwrap();
    let epuckd = install(prefix.path());
    let out = output(
        Command::new(&epuckd)
            .args(["--transport", "sim", "--runs", "1", "--fast"])
            .current_dir("/")
            .env_remove("RUST_LOG"),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(stdout.lines().any(|l| l.starts_with("run 1 ")), "{stdout}");
    assert!(stdout.contains("total: runs=1 "), "{stdout}");
}

#[test]
fn installed_binary_checks_the_virtual_robot_from_the_root_directory() {
    let prefix = tempfile::tempdir().unwrap();
    let epuckd = install(prefix.path());
    let pngs = prefix.path().join("check");
    let out = output(
        Command::new(&epuckd)
            .args([
                "check",
                "--transport",
                "sim",
                "--samples",
                "2",
                "--frames",
                "1",
            ])
            .arg("--out")
            .arg(&pngs)
            .current_dir("/"),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(pngs.join("camera-1.png").is_file());
}

#[test]
fn version_names_the_revision() {
    let out = output(Command::new(BIN).arg("--version"));
    let v = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    let line = v.trim();
    assert!(
        line.starts_with(&format!("epuckd {} (", env!("CARGO_PKG_VERSION"))),
        "{line}"
    );
    // Either a git revision or the fallback when built outside a checkout.
    assert!(
        line.contains("(git ") || line.contains("(no git revision)"),
        "{line}"
    );
}

#[test]
fn the_embedded_config_and_seeds_are_the_shipped_files() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = epuckd::config::Config::builtin().expect("the built-in config parses");
    assert_eq!(cfg, epuckd::config::Config::default());
    assert_eq!(
        epuckd::config::SHIPPED_TOML,
        std::fs::read_to_string(root.join("config/epuckd.toml")).unwrap()
    );
    let builtin = epuckd::seeds::SeedsFile::load(Path::new(epuckd::seeds::BUILTIN)).unwrap();
    let file = epuckd::seeds::SeedsFile::load(&root.join("config/seeds.json")).unwrap();
    assert_eq!(builtin, file);
    assert_eq!(cfg.daemon.seeds, Path::new(epuckd::seeds::BUILTIN));
}
