//! The serial link through a real pseudo-terminal to the virtual robot: in-process, and
//! through the `epuckd virtual-robot` binary. Real time, short drains.

use std::time::Duration;

mod link_support;

use epuckd::frame::{RobotModel, SensorRequest, WheelCommand};

use epuckd::link::serial::Pty;
use epuckd::link::{LinkConfig, Session, Transport};
use epuckd::proto::Protocol;
use epuckd::virtual_robot::{Options, PlainBody, SharedBody, VirtualRobot};
use link_support::start_virtual_robot as start;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn session_over_a_real_pty() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rfcomm0");
    let (pty, stream) = Pty::create(&path).unwrap();
    assert!(pty.device.starts_with("/dev/pts/"), "{}", pty.device);
    let mut b = PlainBody::new().with_pose(0.42, 0.0, 0.0);
    b.target = (0.46, 0.0);
    let body = SharedBody::new(b);
    let mut robot = VirtualRobot::new(
        body.clone(),
        RobotModel::Epuck1,
        Protocol::Sercom,
        Options::default(),
    );
    let served = tokio::spawn(async move { robot.serve(stream).await });

    let cfg = LinkConfig::fast();
    let mut s = Session::open(
        Transport::serial(&path),
        RobotModel::Epuck1,
        Protocol::Sercom,
        &cfg,
    )
    .await
    .unwrap();
    assert!(s.firmware().unwrap().starts_with("v,Version 1.2.2"));
    for _ in 0..5 {
        let f = s.sense(SensorRequest::PROXIMITY_CAMERA).await.unwrap();
        assert!(f.proximity[0] > 0);
        let img = f.image.unwrap();
        assert_eq!(img.pixel(7, 1), Some([248, 0, 0]));
        s.actuate(WheelCommand::speeds(50, 50)).await.unwrap();
    }
    // A second session on the same pty after the first is closed: the robot outlives it.
    s.close().await.unwrap();
    tokio::time::sleep(Duration::from_millis(50)).await;
    assert_eq!(body.with(|b| b.wheel_speeds()), [0, 0]);
    let mut s = Session::open(
        Transport::serial(&path),
        RobotModel::Epuck1,
        Protocol::Sercom,
        &cfg,
    )
    .await
    .unwrap();
    s.sense(SensorRequest::PROXIMITY).await.unwrap();
    s.close().await.unwrap();
    served.abort();
    drop(pty);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cli_serves_a_simulated_epuck1_on_a_pty() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("epuck");
    let p = path.to_str().unwrap();
    let (_child, line) = start(&[
        "--robot",
        "epuck1",
        "--listen",
        &format!("pty:{p}"),
        "--world",
        "pen",
        "--seed",
        "3",
    ]);
    assert!(line.contains("/dev/pts/"), "{line}");
    let mut s = Session::open(
        Transport::serial(&path),
        RobotModel::Epuck1,
        Protocol::Sercom,
        &LinkConfig::fast(),
    )
    .await
    .unwrap();
    let f = s.sense(SensorRequest::PROXIMITY_CAMERA).await.unwrap();
    assert_eq!(f.image.map(|i| i.rgb.len()), Some(45));
    s.actuate(WheelCommand::speeds(300, 300)).await.unwrap();
    s.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cli_serves_asercom2_over_a_bluetooth_like_pty() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("epuck2");
    let p = path.to_str().unwrap();
    let (_child, line) = start(&[
        "--robot",
        "epuck2",
        "--listen",
        &format!("pty:{p}"),
        "--link",
        "bt",
        "--world",
        "plain",
    ]);
    assert!(line.contains("epuck2"), "{line}");
    let mut s = Session::open(
        Transport::serial(&path),
        RobotModel::Epuck2,
        Protocol::Sercom,
        &LinkConfig::fast(),
    )
    .await
    .unwrap();
    assert!(s.firmware().unwrap().starts_with("v,Version 2.0"));
    let f = s
        .sense(SensorRequest {
            steps: true,
            ..SensorRequest::PROXIMITY_CAMERA
        })
        .await
        .unwrap();
    assert!(f.epuck2.is_some() && f.steps.is_some());
    assert_eq!(f.image.map(|i| i.rgb.len()), Some(45));
    s.actuate(WheelCommand::speeds(300, 300)).await.unwrap();
    s.close().await.unwrap();
}
