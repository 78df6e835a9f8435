//! Session ↔ virtual robot over an in-memory duplex, in tokio paused time.

use std::time::Duration;

use epuckd::frame::{RobotModel, SensorRequest, WheelCommand};
use epuckd::link::{LinkConfig, Session};
use epuckd::proto::Protocol;
use epuckd::virtual_robot::{self, Options, PlainBody, SharedBody, VirtualRobot};

/// A robot 4 cm from the wall ahead, with the target post between it and the wall.
fn body() -> SharedBody<PlainBody> {
    let mut b = PlainBody::new().with_pose(0.42, 0.0, 0.0);
    b.target = (0.46, 0.0);
    SharedBody::new(b)
}

fn robot(
    body: &SharedBody<PlainBody>,
    model: RobotModel,
    protocol: Protocol,
) -> virtual_robot::SharedRobot<SharedBody<PlainBody>> {
    virtual_robot::shared(VirtualRobot::new(
        body.clone(),
        model,
        protocol,
        Options::default(),
    ))
}

#[tokio::test(start_paused = true)]
async fn epuck1_paper_cycle_over_loopback() {
    let b = body();
    let conn = virtual_robot::loopback(robot(&b, RobotModel::Epuck1, Protocol::Sercom), |s| s);
    let mut s = Session::open(
        conn,
        RobotModel::Epuck1,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap();
    assert!(
        s.firmware().unwrap().starts_with("v,Version 1.2.2"),
        "{:?}",
        s.firmware()
    );
    let g = s.camera_geometry();
    assert_eq!((g.width, g.height, g.zoom), (15, 3, 15));
    // Warm-up cycle (the first actuate also switches the LEDs off once).
    let f = s.sense(SensorRequest::PROXIMITY_CAMERA).await.unwrap();
    s.actuate(WheelCommand::speeds(200, 200)).await.unwrap();
    assert!(f.proximity[0] > 0, "wall ahead: {:?}", f.proximity);
    let img = f.image.unwrap();
    assert_eq!((img.width, img.height), (15, 3));
    assert_eq!(img.pixel(7, 1), Some([248, 0, 0]), "target dead ahead");
    let before = s.counters();
    for _ in 0..10 {
        tokio::time::sleep(Duration::from_millis(192)).await;
        s.sense(SensorRequest::PROXIMITY_CAMERA).await.unwrap();
        s.actuate(WheelCommand::speeds(-200, 200)).await.unwrap();
    }
    let after = s.counters();
    assert_eq!((after.bytes_out - before.bytes_out) / 10, 8);
    assert_eq!((after.bytes_in - before.bytes_in) / 10, 109);
    assert_eq!(after.timeouts + after.garbage + after.resyncs, 0);
    tokio::time::sleep(Duration::from_millis(1)).await;
    assert_eq!(b.with(|b| b.wheel_speeds()), [-200, 200]);
    s.close().await.unwrap();
    tokio::time::sleep(Duration::from_millis(10)).await;
    assert_eq!(b.with(|b| b.wheel_speeds()), [0, 0], "stopped on close");
}

#[tokio::test(start_paused = true)]
async fn epuck2_asercom2_over_loopback() {
    let b = body();
    let conn = virtual_robot::loopback(robot(&b, RobotModel::Epuck2, Protocol::Sercom), |s| s);
    let mut s = Session::open(
        conn,
        RobotModel::Epuck2,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap();
    assert!(s.firmware().unwrap().starts_with("v,Version 2.0"));
    s.actuate(WheelCommand::speeds(2000, -2000)).await.unwrap();
    let f = s
        .sense(SensorRequest {
            proximity: true,
            ambient: true,
            camera: true,
            steps: true,
        })
        .await
        .unwrap();
    assert_eq!(
        b.with(|b| b.wheel_speeds()),
        [1100, -1100],
        "clamped to the e-puck2 limit"
    );
    assert!(f.epuck2.is_some());
    assert_eq!(f.ambient, Some([3900; 8]));
    let img = f.image.unwrap();
    assert_eq!((img.width, img.height), (15, 3));
    assert_eq!(img.pixel(7, 0), Some([248, 0, 0]));
    s.close().await.unwrap();
    tokio::time::sleep(Duration::from_millis(10)).await;
    assert_eq!(b.with(|b| b.wheel_speeds()), [0, 0], "stopped on close");
}

#[tokio::test(start_paused = true)]
async fn epuck2_wifi_over_loopback() {
    let b = body();
    let conn = virtual_robot::loopback(robot(&b, RobotModel::Epuck2, Protocol::Wifi), |s| s);
    let mut s = Session::open(
        conn,
        RobotModel::Epuck2,
        Protocol::Wifi,
        &LinkConfig::default(),
    )
    .await
    .unwrap();
    for i in 0..5 {
        let f = s.sense(SensorRequest::PROXIMITY_CAMERA).await.unwrap();
        assert!(f.proximity[0] > 0);
        let img = f.image.unwrap();
        assert_eq!((img.width, img.height), (15, 3));
        if i == 0 {
            assert_eq!(img.pixel(7, 1), Some([248, 0, 0]), "target ahead");
        }
        s.actuate(WheelCommand::speeds(100, -100)).await.unwrap();
        tokio::time::sleep(Duration::from_millis(192)).await;
    }
    assert_eq!(b.with(|b| b.wheel_speeds()), [100, -100]);
    s.close().await.unwrap();
    tokio::time::sleep(Duration::from_millis(50)).await;
    assert_eq!(b.with(|b| b.wheel_speeds()), [0, 0], "stopped on close");
}
