//! The camera set-up (`J`, checked with `I`) and the sizes a robot reports (defects of
//! issue "the robot always stops", item 3): a corrupted byte in the `J,1,15,3,15` exchange
//! is retried instead of kept for the session, a robot that cannot deliver colour 15 × 3
//! fails the connect with a clear error, an `I` answer larger than the robot's image buffer
//! is refused without reserving memory, and a `V` banner of the other robot generation
//! fails the connect with a hint. Tokio paused time.

mod link_support;

use std::sync::{Arc, Mutex};

use epuckd::frame::{RobotModel, SensorRequest};
use epuckd::link::impair::{Impairment, impair};
use epuckd::link::{BoxStream, LinkConfig, LinkError, LoopbackConnector, Session, Tap, TapHandle};
use epuckd::proto::Protocol;
use epuckd::proto::camera::{CameraGeometry, MODE_RGB565};
use epuckd::virtual_robot::{self, Options, VirtualRobot};

/// Bytes the session writes before the `J` line: 40 zeros, `\r`, the stop (5 bytes and its
/// 0x00), `V\r`.
const BEFORE_J: u64 = 40 + 1 + 6 + 2;

const PLANNED: CameraGeometry = CameraGeometry {
    mode: MODE_RGB565,
    width: 15,
    height: 3,
    zoom: 15,
};

type Robot = virtual_robot::SharedRobot<virtual_robot::SharedBody<virtual_robot::PlainBody>>;

/// A virtual e-puck1 whose first connection gets `faults` on the bytes the robot receives;
/// the PC side of every connection is recorded.
fn robot_with_faults(faults: Impairment) -> (LoopbackConnector, Robot, Arc<Mutex<Vec<TapHandle>>>) {
    let robot = virtual_robot::shared(VirtualRobot::new(
        link_support::body(),
        RobotModel::Epuck1,
        Protocol::Sercom,
        Options::default(),
    ));
    let taps = Arc::new(Mutex::new(Vec::new()));
    let t = taps.clone();
    let conn = virtual_robot::loopback_with(
        robot.clone(),
        move |n, s| if n == 0 { impair(s, faults.clone()) } else { s },
        move |_, s| {
            let (tap, h) = Tap::new(s);
            t.lock().unwrap().push(h);
            Box::new(tap) as BoxStream
        },
    );
    (conn, robot, taps)
}

#[tokio::test(start_paused = true)]
async fn one_bad_byte_in_the_camera_setup_is_retried_not_kept_for_the_session() {
    // The robot receives `J,\xCE,15,3,15` (mode → 0, greyscale) or `J,1,1\xCA,3,15` (width
    // unreadable → the firmware's silent 40 × 40 fallback).
    for (what, offset) in [("mode", BEFORE_J + 2), ("width", BEFORE_J + 5)] {
        let (conn, robot, taps) = robot_with_faults(Impairment {
            corrupt_down_at: vec![offset],
            ..Impairment::default()
        });
        let mut s = Session::open(
            conn,
            RobotModel::Epuck1,
            Protocol::Sercom,
            &LinkConfig::default(),
        )
        .await
        .unwrap_or_else(|e| panic!("{what} hit: {e}"));
        assert_eq!(s.camera_geometry(), PLANNED, "{what} hit");
        let sent = taps.lock().unwrap()[0].lock().unwrap().written.clone();
        let j_lines = sent.windows(12).filter(|w| w == b"J,1,15,3,15\r").count();
        assert_eq!(j_lines, 2, "{what} hit: the J exchange was retried once");
        let frame = s.sense(SensorRequest::PROXIMITY_CAMERA).await.unwrap();
        let img = frame.image.expect("an image");
        assert_eq!((img.width, img.height), (15, 3), "{what} hit");
        s.close().await.unwrap();
        // (The robot is locked by its connection until the session has closed it.)
        let fw_camera = robot.lock().await.firmware().camera();
        assert_eq!(fw_camera, PLANNED, "{what} hit: the robot's own setting");
    }
}

fn scripted(
    answer: impl FnMut(&str) -> Vec<String> + Clone + Send + 'static,
    log: Arc<Mutex<Vec<String>>>,
) -> LoopbackConnector {
    LoopbackConnector::new("scripted robot", move || {
        let (near, far) = tokio::io::duplex(64 * 1024);
        let mut answer = answer.clone();
        let log = log.clone();
        tokio::spawn(link_support::scripted_robot(
            far,
            RobotModel::Epuck1,
            move |l| {
                log.lock().unwrap().push(l.to_string());
                answer(l)
            },
        ));
        Ok(Box::new(near) as BoxStream)
    })
}

fn answers(i_reply: &'static str) -> impl FnMut(&str) -> Vec<String> + Clone + Send + 'static {
    move |l: &str| match l.chars().next() {
        Some('V') => link_support::epuck1_banner(),
        Some('J') => vec!["j".into()],
        Some('I') => vec![i_reply.into()],
        _ => vec!["z,Command not found".into()],
    }
}

#[tokio::test(start_paused = true)]
async fn a_robot_that_cannot_do_colour_15x3_fails_the_connect_clearly() {
    let log = Arc::default();
    let e = Session::open(
        scripted(answers("i,0,15,3,15,45"), Arc::clone(&log)),
        RobotModel::Epuck1,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap_err();
    assert!(matches!(e, LinkError::WrongRobot(_)), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("J,1,15,3,15") && msg.contains("cannot deliver"),
        "{msg}"
    );
    assert!(e.is_permanent());
    let sent = log.lock().unwrap();
    assert_eq!(
        sent.iter().filter(|l| l.starts_with('J')).count(),
        LinkConfig::default().camera_attempts as usize,
        "bounded J retries: {sent:?}"
    );
}

#[tokio::test(start_paused = true)]
async fn a_huge_i_reply_reserves_no_memory_and_fails_the_connect() {
    // 65535 × 65535 × 2 bytes would be 8.6 GB; the e-puck1 image buffer is 3,456 B.
    let e = Session::open(
        scripted(answers("i,1,65535,65535,1"), Arc::default()),
        RobotModel::Epuck1,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap_err();
    assert!(matches!(e, LinkError::Camera(_)), "{e}");
    assert!(e.to_string().contains("65535"), "{e}");
    assert!(e.is_transient());
}

#[tokio::test(start_paused = true)]
async fn a_v_banner_of_the_other_robot_fails_with_a_hint() {
    let (conn, _robot, _taps) = robot_with_faults(Impairment::default());
    let e = Session::open(
        conn,
        RobotModel::Epuck2,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap_err();
    assert!(e.is_permanent(), "{e}");
    assert!(e.to_string().contains("--robot epuck1"), "{e}");
}
