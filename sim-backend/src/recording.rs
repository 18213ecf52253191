//! MCAP recordings of the robot, one format for the robot-server and the in-process runs:
//! the protocol's own messages as JSON on `/frame`, `/command` and `/status`, and the robot in 3D
//! on `/robot` ([`crate::scene`], a `foxglove.SceneUpdate` at most every 40 ms of frame time).
//!
//! [`McapLog`] is one file and nothing else: whoever owns it decides when to write, flush and
//! rotate (the robot-server from a thread of its own). [`SimRecorder`] records a [`Sim`] as it
//! runs, a frame every few physics steps, and the scene from the engine's own boxes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3};
use proto::msg::{JointCommand, SensorFrame, StatusReport, Tilt};

use crate::Sim;
use crate::engine::LinkBox;
use crate::kinematics::Kinematics;
use crate::scene::{self, SceneUpdate};

/// The channels, in the order of [`Channel`]: topic and schema name.
const TOPICS: [(&str, &str); 4] = [
    ("/frame", "hoap2.SensorFrame"),
    ("/command", "hoap2.JointCommand"),
    ("/status", "hoap2.StatusReport"),
    ("/robot", scene::SCHEMA),
];

/// Frame time between two scenes: 25 Hz.
pub const SCENE_EVERY_NS: u64 = 40_000_000;

/// Thins a stream of timestamps to at most one per period: the first, then each one at least
/// a period after the last one let through.
#[derive(Clone, Copy, Debug)]
pub struct Every {
    period_ns: u64,
    last_ns: Option<u64>,
}

impl Every {
    /// One per `period_ns`.
    pub const fn ns(period_ns: u64) -> Every {
        Every { period_ns, last_ns: None }
    }

    /// Whether `time_ns` is let through (and then counts as the last).
    pub fn due(&mut self, time_ns: u64) -> bool {
        let due = self.last_ns.is_none_or(|t| time_ns >= t + self.period_ns);
        if due {
            self.last_ns = Some(time_ns);
        }
        due
    }
}

/// A recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created or written.
    #[error("recording to {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("recording to {path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: mcap::McapError,
    },
    /// A recording read back is not one of these.
    #[error("reading the recording {path}: {why}")]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

/// Every scene on `/robot` in the recording at `path`: its frame time (s) and the boxes. A file
/// that breaks off (a recorder killed mid-chunk) gives the scenes before the break.
pub fn read_scenes(path: &Path) -> Result<Vec<(f64, Vec<LinkBox>)>, RecordingError> {
    let unreadable = |why: String| RecordingError::Unreadable { path: path.to_path_buf(), why };
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| unreadable(format!("not an MCAP file: {e}")))?;
    let mut scenes = Vec::new();
    for (k, message) in stream.enumerate() {
        let m = match message {
            Ok(m) => m,
            Err(e) if k == 0 => return Err(unreadable(format!("not an MCAP file: {e}"))),
            Err(_) => break,
        };
        if m.channel.topic != "/robot" {
            continue;
        }
        let json: serde_json::Value = serde_json::from_slice(&m.data)
            .map_err(|e| unreadable(format!("a /robot message at {} ns is not JSON: {e}", m.log_time)))?;
        let boxes = scene::cubes_of(&json)
            .ok_or_else(|| unreadable(format!("the /robot message at {} ns is not a scene of cubes", m.log_time)))?;
        scenes.push((m.log_time as f64 * 1e-9, boxes));
    }
    if scenes.is_empty() {
        return Err(unreadable("no /robot scenes in it".into()));
    }
    Ok(scenes)
}

/// One channel of a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Channel {
    Frame = 0,
    Command = 1,
    Status = 2,
    Robot = 3,
}

/// One open MCAP file with its four channels.
pub struct McapLog {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: [u16; 4],
    sequence: u32,
    bytes: u64,
    scenes: Every,
}

impl McapLog {
    /// Creates (truncates) `path` and declares the channels.
    pub fn create(path: &Path) -> Result<McapLog, RecordingError> {
        let path = path.to_path_buf();
        let file = File::create(&path).map_err(|source| RecordingError::Io { path: path.clone(), source })?;
        let mcap_err = |source| RecordingError::Mcap { path: path.clone(), source };
        let mut writer = mcap::Writer::new(BufWriter::new(file)).map_err(mcap_err)?;
        let mut channels = [0u16; 4];
        for (c, (topic, schema)) in channels.iter_mut().zip(TOPICS) {
            let schema_id = writer.add_schema(schema, "jsonschema", br#"{"type":"object"}"#).map_err(mcap_err)?;
            *c = writer.add_channel(schema_id, topic, "json", &BTreeMap::new()).map_err(mcap_err)?;
        }
        Ok(McapLog { path, writer, channels, sequence: 0, bytes: 0, scenes: Every::ns(SCENE_EVERY_NS) })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes written so far (about: messages and their headers).
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// A sensor frame on `/frame`, at its own time.
    pub fn frame(&mut self, frame: &SensorFrame) -> Result<(), RecordingError> {
        self.json(Channel::Frame, frame.time_ns, frame)
    }

    /// A command on `/command`, at `time_ns`.
    pub fn command(&mut self, time_ns: u64, command: &JointCommand) -> Result<(), RecordingError> {
        self.json(Channel::Command, time_ns, command)
    }

    /// A status on `/status`, at `time_ns`.
    pub fn status(&mut self, time_ns: u64, status: &StatusReport) -> Result<(), RecordingError> {
        self.json(Channel::Status, time_ns, status)
    }

    /// Whether a scene at `time_ns` is due (40 ms after the last one); if so, it counts as
    /// written.
    pub fn scene_due(&mut self, time_ns: u64) -> bool {
        self.scenes.due(time_ns)
    }

    /// A scene on `/robot`, at `time_ns`.
    pub fn scene(&mut self, time_ns: u64, scene: &SceneUpdate) -> Result<(), RecordingError> {
        self.json(Channel::Robot, time_ns, scene)
    }

    fn json(&mut self, channel: Channel, time_ns: u64, message: &impl serde::Serialize) -> Result<(), RecordingError> {
        // Plain numbers, strings and arrays: encoding cannot fail; skip a message if it does.
        let Ok(json) = serde_json::to_vec(message) else { return Ok(()) };
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[channel as usize],
            sequence: self.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.bytes += json.len() as u64 + 32;
        self.writer
            .write_to_known_channel(&header, &json)
            .map_err(|source| RecordingError::Mcap { path: self.path.clone(), source })
    }

    /// Finishes the current chunk and flushes it to the file, so that it survives a crash.
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.writer.flush().map_err(|source| RecordingError::Mcap { path: self.path.clone(), source })
    }

    /// Writes the index and footer and closes the file.
    pub fn finish(mut self) -> Result<(), RecordingError> {
        self.writer.finish().map_err(|source| RecordingError::Mcap { path: self.path.clone(), source })?;
        Ok(())
    }
}

/// Records a [`Sim`] as it runs: feed it every physics step with [`Self::watch`].
pub struct SimRecorder {
    log: McapLog,
    kinematics: Kinematics,
    frame_every: Every,
    seq: u64,
    /// Frames written.
    pub frames: u64,
}

impl SimRecorder {
    /// Records into `path`, a frame at most every `frame_every_ms` of simulated time.
    pub fn create(path: &Path, frame_every_ms: u32) -> Result<SimRecorder, RecordingError> {
        Ok(SimRecorder {
            log: McapLog::create(path)?,
            kinematics: Kinematics::hoap2(),
            frame_every: Every::ns(u64::from(frame_every_ms.max(1)) * 1_000_000),
            seq: 0,
            frames: 0,
        })
    }

    /// Sees `sim` after a step, with the tilt its estimator gives (if any): writes a frame when
    /// one is due, and the scene when one is due. The scene's boxes are the engine's (rapier),
    /// or placed by forward kinematics from the engine's torso pose (MuJoCo).
    pub fn watch(&mut self, sim: &Sim, tilt: Option<Tilt>) -> Result<(), RecordingError> {
        let time_ns = (sim.time_s() * 1e9).round() as u64;
        if !self.frame_every.due(time_ns) {
            return Ok(());
        }
        self.seq += 1;
        let mut frame = sim.frame(self.seq);
        if let Some(t) = tilt {
            frame.tilt = t;
        }
        self.log.frame(&frame)?;
        self.frames += 1;
        if self.log.scene_due(time_ns) {
            let boxes = sim.link_boxes().unwrap_or_else(|| {
                let torso = sim.engine().torso();
                let at = Isometry3::from_parts(Translation3::from(torso.position_m), torso.rotation);
                self.kinematics.link_boxes(&at, &frame.joint_angle_rad)
            });
            self.log.scene(time_ns, &scene::boxes_scene(&boxes, time_ns))?;
        }
        Ok(())
    }

    /// A command the run sent, on `/command` at the simulation's time.
    pub fn command(&mut self, sim: &Sim, command: &JointCommand) -> Result<(), RecordingError> {
        self.log.command((sim.time_s() * 1e9).round() as u64, command)
    }

    /// Closes the file.
    pub fn finish(self) -> Result<(), RecordingError> {
        self.log.finish()
    }
}
