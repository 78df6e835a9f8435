//! `--record FILE.mcap`: a three-run simulator session recorded by the built binary and read
//! back with the `mcap` crate.

mod observe_support;

mod daemon_support;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use foxglove::Decode;
use foxglove::messages::{FrameTransform, RawImage, SceneUpdate};

/// Topics with exactly one message per control cycle (SIE on the simulator).
const PER_CYCLE: [&str; 9] = [
    "/epuck/ir",
    "/ais/cycle",
    "/ais/matrices",
    "/ais/p_image",
    "/ais/c_image",
    "/robot/wheels",
    "/link/timing",
    "/tf",
    "/sim/bodies",
];

fn run_session(dir: &Path) -> (Vec<u8>, Vec<serde_json::Value>) {
    daemon_support::write_seeds(&dir.join("seeds.json"), 7);
    // Short runs: three runs of at most 30 simulated seconds each.
    std::fs::write(
        dir.join("epuckd.toml"),
        "[daemon]\ntransport = \"sim\"\nseeds = \"seeds.json\"\nmax_run_time_s = 30.0\nheartbeat_s = 0\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_epuckd"))
        .args([
            "--config",
            "epuckd.toml",
            "--fast",
            "--runs",
            "3",
            "--seed",
            "5",
            "--record",
            "session.mcap",
            "--telemetry",
            "t.jsonl",
        ])
        .current_dir(dir)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run epuckd");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !dir.join("session.mcap.part").exists(),
        "the part file is renamed when the recording is closed"
    );
    let bytes = std::fs::read(dir.join("session.mcap")).unwrap();
    let lines = std::fs::read_to_string(dir.join("t.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (bytes, lines)
}

#[test]
fn a_three_run_sim_session_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let (bytes, telemetry) = run_session(dir.path());
    let runs: Vec<&serde_json::Value> = telemetry.iter().filter(|l| l["kind"] == "run").collect();
    assert_eq!(runs.len(), 3);
    let cycles: u64 = runs.iter().map(|r| r["cycles"].as_u64().unwrap()).sum();
    let camera_cycles = telemetry
        .iter()
        .filter(|l| l["kind"] == "cycle" && l["camera"] == true)
        .count();
    assert!(cycles > 100, "{cycles} cycles");
    assert!(camera_cycles > 0);

    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("the file has a summary section");
    let mut topics = BTreeMap::new();
    for ch in summary.channels.values() {
        let schema = ch.schema.as_ref().expect("every channel has a schema");
        match schema.encoding.as_str() {
            "jsonschema" => {
                assert_eq!(ch.message_encoding, "json", "{}", ch.topic);
                let s: serde_json::Value = serde_json::from_slice(&schema.data)
                    .unwrap_or_else(|e| panic!("{}: schema is not JSON: {e}", ch.topic));
                assert_eq!(s["type"], "object", "{}", ch.topic);
                assert!(schema.name.starts_with("epuckd."), "{}", schema.name);
            }
            "protobuf" => {
                assert_eq!(ch.message_encoding, "protobuf", "{}", ch.topic);
                assert!(schema.name.starts_with("foxglove."), "{}", schema.name);
                assert!(!schema.data.is_empty(), "{}", ch.topic);
            }
            other => panic!("{}: schema encoding {other}", ch.topic),
        }
        topics.insert(ch.topic.clone(), (schema.name.clone(), 0u64, 0u64));
    }
    for t in observe_support::SIM_TOPICS {
        assert!(topics.contains_key(t), "{t} missing from {topics:?}");
    }
    assert_eq!(topics["/epuck/camera"].0, "foxglove.RawImage");
    assert_eq!(topics["/tf"].0, "foxglove.FrameTransform");
    assert_eq!(topics["/sim/world"].0, "foxglove.SceneUpdate");

    // Every message: counts per topic, time order per topic, decodes.
    let mut last_time: BTreeMap<String, u64> = BTreeMap::new();
    let mut n_images = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        let e = topics.get_mut(&topic).unwrap();
        e.1 += 1;
        let prev = last_time.insert(topic.clone(), m.log_time).unwrap_or(0);
        assert!(m.log_time >= prev, "{topic}: time goes back");
        match topic.as_str() {
            "/epuck/camera" => {
                let img = RawImage::decode(&m.data[..]).unwrap();
                assert_eq!((img.width, img.height), (15, 3));
                assert_eq!(img.encoding, "rgb8");
                assert_eq!(img.data.len(), 15 * 3 * 3);
                n_images += 1;
            }
            "/tf" => {
                let tf = FrameTransform::decode(&m.data[..]).unwrap();
                assert_eq!(tf.child_frame_id, "robot");
            }
            "/sim/world" => {
                let u = SceneUpdate::decode(&m.data[..]).unwrap();
                assert!(!u.entities[0].lines.is_empty(), "walls");
            }
            "/ais/matrices" => {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                let sets = v["sets"].as_u64().unwrap() as usize;
                assert_eq!(v["p"].as_array().unwrap().len(), sets);
                assert_eq!(v["c"].as_array().unwrap().len(), sets);
            }
            _ if m.channel.message_encoding == "json" => {
                serde_json::from_slice::<serde_json::Value>(&m.data)
                    .unwrap_or_else(|e| panic!("{topic}: {e}"));
            }
            _ => {}
        }
    }
    for t in PER_CYCLE {
        assert_eq!(topics[t].1, cycles, "{t}");
    }
    assert_eq!(topics["/epuck/camera"].1, camera_cycles as u64);
    assert_eq!(n_images, camera_cycles);
    assert_eq!(topics["/run/start"].1, 3);
    assert_eq!(topics["/run/end"].1, 3);
    assert!(topics["/sim/world"].1 >= 3);
    // The shipped Foxglove layout only shows topics the recording has.
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/config/foxglove-layout.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let mut shown = Vec::new();
    collect_topics(&layout["configById"], &mut shown);
    assert!(shown.len() >= 10, "{shown:?}");
    for t in &shown {
        assert!(
            topics.contains_key(t),
            "the layout shows {t}, which is not recorded"
        );
    }
    // The statistics record agrees.
    let stats = summary.stats.expect("statistics");
    let total: u64 = topics.values().map(|v| v.1).sum();
    assert_eq!(stats.message_count, total);
    // Every chunk is zstd-compressed, and compression pays.
    assert!(!summary.chunk_indexes.is_empty());
    let (mut packed, mut plain) = (0u64, 0u64);
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
        packed += c.compressed_size;
        plain += c.uncompressed_size;
    }
    assert!(packed * 2 < plain, "{packed} of {plain} bytes");
}

/// Every topic a layout refers to: `topicPath`, `imageTopic`, `paths[].value` (up to the
/// first `.`), and the keys of the 3D panel's `topics`.
fn collect_topics(v: &serde_json::Value, out: &mut Vec<String>) {
    let topic_of = |s: &str| s.split('.').next().unwrap_or(s).to_owned();
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                match (k.as_str(), x) {
                    ("topicPath" | "imageTopic" | "value", serde_json::Value::String(s))
                        if s.starts_with('/') =>
                    {
                        out.push(topic_of(s))
                    }
                    ("topics", serde_json::Value::Object(t)) => out.extend(t.keys().cloned()),
                    _ => collect_topics(x, out),
                }
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| collect_topics(x, out)),
        _ => {}
    }
}
