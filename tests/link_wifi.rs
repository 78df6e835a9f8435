//! The e-puck2 WiFi protocol over real TCP loopback sockets (real time).

use std::time::Duration;

mod link_support;

use epuckd::frame::{RobotModel, SensorRequest, WheelCommand};
use epuckd::link::impair::Impairment;
use epuckd::link::{LinkConfig, Session, Transport};
use epuckd::proto::Protocol;
use epuckd::virtual_robot::{Options, PlainBody, SharedBody, VirtualRobot, listen};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn wifi_session_over_tcp_with_reconnect() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let mut b = PlainBody::new().with_pose(0.42, 0.0, 0.0);
    b.target = (0.46, 0.0);
    let body = SharedBody::new(b);
    let mut robot = VirtualRobot::new(
        body.clone(),
        RobotModel::Epuck2,
        Protocol::Wifi,
        Options::default(),
    );
    // The server drops every connection after 1.5 s.
    let imp = Impairment {
        disconnect_every: Some(Duration::from_millis(1500)),
        ..Impairment::default()
    };
    let server =
        tokio::spawn(async move { listen::serve_tcp(&mut robot, listener, &imp, |_| {}).await });

    let mut s = Session::open(
        Transport::tcp(addr),
        RobotModel::Epuck2,
        Protocol::Wifi,
        &LinkConfig::fast(),
    )
    .await
    .unwrap();
    assert!(s.firmware().unwrap().contains("WiFi"));
    let mut good = 0;
    for k in 0..30 {
        match s.sense(SensorRequest::PROXIMITY_CAMERA).await {
            Ok(f) => {
                good += 1;
                assert!(f.proximity[0] > 0);
                assert_eq!(f.image.as_ref().map(|i| (i.width, i.height)), Some((15, 3)));
                assert!(f.epuck2.is_some());
            }
            Err(e) => assert!(e.is_transient(), "{e}"),
        }
        s.actuate(WheelCommand::speeds(1500, 1500 - k)).await.ok();
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(good >= 25, "{good}/30 {:?}", s.counters());
    assert!(s.counters().reconnects >= 1, "{:?}", s.counters());
    s.close().await.unwrap();
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(body.with(|b| b.wheel_speeds()), [0, 0], "stopped on close");
    server.abort();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cli_serves_wifi_on_tcp() {
    let (_c, line) = link_support::start_virtual_robot(&[
        "--robot",
        "epuck2",
        "--listen",
        "tcp:127.0.0.1:0",
        "--world",
        "world3",
    ]);
    let addr = line.trim().rsplit("tcp:").next().unwrap().to_string();
    assert!(addr.starts_with("127.0.0.1:"), "{line}");
    for _ in 0..2 {
        // One client after the other.
        let mut s = Session::open(
            Transport::tcp(addr.clone()),
            RobotModel::Epuck2,
            Protocol::Wifi,
            &LinkConfig::fast(),
        )
        .await
        .unwrap();
        let f = s.sense(SensorRequest::PROXIMITY_CAMERA).await.unwrap();
        assert_eq!(f.image.map(|i| i.rgb.len()), Some(45));
        s.actuate(WheelCommand::speeds(200, 200)).await.unwrap();
        s.close().await.unwrap();
    }
}

/// A TCP client that connects and then sends nothing is dropped after the idle timeout
/// (it held the virtual robot forever before), and the next client is served.
#[tokio::test(start_paused = true)]
async fn an_idle_tcp_client_is_dropped_and_the_next_one_served() {
    use epuckd::link::Impairment;
    use epuckd::virtual_robot::{Options, PlainBody, VirtualRobot, listen};
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let mut robot = VirtualRobot::new(
        PlainBody::new(),
        epuckd::frame::RobotModel::Epuck2,
        epuckd::proto::Protocol::Wifi,
        Options {
            idle_timeout: Some(std::time::Duration::from_secs(5)),
            ..Options::default()
        },
    );
    let clients = std::sync::Arc::new(std::sync::Mutex::new(0u32));
    let c = clients.clone();
    tokio::spawn(async move {
        let _ = listen::serve_tcp(&mut robot, listener, &Impairment::default(), |_| {
            *c.lock().unwrap() += 1;
        })
        .await;
    });
    let mut idle = tokio::net::TcpStream::connect(addr).await.unwrap();
    tokio::time::sleep(std::time::Duration::from_secs(6)).await;
    // The robot closed the idle connection.
    let mut b = [0u8; 16];
    let n = tokio::time::timeout(std::time::Duration::from_secs(1), idle.read(&mut b))
        .await
        .expect("the robot closed the idle client")
        .unwrap_or(0);
    assert_eq!(n, 0);
    // A new client is accepted and answered (a zero-speed command, request 0 → 0x03).
    let mut next = tokio::net::TcpStream::connect(addr).await.unwrap();
    let mut cmd = bytes::BytesMut::new();
    use tokio_util::codec::Encoder;
    epuckd::proto::wifi::WifiCodec::new()
        .encode(epuckd::proto::wifi::WifiCommand::STOP, &mut cmd)
        .unwrap();
    next.write_all(&cmd).await.unwrap();
    let n = tokio::time::timeout(std::time::Duration::from_secs(1), next.read(&mut b))
        .await
        .expect("the next client is served")
        .unwrap();
    assert!(n >= 1 && b[0] == 0x03, "{:?}", &b[..n]);
    assert_eq!(*clients.lock().unwrap(), 2);
}
