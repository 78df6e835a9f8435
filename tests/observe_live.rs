//! `--foxglove 127.0.0.1:0`: the built daemon serves the Foxglove WebSocket protocol; a
//! client subscribes to every advertised channel and receives messages on each. The server
//! advertises no capability (clients cannot publish, call services or set parameters).

mod observe_support;

mod daemon_support;

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use futures::{SinkExt, StreamExt};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

struct Daemon(Child);

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Start the daemon on the simulator at 20× real time; the live view's port from its log.
fn start(dir: &std::path::Path) -> (Daemon, u16) {
    start_with(dir, 6.0, "20")
}

/// Start the daemon on the simulator with runs of `max_run_time_s` at `--speed speed`.
fn start_with(dir: &std::path::Path, max_run_time_s: f64, speed: &str) -> (Daemon, u16) {
    daemon_support::write_seeds(&dir.join("seeds.json"), 7);
    std::fs::write(
        dir.join("epuckd.toml"),
        format!(
            "[daemon]\ntransport = \"sim\"\nseeds = \"seeds.json\"\nmax_run_time_s = {max_run_time_s:?}\nheartbeat_s = 0\n"
        ),
    )
    .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_epuckd"))
        .args([
            "--config",
            "epuckd.toml",
            "--speed",
            speed,
            "--runs",
            "200",
            "--foxglove",
            "127.0.0.1:0",
        ])
        .current_dir(dir)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start epuckd");
    let stderr = child.stderr.take().unwrap();
    let daemon = Daemon(child);
    let (tx, rx) = std::sync::mpsc::channel();
    let (run_tx, run_rx) = std::sync::mpsc::channel::<()>();
    std::thread::spawn(move || {
        let mut tx = Some(tx);
        let mut run_tx = Some(run_tx);
        for line in BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            if let Some(rest) = line.split("foxglove live view on ws://127.0.0.1:").nth(1)
                && let Some(t) = tx.take()
            {
                let port: u16 = rest.split_whitespace().next().unwrap().parse().unwrap();
                let _ = t.send(port);
            }
            if line.contains("run 1 starts")
                && let Some(t) = run_tx.take()
            {
                let _ = t.send(());
            }
        }
    });
    let port = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the daemon logs the live view's port");
    run_rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the daemon logs that run 1 starts");
    (daemon, port)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_subscribes_to_every_channel_and_receives_on_each() {
    let dir = tempfile::tempdir().unwrap();
    let (_daemon, port) = start(dir.path());
    let mut req = format!("ws://127.0.0.1:{port}/")
        .into_client_request()
        .unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, resp) = tokio_tungstenite::connect_async(req).await.unwrap();
    assert_eq!(
        resp.headers()["sec-websocket-protocol"],
        "foxglove.sdk.v1",
        "the server speaks the subprotocol"
    );

    let mut topics: BTreeMap<u64, String> = BTreeMap::new();
    let mut received: BTreeSet<u64> = BTreeSet::new();
    let mut capabilities = None;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
    loop {
        let msg = tokio::time::timeout_at(deadline, ws.next())
            .await
            .unwrap_or_else(|_| {
                let missing: Vec<_> = topics
                    .iter()
                    .filter(|(id, _)| !received.contains(id))
                    .map(|(_, t)| t.clone())
                    .collect();
                panic!("no message within 60 s on {missing:?}")
            })
            .expect("the server closed the connection")
            .unwrap();
        match msg {
            Message::Text(text) => {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                match v["op"].as_str() {
                    Some("serverInfo") => capabilities = Some(v["capabilities"].clone()),
                    Some("advertise") => {
                        let mut subs = Vec::new();
                        for ch in v["channels"].as_array().unwrap() {
                            let id = ch["id"].as_u64().unwrap();
                            assert!(ch["schemaName"].as_str().is_some_and(|s| !s.is_empty()));
                            topics.insert(id, ch["topic"].as_str().unwrap().to_owned());
                            // Subscription id = channel id.
                            subs.push(serde_json::json!({"id": id, "channelId": id}));
                        }
                        let sub = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                        ws.send(Message::Text(sub.to_string().into()))
                            .await
                            .unwrap();
                    }
                    _ => {}
                }
            }
            // Opcode 1 = message data: u32 subscription id, u64 timestamp, payload.
            Message::Binary(b) if b.first() == Some(&1) && b.len() >= 13 => {
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                received.insert(u64::from(sub));
            }
            _ => {}
        }
        if !topics.is_empty() && topics.keys().all(|id| received.contains(id)) {
            break;
        }
    }
    let names: BTreeSet<&str> = topics.values().map(String::as_str).collect();
    for t in observe_support::SIM_TOPICS {
        assert!(names.contains(t), "{t} not advertised: {names:?}");
    }
    // Subscribe only: no client publishing, services, parameters or assets.
    let caps = capabilities.expect("serverInfo");
    assert_eq!(
        caps.as_array().map(Vec::len),
        Some(0),
        "capabilities {caps}"
    );
}

/// A client that connects after the run started still gets that run's `/run/start` when it
/// subscribes (the server hands the latest one to the new subscriber).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_late_client_gets_the_current_run_start() {
    let dir = tempfile::tempdir().unwrap();
    // One long run at real time: no second /run/start comes while the test waits.
    let (_daemon, port) = start_with(dir.path(), 3600.0, "1");
    let mut req = format!("ws://127.0.0.1:{port}/")
        .into_client_request()
        .unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, _) = tokio_tungstenite::connect_async(req).await.unwrap();
    let mut run_start = None;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(30);
    loop {
        let msg = tokio::time::timeout_at(deadline, ws.next())
            .await
            .expect("a /run/start message within 30 s of subscribing")
            .expect("the server closed the connection")
            .unwrap();
        match msg {
            Message::Text(text) => {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                if v["op"] == "advertise" {
                    for ch in v["channels"].as_array().unwrap() {
                        if ch["topic"] == "/run/start" {
                            let id = ch["id"].as_u64().unwrap();
                            run_start = Some(id);
                            let sub = serde_json::json!({"op": "subscribe",
                                "subscriptions": [{"id": id, "channelId": id}]});
                            ws.send(Message::Text(sub.to_string().into()))
                                .await
                                .unwrap();
                        }
                    }
                }
            }
            Message::Binary(b) if b.first() == Some(&1) && b.len() >= 13 => {
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                assert_eq!(Some(u64::from(sub)), run_start);
                let v: serde_json::Value = serde_json::from_slice(&b[13..]).unwrap();
                assert_eq!(v["run"], 1, "{v}");
                return;
            }
            _ => {}
        }
    }
}
