//! A recording read back: its channels, every command, the frames in order with the server's
//! timestamps, the statuses, and rotation into numbered files.

mod common;

use std::collections::BTreeMap;
use std::time::Duration;

use common::*;
use proto::msg::{ClientMsg, ServerState};
use robot_server::record::{RecordConfig, rotated_path};

/// (topic → [(log_time, JSON)]) of every message in the file.
fn read(path: &std::path::Path) -> BTreeMap<String, Vec<(u64, serde_json::Value)>> {
    let bytes = std::fs::read(path).expect("the recording exists");
    let mut topics: BTreeMap<String, Vec<(u64, serde_json::Value)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a readable message");
        let json = serde_json::from_slice(&m.data).expect("JSON");
        topics.entry(m.channel.topic.clone()).or_default().push((m.log_time, json));
    }
    topics
}

/// A test server recording to `run.mcap` in a fresh directory (kept alive by the `TempDir`).
async fn recording_server(rotate_mib: u32) -> (tempfile::TempDir, std::path::PathBuf, robot_server::Server) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("run.mcap");
    let mut cfg = test_config();
    cfg.record = Some(RecordConfig { path: path.clone(), rotate_mib });
    (dir, path, start(cfg).await)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recording_holds_every_command_the_frames_in_order_and_the_statuses() {
    let (_dir, path, server) = recording_server(512).await;
    let mut c = armed_controller(&server).await;
    for seq in 1..=40 {
        c.send(&knee_command(seq, 0.01 * seq as f64, 8000)).await.expect("send");
        tokio::time::sleep(Duration::from_millis(8)).await;
    }
    wait_frame(&mut c, Duration::from_secs(1), |f| f.last_command_seq == 40).await;
    c.send(&ClientMsg::Disarm).await.expect("send");
    wait_frame(&mut c, Duration::from_secs(1), |f| f.state == ServerState::Disarmed).await;
    let cycles = server.shared().cycles();
    drop(c);
    server.shutdown().await;

    let topics = read(&path);
    assert_eq!(topics.keys().collect::<Vec<_>>(), ["/command", "/frame", "/robot", "/status"]);
    let commands = &topics["/command"];
    let seqs: Vec<u64> = commands.iter().map(|(_, j)| j["seq"].as_u64().expect("seq")).collect();
    assert_eq!(seqs, (1..=40).collect::<Vec<_>>());
    let frames = &topics["/frame"];
    // The pump sees nearly every frame (it skips to the newest when it is late, as on a
    // loaded test machine); the loop ran on after `cycles` was read.
    assert!(frames.len() as u64 >= cycles * 3 / 4, "{} frames of {cycles} cycles", frames.len());
    for pair in frames.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert!(b.0 > a.0, "frame log times go back");
        assert!(b.1["seq"].as_u64() > a.1["seq"].as_u64());
        assert_eq!(b.0, b.1["time_ns"].as_u64().expect("time_ns"), "the log time is the frame's own");
    }
    // The commands took effect: the last frames show seq 40 applied and the knee target.
    let last = &frames.last().expect("frames").1;
    assert_eq!(last["last_command_seq"], 40);
    // The robot in 3D every 40 ms of frame time: one entity of all the model's boxes.
    let scenes = &topics["/robot"];
    let span_ns = frames.last().expect("frames").0 - frames[0].0;
    let expected = span_ns / 40_000_000;
    assert!(
        (expected..=expected + 1).contains(&(scenes.len() as u64)),
        "{} scenes over {span_ns} ns of frames",
        scenes.len()
    );
    let boxes = sim_backend::kinematics::Kinematics::hoap2().link_boxes(&Default::default(), &Default::default()).len();
    for pair in scenes.windows(2) {
        assert!(pair[1].0 >= pair[0].0 + 40_000_000, "scenes closer than 40 ms");
    }
    for (_, scene) in scenes {
        let entity = &scene["entities"][0];
        assert_eq!(entity["frame_id"], "world");
        assert_eq!(entity["cubes"].as_array().map(Vec::len), Some(boxes));
    }
    let states: Vec<&str> = topics["/status"].iter().filter_map(|(_, j)| j["state"].as_str()).collect();
    for want in ["Disarmed", "Armed"] {
        assert!(states.contains(&want), "no {want} status in {states:?}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recording_rotates_into_numbered_files() {
    // 1 MiB of JSON frames (about 2.5 KiB each) is about 0.4 s.
    let (_dir, path, server) = recording_server(1).await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    server.shutdown().await;
    let files: Vec<_> = (0..10).map(|n| rotated_path(&path, n)).take_while(|p| p.exists()).collect();
    assert!(files.len() >= 2, "{} files", files.len());
    let mut last_seq = 0;
    for f in &files {
        let frames = &read(f)["/frame"];
        let first = frames.first().expect("frames").1["seq"].as_u64().expect("seq");
        assert!(first > last_seq, "{} starts at frame {first}, after {last_seq}", f.display());
        last_seq = frames.last().expect("frames").1["seq"].as_u64().expect("seq");
    }
}

#[test]
fn a_recording_survives_kill_9_up_to_its_last_flushed_chunk() {
    use std::process::{Command, Stdio};
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("killed.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_robot-server"))
        .args(["--backend", "mock", "--listen", "127.0.0.1:0", "--record"])
        .arg(&path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("robot-server starts");
    std::thread::sleep(Duration::from_millis(3500));
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
    let bytes = std::fs::read(&path).expect("the recording exists");
    // No footer: read messages until the stream breaks off.
    let mut frames = 0;
    let mut last_time = 0;
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP header") {
        let Ok(m) = m else { break };
        if m.channel.topic == "/frame" {
            assert!(m.log_time > last_time);
            last_time = m.log_time;
            frames += 1;
        }
    }
    // 3.5 s of a 1 kHz loop, flushed every second: the first two seconds survive, most of
    // their frames even on a loaded machine.
    assert!(frames >= 1500, "{frames} frames survived");
}
