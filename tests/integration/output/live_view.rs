//! `run --foxglove-ws`: an independent client (Python `websockets` + `protobuf`, speaking the
//! Foxglove WebSocket protocol v1) connects to a run over a simulated scenario, finds the
//! channels advertised with the same topics, schema names and encodings as the run's own MCAP
//! file (read back by the `mcap` package), subscribes, and decodes point clouds and scene
//! updates that equal the MCAP's messages of the same log time, with the track ids of
//! tracks.csv.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::common as testing;

const FRAMES: usize = 20;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lidartrack"))
}

/// Runs a Python script of `tests/py` and parses the JSON it prints.
fn python_json(py: &std::path::Path, script: &str, args: &[&str]) -> Value {
    let script = format!("{}/tests/py/{script}", env!("CARGO_MANIFEST_DIR"));
    let o = Command::new(py).arg(script).args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn foxglove_websocket_client_sees_the_mcap_channels_and_decodes_scans_and_tracks() {
    let Some(py) = testing::python("live_view") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let sim = tmp.path().join("sim");
    let o = bin()
        .args(["simulate", "--frames", &FRAMES.to_string(), "--out"])
        .arg(&sim)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = tmp.path().join("run");
    let mcap = tmp.path().join("run.mcap");
    // Port 0: the server takes a free port and the run says which. It holds the first frame
    // until the client subscribes and paces the 10 Hz scenario, so the client sees it all.
    let mut child = bin()
        .args(["run", "--input"])
        .arg(&sim)
        .arg("--out")
        .arg(&out)
        .arg("--mcap")
        .arg(&mcap)
        .args([
            "--foxglove-ws",
            "127.0.0.1:0",
            "--foxglove-wait",
            "--realtime",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines().map_while(|l| l.ok()) {
            if let Some(url) = line.split_whitespace().find(|w| w.starts_with("ws://")) {
                let _ = tx.send(url.to_string());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let url = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("run did not announce its live view");
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let live = python_json(&py, "foxglove_ws_client.py", &[&url, "60"]);

    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("run did not end after its input");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let log = reader.join().unwrap();
    assert!(status.success(), "{log}");
    assert!(log.contains("a Foxglove client subscribed"), "{log}");
    assert_eq!(live["subprotocol"], "foxglove.sdk.v1");
    assert_eq!(live["server"], "lidartrack");

    // The advertised channels are the MCAP's: topic, schema name, schema and message encodings.
    let file = python_json(&py, "mcap_readback.py", &[mcap.to_str().unwrap()]);
    let file_channels = file["channels"].as_object().unwrap();
    let live_channels = live["channels"].as_object().unwrap();
    assert_eq!(
        file_channels.keys().collect::<Vec<_>>(),
        live_channels.keys().collect::<Vec<_>>()
    );
    for (topic, c) in file_channels {
        for key in ["schema", "schema_encoding", "message_encoding"] {
            assert_eq!(live_channels[topic][key], c[key], "{topic} {key}");
        }
    }
    assert_eq!(
        live_channels["/lidartrack/points"]["schema"],
        "foxglove.PointCloud"
    );
    assert_eq!(
        live_channels["/lidartrack/tracks"]["schema"],
        "foxglove.SceneUpdate"
    );
    assert_eq!(live_channels["/tf"]["schema"], "foxglove.FrameTransform");

    // Point clouds: each live one equals the file's of the same log time.
    let file_clouds: BTreeMap<u64, &Value> = file["clouds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["log_time"].as_u64().unwrap(), c))
        .collect();
    let clouds = live["clouds"].as_array().unwrap();
    assert!(!clouds.is_empty(), "no point cloud received: {live}");
    for c in clouds {
        let f = file_clouds[&c["log_time"].as_u64().unwrap()];
        assert_eq!(c["points"], f["points"]);
        assert_eq!(c["frame_id"], f["frame_id"]);
        assert_eq!(c["fields"], f["fields"]);
        let labelled = f["segments"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s.as_i64().unwrap() >= 0)
            .count();
        assert_eq!(c["labelled"].as_u64().unwrap() as usize, labelled);
    }

    // Scene updates: the same entities as the file's, and their track ids are tracks.csv's.
    let file_scenes: BTreeMap<u64, &Value> = file["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["log_time"].as_u64().unwrap(), s))
        .collect();
    let csv = std::fs::read_to_string(out.join("tracks.csv")).unwrap();
    let csv_ids: BTreeSet<String> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().to_string())
        .collect();
    let mut with_tracks = 0;
    for s in live["scenes"].as_array().unwrap() {
        let f = file_scenes[&s["log_time"].as_u64().unwrap()];
        let live_ids: Vec<&Value> = s["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| &e["id"])
            .collect();
        let file_ids: Vec<&Value> = f["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| &e["id"])
            .collect();
        assert_eq!(live_ids, file_ids);
        for e in s["entities"].as_array().unwrap() {
            let id = e["track_id"].as_str().unwrap();
            assert_eq!(e["id"], format!("track-{id}"));
            assert!(csv_ids.contains(id), "track {id} is not in tracks.csv");
            assert!(e["texts"][0]
                .as_str()
                .unwrap()
                .starts_with(&format!("#{id} ")));
        }
        with_tracks += usize::from(!live_ids.is_empty());
    }
    assert!(
        with_tracks > 0,
        "no SceneUpdate with a track received: {live}"
    );
    // Held until the client subscribed, every frame reached it.
    assert_eq!(clouds.len(), FRAMES, "{log}");
    assert!(live["transforms"].as_u64().unwrap() >= 2);
}
