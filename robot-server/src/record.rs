//! Recordings: the frames the telemetry pump publishes, the commands the relay queues, and
//! every status, written as MCAP (JSON messages) by a thread of its own.
//!
//! Nothing here runs on the real-time loop: the pump and the sessions hand records over a
//! bounded channel without waiting (a full channel drops the record and counts it), and the
//! recorder thread encodes and writes. It finishes a chunk every second, so that a recording
//! survives a `kill -9` up to the last second, and starts a new file when one passes
//! `rotate_mib`: `run.mcap`, then `run-001.mcap`, `run-002.mcap`, …
//!
//! The file format is [`sim_backend::recording`]'s. Besides the protocol's own messages, `/robot`
//! holds the robot in 3D at 25 Hz of frame time: its collision boxes as a `foxglove.SceneUpdate`,
//! which Foxglove's 3D panel draws. They are placed by forward kinematics ([`sim_backend::kinematics`]) from the frame's joint angles and
//! the torso's pose: the simulation's true pose when the frame carries it, otherwise the server's
//! tilt estimate with the lowest sole on the ground, so that the real robot shows too.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use proto::msg::{JointCommand, SensorFrame, StatusReport};
use serde::Deserialize;
use sim_backend::kinematics::Kinematics;
use sim_backend::recording::McapLog;

/// Records the channel holds: four seconds of frames.
const QUEUE: usize = 4096;
/// How often a chunk is finished and flushed.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// `[record]`: where and how to record.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordConfig {
    /// The first file's path (`.mcap`).
    pub path: PathBuf,
    /// Start a new file when one passes this size (MiB).
    #[serde(default = "default_rotate_mib")]
    pub rotate_mib: u32,
}

fn default_rotate_mib() -> u32 {
    512
}

/// One thing to record, with the server's time (ns since start).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // Queued by value in a fixed channel: no allocation per record.
pub enum Record {
    /// A sensor frame (its own `time_ns`).
    Frame(SensorFrame),
    /// A command the relay queued for the loop.
    Command(u64, JointCommand),
    /// A status report as broadcast.
    Status(u64, StatusReport),
}

/// What travels to the recorder thread (or the live view's).
#[allow(clippy::large_enum_variant)] // As `Record`.
pub(crate) enum Msg {
    Record(Record),
    /// Write what is queued, close the file, stop.
    End,
}

/// Why the recorder failed: the file could not be written.
pub use sim_backend::recording::RecordingError as RecordError;

/// What a recording holds, when it is finished.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RecordStats {
    /// Records written.
    pub written: u64,
    /// Records dropped because the channel was full.
    pub dropped: u64,
    /// Files written.
    pub files: u32,
}

/// The handle the pump and the sessions offer records to.
#[derive(Debug)]
pub struct RecordTx {
    tx: SyncSender<Msg>,
    dropped: AtomicU64,
}

impl std::fmt::Debug for Msg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Msg::Record(_) => "Record",
            Msg::End => "End",
        })
    }
}

impl RecordTx {
    /// A bounded queue of [`QUEUE`] records, and the receiving end for a consumer thread.
    pub(crate) fn queue() -> (Arc<RecordTx>, Receiver<Msg>) {
        let (tx, rx) = sync_channel(QUEUE);
        (Arc::new(RecordTx { tx, dropped: AtomicU64::new(0) }), rx)
    }

    /// Tells the consumer to finish (waits for room in the queue, which it drains).
    pub(crate) fn end(&self) {
        let _ = self.tx.send(Msg::End);
    }

    /// Records dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Hands `record` to the recorder without waiting; a full channel drops it (counted).
    pub fn offer(&self, record: Record) {
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = self.tx.try_send(Msg::Record(record)) {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// A running recorder: its thread, and the handle to offer records to.
pub struct Recorder {
    /// Where records go.
    pub tx: Arc<RecordTx>,
    thread: JoinHandle<Result<RecordStats, RecordError>>,
}

impl Recorder {
    /// Creates the first file and starts the recorder thread.
    pub fn start(cfg: &RecordConfig) -> Result<Recorder, RecordError> {
        let (tx, rx) = RecordTx::queue();
        let file = McapLog::create(&cfg.path)?;
        let path = cfg.path.clone();
        let cfg = cfg.clone();
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || run(rx, file, &cfg))
            .map_err(|source| RecordError::Io { path, source })?;
        Ok(Recorder { tx, thread })
    }

    /// Ends the recording: writes what is queued and closes the file. Records offered after
    /// this are dropped. Blocks until the file is closed.
    pub fn finish(self) -> Result<RecordStats, RecordError> {
        self.tx.end();
        let dropped = self.tx.dropped();
        let mut stats = self.thread.join().unwrap_or_else(|_| Ok(RecordStats::default()))?;
        stats.dropped += dropped;
        Ok(stats)
    }
}

/// The path of file number `n` of a recording at `first` (0 is `first` itself).
pub fn rotated_path(first: &Path, n: u32) -> PathBuf {
    if n == 0 {
        return first.to_path_buf();
    }
    let stem = first.file_stem().map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    let ext = first.extension().map_or_else(|| "mcap".into(), |e| e.to_string_lossy().into_owned());
    first.with_file_name(format!("{stem}-{n:03}.{ext}"))
}

fn write(file: &mut McapLog, record: &Record, kinematics: &Kinematics) -> Result<(), RecordError> {
    match record {
        Record::Frame(f) => {
            file.frame(f)?;
            if file.scene_due(f.time_ns) {
                file.scene(f.time_ns, &sim_backend::scene::frame_scene(kinematics, f))?;
            }
            Ok(())
        }
        Record::Command(t, c) => file.command(*t, c),
        Record::Status(t, s) => file.status(*t, s),
    }
}

fn run(rx: Receiver<Msg>, mut file: McapLog, cfg: &RecordConfig) -> Result<RecordStats, RecordError> {
    let mut stats = RecordStats { files: 1, ..RecordStats::default() };
    let rotate_bytes = u64::from(cfg.rotate_mib.max(1)) << 20;
    let mut flushed = Instant::now();
    let kinematics = Kinematics::hoap2();
    loop {
        match rx.recv_timeout(FLUSH_EVERY) {
            Ok(Msg::Record(record)) => {
                write(&mut file, &record, &kinematics)?;
                stats.written += 1;
            }
            Ok(Msg::End) | Err(RecvTimeoutError::Disconnected) => break,
            Err(RecvTimeoutError::Timeout) => {}
        }
        if file.bytes() >= rotate_bytes {
            let next = McapLog::create(&rotated_path(&cfg.path, stats.files))?;
            std::mem::replace(&mut file, next).finish()?;
            stats.files += 1;
        } else if flushed.elapsed() >= FLUSH_EVERY {
            file.flush()?;
            flushed = Instant::now();
        }
    }
    file.finish()?;
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::rotated_path;
    use std::path::Path;

    #[test]
    fn rotated_files_are_numbered_beside_the_first() {
        assert_eq!(rotated_path(Path::new("/r/run.mcap"), 0), Path::new("/r/run.mcap"));
        assert_eq!(rotated_path(Path::new("/r/run.mcap"), 2), Path::new("/r/run-002.mcap"));
    }
}
