//! The ROS 2 node against an independent DDS implementation: `tests/ros2/cyclone_check.py`
//! (Eclipse Cyclone DDS's Python binding, ROS 2 types declared as IDL) subscribes to the
//! topics of `epuckd --transport sim --ros2`, drives it in `--system teleop` over
//! `cmd_vel`, and checks the fields.
//!
//! Everything runs inside a fresh network namespace with only the loopback interface
//! (`unshare -n`, where it is allowed), so no discovery packet leaves the machine; without
//! one, both sides are held to loopback (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` and a
//! Cyclone configuration on `lo`). The DDS domain is unique to this test. Skipped, saying
//! why, only when python3 or the `cyclonedds` module is missing (`.ci/run` installs it).
#![cfg(feature = "ros2")]

use std::path::Path;
use std::process::Command;

/// The DDS domain of this test (no other test uses it).
const DOMAIN: &str = "77";

fn have_cyclonedds() -> Result<(), String> {
    match Command::new("python3")
        .args(["-c", "import cyclonedds.domain"])
        .output()
    {
        Err(e) => Err(format!("python3 not runnable: {e}")),
        Ok(o) if !o.status.success() => Err(format!(
            "python3 has no cyclonedds module (pip install cyclonedds): {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        )),
        Ok(_) => Ok(()),
    }
}

fn netns_available() -> bool {
    Command::new("unshare")
        .args(["-n", "true"])
        .status()
        .is_ok_and(|s| s.success())
}

/// Cyclone on the loopback interface only, with multicast (the namespace's `lo` has it
/// switched on) and the local unicast peer as a fallback.
const CYCLONE_LO: &str = r#"<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"#;

#[test]
fn an_independent_dds_implementation_reads_the_topics_and_drives_teleop() {
    if let Err(why) = have_cyclonedds() {
        // CI installs the binding and sets EPUCKD_REQUIRE_CYCLONEDDS, so there the test
        // cannot pass by skipping.
        assert!(
            std::env::var_os("EPUCKD_REQUIRE_CYCLONEDDS").is_none(),
            "the Cyclone DDS Python binding is required here: {why}"
        );
        eprintln!("SKIPPED ros2 interoperability test: {why}");
        return;
    }
    let epuckd = env!("CARGO_BIN_EXE_epuckd");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/cyclone_check.py");
    let inner = format!(
        "python3 {} {} {}",
        shell_quote(&script.display().to_string()),
        shell_quote(epuckd),
        DOMAIN
    );
    let mut cmd = if netns_available() {
        let mut c = Command::new("unshare");
        c.args([
            "-n",
            "sh",
            "-c",
            &format!("ip link set lo up && ip link set lo multicast on && {inner}"),
        ]);
        c
    } else {
        eprintln!("no network namespace available: both sides held to loopback");
        let mut c = Command::new("sh");
        c.args(["-c", &inner]);
        c
    };
    let out = cmd
        .env("ROS_DOMAIN_ID", DOMAIN)
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("CYCLONEDDS_URI", CYCLONE_LO)
        .output()
        .expect("run the check script");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    eprintln!("{stderr}");
    assert!(
        out.status.success(),
        "cyclone_check.py failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    assert!(
        stdout.lines().any(|l| l.ends_with(" passed, 0 failed")),
        "no summary line:\n{stdout}"
    );
}

fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}
