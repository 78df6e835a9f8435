//! Session ↔ virtual robot over an in-memory duplex, in tokio paused time.

use std::time::Duration;

use epuckd::frame::{RobotModel, SensorRequest, WheelCommand};
use epuckd::link::{LinkConfig, Session};
use epuckd::proto::Protocol;
use epuckd::virtual_robot::{self, Options, PlainBody, SharedBody, VirtualRobot};

mod link_support;

use link_support::body;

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

/// the link-time rule of `epuckd::virtual_robot`: in paused time the through-link run moves the body exactly like the
/// direct one (sense, decide, actuate, advance 192 ms).
#[tokio::test(start_paused = true)]
async fn through_link_is_bit_identical_to_direct() {
    use epuck_sim::Body;
    let decide = |p: [u16; 8], k: i16| {
        if p[0] + p[7] > 200 {
            WheelCommand::speeds(-300, 300)
        } else {
            WheelCommand::speeds(400 + k, 380)
        }
    };
    let start = || PlainBody::new().with_pose(-0.1, 0.05, 0.3);
    // Direct.
    let mut direct = start();
    let mut direct_prox = Vec::new();
    for k in 0..40 {
        let p = direct.proximity();
        direct_prox.push(p);
        let c = decide(p, k);
        direct.set_wheel_speeds(c.left, c.right);
        direct.advance(Duration::from_millis(192));
    }
    // Through the link.
    let b = SharedBody::new(start());
    let conn = virtual_robot::loopback(robot(&b, RobotModel::Epuck1, Protocol::Sercom), |s| s);
    let mut s = Session::open(
        conn,
        RobotModel::Epuck1,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap();
    let mut link_prox = Vec::new();
    for k in 0..40 {
        let f = s.sense(SensorRequest::PROXIMITY).await.unwrap();
        link_prox.push(f.proximity);
        s.actuate(decide(f.proximity, k)).await.unwrap();
        tokio::time::sleep(Duration::from_millis(192)).await;
    }
    s.sense(SensorRequest::PROXIMITY).await.unwrap(); // lets the robot catch up
    assert_eq!(link_prox, direct_prox);
    assert_eq!(b.with(|x| x.pose), direct.pose);
    s.close().await.unwrap();
}

/// The same with the real simulator: after `open`, `reset_run(0)` puts the run at time zero
/// and the through-link run reproduces the direct one exactly (noise included).
#[tokio::test(start_paused = true)]
async fn through_link_sim_run_matches_the_direct_run() {
    use epuck_sim::{Body, CONTROL_PERIOD, Sim, World};
    let world = World::load("world1").unwrap();
    let decide = |p: [u16; 8]| {
        if p.iter().max().copied().unwrap_or(0) > 300 {
            WheelCommand::speeds(-400, 400)
        } else {
            WheelCommand::speeds(500, 450)
        }
    };
    let mut direct = Sim::new(&world, 9);
    let mut want = Vec::new();
    for _ in 0..150 {
        let p = direct.proximity();
        let img = direct.camera(15, 3, 0.3);
        want.push((p, img));
        let c = decide(p);
        direct.set_wheel_speeds(c.left, c.right);
        direct.advance(CONTROL_PERIOD);
    }
    // Horizontal detail (where a field-of-view mismatch would show) in some images.
    let detailed = want
        .iter()
        .filter(|(_, img)| img[15..30].windows(2).any(|w| w[0] != w[1]))
        .count();
    assert!(
        detailed > 5,
        "only {detailed} images with horizontal detail"
    );
    let b = SharedBody::new(Sim::new(&world, 9));
    let robot = virtual_robot::shared(VirtualRobot::new(
        b.clone(),
        RobotModel::Epuck1,
        Protocol::Sercom,
        Options::default(),
    ));
    let mut s = Session::open(
        virtual_robot::loopback(robot, |s| s),
        RobotModel::Epuck1,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap();
    b.with(|sim| sim.reset_run(0));
    for (k, (p, img)) in want.iter().enumerate() {
        let f = s.sense(SensorRequest::PROXIMITY_CAMERA).await.unwrap();
        assert_eq!(&f.proximity, p, "cycle {k}");
        let wire: Vec<[u8; 3]> = img
            .iter()
            .map(|&px| epuckd::frame::CameraImage::rgb565_to_rgb888((px >> 8) as u8, px as u8))
            .collect();
        assert_eq!(f.image.unwrap().rgb, wire, "cycle {k}");
        s.actuate(decide(f.proximity)).await.unwrap();
        tokio::time::sleep(CONTROL_PERIOD).await;
    }
    s.close().await.unwrap();
}
