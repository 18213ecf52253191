//! The live Foxglove view, through a WebSocket client speaking Foxglove's protocol
//! (`foxglove.sdk.v1`): it advertises the recording's channels, a subscriber receives frames
//! at 100 Hz and the robot in 3D at 25 Hz, and a viewer that stops reading slows nothing.

mod common;

use std::collections::HashMap;
use std::time::{Duration, Instant};

use common::*;
use futures_util::{SinkExt, StreamExt};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

type Ws = tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// A viewer whose socket buffers `recv_buffer` bytes, with the channels advertised to it.
async fn viewer(port: u16, recv_buffer: u32) -> (Ws, HashMap<String, u64>) {
    let mut request = format!("ws://127.0.0.1:{port}").into_client_request().expect("request");
    request.headers_mut().insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().expect("header"));
    let socket = tokio::net::TcpSocket::new_v4().expect("socket");
    socket.set_recv_buffer_size(recv_buffer).expect("buffer");
    let stream = socket.connect(([127, 0, 0, 1], port).into()).await.expect("connects");
    let stream = tokio_tungstenite::MaybeTlsStream::Plain(stream);
    let (mut ws, _) = tokio_tungstenite::client_async(request, stream).await.expect("the live view accepts");
    // serverInfo, then the channels' advertisement.
    let mut channels = HashMap::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    while channels.len() < 4 && Instant::now() < deadline {
        let Some(Ok(Message::Text(text))) = ws.next().await else { continue };
        let json: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        if json["op"] == "advertise" {
            for c in json["channels"].as_array().expect("channels") {
                channels.insert(c["topic"].as_str().expect("topic").to_owned(), c["id"].as_u64().expect("id"));
            }
        }
    }
    (ws, channels)
}

async fn subscribe(ws: &mut Ws, subscriptions: &[(u32, u64)]) {
    let subs: Vec<_> = subscriptions.iter().map(|(id, ch)| serde_json::json!({"id": id, "channelId": ch})).collect();
    let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
    ws.send(Message::Text(msg.to_string().into())).await.expect("subscribe");
}

/// Messages per subscription over `window`, and the last payload of each.
async fn receive(ws: &mut Ws, window: Duration) -> HashMap<u32, (usize, serde_json::Value)> {
    let mut got: HashMap<u32, (usize, serde_json::Value)> = HashMap::new();
    let end = tokio::time::Instant::now() + window;
    while let Ok(Some(Ok(m))) = tokio::time::timeout_at(end, ws.next()).await {
        let Message::Binary(b) = m else { continue };
        // Opcode 1 (message data): subscription id, log time, payload.
        if b.len() > 13 && b[0] == 1 {
            let sub = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
            let json = serde_json::from_slice(&b[13..]).expect("JSON payload");
            let e = got.entry(sub).or_insert((0, serde_json::Value::Null));
            e.0 += 1;
            e.1 = json;
        }
    }
    got
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_viewer_subscribes_and_receives_frames_and_the_robot_and_a_stalled_one_slows_nothing() {
    let mut cfg = test_config();
    cfg.foxglove = Some(robot_server::live::LiveConfig { listen: ([127, 0, 0, 1], 0).into() });
    let server = start(cfg).await;
    let port = server.live_port().expect("the live view runs");
    let (mut ws, channels) = viewer(port, 1 << 20).await;
    for topic in ["/frame", "/command", "/status", "/robot"] {
        assert!(channels.contains_key(topic), "{topic} not advertised: {channels:?}");
    }
    // A second viewer subscribes and then never reads again; its 4 KiB socket buffer is full
    // within milliseconds, and the SDK's backlog for it soon after.
    let (mut stalled, _) = viewer(port, 4096).await;
    subscribe(&mut stalled, &[(1, channels["/frame"]), (2, channels["/robot"])]).await;
    subscribe(&mut ws, &[(1, channels["/frame"]), (2, channels["/robot"])]).await;
    receive(&mut ws, Duration::from_millis(300)).await;
    let cycles_before = server.shared().cycles();
    let t = Instant::now();
    let got = receive(&mut ws, Duration::from_secs(2)).await;
    let elapsed_ms = t.elapsed().as_millis() as u64;
    let cycles = server.shared().cycles() - cycles_before;
    let (frames, last_frame) = got.get(&1).cloned().expect("frames");
    let (scenes, last_scene) = got.get(&2).cloned().expect("scenes");
    // 2 s at 100 Hz and 25 Hz of frame time (a loaded machine may lose a few to the pump).
    assert!((150..=205).contains(&frames), "{frames} frames in 2 s");
    assert!((35..=52).contains(&scenes), "{scenes} scenes in 2 s");
    assert!(last_frame["seq"].as_u64().is_some_and(|s| s > 0));
    let cubes = last_scene["entities"][0]["cubes"].as_array().map_or(0, Vec::len);
    let boxes = sim_backend::kinematics::Kinematics::hoap2().link_boxes(&Default::default(), &Default::default()).len();
    assert_eq!(cubes, boxes, "boxes in the scene");
    // The loop kept its 1 kHz with a viewer that reads nothing. A loop that waited for the
    // stalled viewer would stop within milliseconds; the 10% margin is for a loaded machine,
    // where the loop (normal scheduling in tests) loses periods to other processes.
    assert!(cycles * 10 / 9 + 50 >= elapsed_ms, "{cycles} cycles in {elapsed_ms} ms");
    eprintln!(
        "live view: {frames} frames, {scenes} scenes of {cubes} boxes in 2 s; {cycles} cycles in {elapsed_ms} ms"
    );
    drop(stalled);
    server.shutdown().await;
}
