//! The live view: a Foxglove WebSocket server (`--foxglove ADDR`, `[foxglove] listen`) with the
//! recording's channels, as the robot runs.
//!
//! The relay offers it the same records as the recording (frames from the pump, commands and
//! statuses from the sessions) through a bounded queue that drops rather than waits; a thread of
//! its own encodes them and hands them to the Foxglove SDK's server, which keeps a bounded
//! backlog per viewer and drops the oldest for one that falls behind. A slow or vanished viewer
//! therefore costs neither the loop nor the relay anything. Frames go out at 100 Hz of frame time
//! (a viewer draws at screen rate; the recording keeps all of them), the robot in 3D at 25 Hz.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::mpsc::Receiver;
use std::thread::JoinHandle;

use foxglove::{Context, RawChannel, Schema, WebSocketServer, WebSocketServerHandle};
use serde::Deserialize;
use sim_backend::kinematics::Kinematics;
use sim_backend::recording::{Every, SCENE_EVERY_NS};

use crate::record::{Msg, Record, RecordTx};

/// Frame time between two frames sent live: 100 Hz.
const FRAME_EVERY_NS: u64 = 10_000_000;
/// Messages the SDK holds per viewer before it drops the oldest: about two seconds.
const BACKLOG: usize = 512;

/// `[foxglove]`: where the live view listens.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveConfig {
    /// Address and port of the WebSocket server (loopback unless you mean to show the robot to
    /// the network; port 0 picks a free one).
    pub listen: SocketAddr,
}

/// The live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The Foxglove server or a channel failed.
    #[error("the Foxglove live view on {addr}: {source}")]
    Foxglove {
        /// The configured address.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// Its thread could not be started.
    #[error("the Foxglove live view's thread: {0}")]
    Thread(#[source] std::io::Error),
}

/// A running live view.
pub struct Live {
    /// Where records go.
    pub tx: Arc<RecordTx>,
    port: u16,
    server: WebSocketServerHandle,
    thread: JoinHandle<()>,
    /// The SDK's context: its channels close when it goes.
    _context: Arc<Context>,
}

/// The channels, by the topics of the recording.
struct Channels {
    frame: Arc<RawChannel>,
    command: Arc<RawChannel>,
    status: Arc<RawChannel>,
    robot: Arc<RawChannel>,
}

impl Live {
    /// Starts the WebSocket server on the current tokio runtime, and the thread that feeds it.
    pub async fn start(cfg: &LiveConfig) -> Result<Live, LiveError> {
        let addr = cfg.listen;
        let err = |source| LiveError::Foxglove { addr, source };
        let ctx = Context::new();
        let channel = |topic: &str, schema: &str| {
            foxglove::ChannelBuilder::new(topic)
                .message_encoding("json")
                .schema(Schema::new(schema, "jsonschema", br#"{"type":"object"}"#.as_slice()))
                .context(&ctx)
                .build_raw()
        };
        let channels = Channels {
            frame: channel("/frame", "hoap2.SensorFrame").map_err(err)?,
            command: channel("/command", "hoap2.JointCommand").map_err(err)?,
            status: channel("/status", "hoap2.StatusReport").map_err(err)?,
            robot: channel("/robot", sim_backend::scene::SCHEMA).map_err(err)?,
        };
        let server = WebSocketServer::new()
            .name("robot-server (HOAP-2)")
            .bind(addr.ip().to_string(), addr.port())
            .message_backlog_size(BACKLOG)
            .context(&ctx)
            .start()
            .await
            .map_err(err)?;
        let port = server.port();
        let (tx, rx) = RecordTx::queue();
        let thread = std::thread::Builder::new()
            .name("live-view".into())
            .spawn(move || feed(rx, &channels))
            .map_err(LiveError::Thread)?;
        tracing::info!("Foxglove live view on ws://{}:{port}", addr.ip());
        Ok(Live { tx, port, server, thread, _context: ctx })
    }

    /// The port it listens on (the real one when 0 was configured).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Stops the feeding thread and the server; returns the records dropped on the way in.
    pub fn finish(self) -> u64 {
        self.tx.end();
        let _ = self.thread.join();
        // Dropping the shutdown handle aborts the viewers' tasks: nothing of theirs is worth
        // waiting for.
        drop(self.server.stop());
        self.tx.dropped()
    }
}

/// Encodes records as they come and logs them, thinning the frames to [`FRAME_EVERY_NS`].
fn feed(rx: Receiver<Msg>, ch: &Channels) {
    let kinematics = Kinematics::hoap2();
    let (mut frames, mut scenes) = (Every::ns(FRAME_EVERY_NS), Every::ns(SCENE_EVERY_NS));
    while let Ok(Msg::Record(record)) = rx.recv() {
        // Plain numbers and arrays: encoding cannot fail; a message that does is skipped.
        match record {
            Record::Frame(f) => {
                if frames.due(f.time_ns)
                    && let Ok(json) = serde_json::to_vec(&f)
                {
                    ch.frame.log(&json);
                }
                if scenes.due(f.time_ns)
                    && let Ok(json) = serde_json::to_vec(&sim_backend::scene::frame_scene(&kinematics, &f))
                {
                    ch.robot.log(&json);
                }
            }
            Record::Command(_, c) => {
                if let Ok(json) = serde_json::to_vec(&c) {
                    ch.command.log(&json);
                }
            }
            Record::Status(_, s) => {
                if let Ok(json) = serde_json::to_vec(&s) {
                    ch.status.log(&json);
                }
            }
        }
    }
}
