//! The ROS 2 options at the command line: bad input is one clear line and exit status 1,
//! before any robot (or DDS socket) is touched. Runs with and without the `ros2` feature.

use std::process::Command;

fn epuckd(args: &[&str], env: &[(&str, &str)]) -> (Option<i32>, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_epuckd"));
    c.args(args).env("RUST_LOG", "error");
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().expect("run epuckd");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn teleop_without_ros2_is_refused() {
    let (code, err) = epuckd(
        &["--transport", "sim", "--system", "teleop", "--runs", "1"],
        &[],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("--system teleop") && err.contains("--ros2"),
        "{err}"
    );
}

#[test]
fn a_bad_namespace_is_refused() {
    for ns in ["epuck1", "/a//b", "/1robot", "/robot-1"] {
        let (code, err) = epuckd(
            &[
                "--transport",
                "sim",
                "--ros2",
                "--ros-namespace",
                ns,
                "--runs",
                "1",
            ],
            &[],
        );
        assert_eq!(code, Some(1), "{ns}: {err}");
        assert!(err.contains("--ros-namespace"), "{ns}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{ns}: {err}");
    }
}

#[cfg(not(feature = "ros2"))]
#[test]
fn ros2_without_the_feature_says_how_to_build_it() {
    let (code, err) = epuckd(&["--transport", "sim", "--ros2", "--runs", "1"], &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("--features ros2"), "{err}");
}

#[cfg(feature = "ros2")]
#[test]
fn a_bad_domain_id_is_refused() {
    let (code, err) = epuckd(
        &["--transport", "sim", "--ros2", "--runs", "1"],
        &[("ROS_DOMAIN_ID", "300")],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("ROS_DOMAIN_ID"), "{err}");
}
