//! An in-process run recorded with `SimRecorder` and read back: the channels and schemas, the
//! message counts for the rates asked, time order, and the robot's boxes where the engine has
//! them.

use std::collections::BTreeMap;

use proto::motion::Motion;
use sim_backend::playback::play_watched;
use sim_backend::recording::SimRecorder;
use sim_backend::{Sim, SimConfig};

#[test]
fn a_recorded_walk_reads_back_with_its_frames_and_the_robot_in_3d() {
    let path = std::env::temp_dir().join(format!("sim-recording-{}.mcap", std::process::id()));
    let walk = Motion::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv"))
        .expect("vendor walk");
    let two_s = Motion::from_poses(walk.poses()[..2000].to_vec(), 0.001).expect("non-empty");
    let mut sim = Sim::new(SimConfig::default()).expect("builds");
    let mut recorder = SimRecorder::create(&path, 8).expect("creates");
    let mut last_boxes = Vec::new();
    let r = play_watched(&mut sim, &two_s, 1.0, 0.008, None, |sim, _| {
        recorder.watch(sim, None).expect("writes");
        last_boxes = sim.link_boxes().expect("rapier");
    });
    assert!(r.fell.is_none());
    recorder.finish().expect("closes");

    let bytes = std::fs::read(&path).expect("the recording");
    // What `gait-figure` reads: the scenes' times and boxes, the last as the engine had them.
    let scenes_back = sim_backend::recording::read_scenes(&path).expect("scenes");
    std::fs::remove_file(&path).ok();
    assert_eq!(scenes_back.len(), 50);
    assert!((scenes_back[1].0 - scenes_back[0].0 - 0.04).abs() < 1e-9);
    assert_eq!(scenes_back[49].1.len(), last_boxes.len());
    let mut topics: BTreeMap<String, (String, Vec<(u64, serde_json::Value)>)> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).expect("MCAP") {
        let m = m.expect("a message");
        let schema = m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
        let json = serde_json::from_slice(&m.data).expect("JSON");
        topics.entry(m.channel.topic.clone()).or_insert((schema, Vec::new())).1.push((m.log_time, json));
    }
    assert_eq!(topics["/frame"].0, "hoap2.SensorFrame");
    assert_eq!(topics["/robot"].0, "foxglove.SceneUpdate");
    let frames = &topics["/frame"].1;
    let scenes = &topics["/robot"].1;
    // 2 s at a frame every 8 ms and a scene every 40 ms.
    assert_eq!(frames.len(), 250);
    assert_eq!(scenes.len(), 50);
    for w in frames.windows(2) {
        assert_eq!(w[1].0 - w[0].0, 8_000_000);
        assert_eq!(w[1].1["seq"].as_u64(), w[0].1["seq"].as_u64().map(|s| s + 1));
    }
    assert!(frames.iter().all(|(_, f)| f["truth"]["position_m"].is_array() && f["state"] == "Armed"));
    // Every plotted path of the shipped Foxglove layout names a number in these messages.
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/foxglove-layout.json"),
        )
        .expect("layout"),
    )
    .expect("layout JSON");
    let mut plotted = 0;
    for panel in layout["configById"].as_object().expect("panels").values() {
        for path in panel["paths"].as_array().into_iter().flatten() {
            let p = path["value"].as_str().expect("a path");
            let (topic, fields) = p[1..].split_once('.').expect("topic.field");
            let mut v = &topics[&format!("/{topic}")].1.last().expect("messages").1;
            for f in fields.split('.') {
                v = match f.split_once('[') {
                    Some((name, i)) => &v[name][i.trim_end_matches(']').parse::<usize>().expect("index")],
                    None => &v[f],
                };
            }
            assert!(v.is_number(), "{p} is not a number in the recording: {v}");
            plotted += 1;
        }
    }
    assert!(plotted >= 10, "{plotted} plotted paths");
    // The last scene shows the engine's boxes of that moment (rapier's own colliders).
    let (t_last, last) = scenes.last().expect("scenes");
    assert_eq!(*t_last, frames[frames.len() - 5].0, "the last scene comes with a frame");
    let cubes = last["entities"][0]["cubes"].as_array().expect("cubes");
    assert_eq!(cubes.len(), last_boxes.len());
    let z_sum: f64 = cubes.iter().map(|c| c["pose"]["position"]["z"].as_f64().expect("z")).sum();
    let engine_sum: f64 = last_boxes.iter().map(|b| b.position_m.z).sum();
    // The robot moved a little in the last 32 ms of the walk after the scene.
    assert!((z_sum - engine_sum).abs() / (cubes.len() as f64) < 0.01, "{z_sum} vs {engine_sum}");
}

#[test]
fn a_file_that_is_no_recording_is_refused_by_name() {
    let path = std::env::temp_dir().join(format!("not-a-recording-{}.mcap", std::process::id()));
    std::fs::write(&path, b"hello").expect("write");
    let err = sim_backend::recording::read_scenes(&path).expect_err("refused").to_string();
    std::fs::remove_file(&path).ok();
    assert!(err.contains("not an MCAP file") && err.contains("not-a-recording"), "{err}");
}
