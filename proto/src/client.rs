//! An async TCP client for the robot-server: connect, hand-shake, then send and receive;
//! after a pause, [`Client::drain`] skips to the newest frame, and [`FrameAge`] tells how old
//! a frame is on arrival (docs/protocol.md, "Slow readers and stale frames").
//!
//! ```no_run
//! # async fn demo() -> Result<(), proto::client::ClientError> {
//! use proto::client::Client;
//! use proto::msg::{Hello, Role, ServerMsg};
//! let mut client = Client::connect("127.0.0.1:7200", Hello::new(Role::Observer, None)).await?;
//! if let ServerMsg::Frame(frame) = client.recv().await? {
//!     println!("roll {:.3} rad", frame.tilt.roll_rad);
//! }
//! # Ok(()) }
//! ```

use std::time::{Duration, Instant};

use futures_util::{FutureExt, SinkExt, StreamExt};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{TcpSocket, ToSocketAddrs, lookup_host};
use tokio_util::codec::{FramedRead, FramedWrite};

use crate::codec::{ClientCodec, CodecError};
use crate::msg::{ClientMsg, Hello, HelloReply, RejectReason, SensorFrame, ServerMsg, Welcome};

/// How long [`Client::connect`] waits for the server's answer to the hello.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(5);

/// The receive buffer [`Client::connect`] asks the kernel for. Frames are about 800 bytes, so
/// a client that pauses finds a few tens of them queued rather than hundreds; together with
/// the server's bounded send buffer, that bounds how stale the oldest queued frame can be.
pub const RECV_BUFFER_BYTES: u32 = 16 * 1024;

/// Why a client operation failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The TCP connection could not be made.
    #[error("cannot connect to the robot-server: {0}")]
    Connect(std::io::Error),
    /// Sending or receiving failed.
    #[error(transparent)]
    Codec(#[from] CodecError),
    /// The server refused the hello.
    #[error("the robot-server (protocol version {server_version}) refused the connection: {reason}")]
    Rejected {
        /// Why.
        reason: RejectReason,
        /// The server's protocol version.
        server_version: u16,
    },
    /// The server closed the connection.
    #[error("the robot-server closed the connection")]
    Closed,
    /// The server did not answer the hello in time.
    #[error("the robot-server did not answer the hello within {0:?}")]
    Timeout(Duration),
    /// The server's first message was not an answer to the hello.
    #[error("expected the answer to the hello, got {0}")]
    Unexpected(&'static str),
}

/// The receiving half of a connection.
pub struct ClientReader {
    inner: FramedRead<OwnedReadHalf, ClientCodec>,
}

impl ClientReader {
    /// The next message from the server.
    pub async fn recv(&mut self) -> Result<ServerMsg, ClientError> {
        match self.inner.next().await {
            Some(msg) => Ok(msg?),
            None => Err(ClientError::Closed),
        }
    }

    /// Reads every message that has already arrived, without waiting, and keeps only the
    /// newest frame of them: what a client does after a pause, so that it acts on the present
    /// and not on what queued while it was away. The other messages are kept, in order.
    pub fn drain(&mut self) -> Result<Drained, ClientError> {
        let mut drained = Drained::default();
        // `FramedRead` keeps partial frames in its own buffer, so polling it once and dropping
        // the future loses nothing.
        while let Some(next) = self.inner.next().now_or_never() {
            match next {
                Some(Ok(ServerMsg::Frame(f))) => {
                    drained.frames += 1;
                    drained.newest = Some(f);
                }
                Some(Ok(other)) => drained.other.push(other),
                Some(Err(e)) => return Err(e.into()),
                None => return Err(ClientError::Closed),
            }
        }
        Ok(drained)
    }
}

/// What [`ClientReader::drain`] found.
#[derive(Debug, Default)]
pub struct Drained {
    /// The newest frame, if any arrived.
    pub newest: Option<SensorFrame>,
    /// How many frames were read (all but the newest are skipped).
    pub frames: usize,
    /// The other messages (status reports, errors, pongs), in arrival order.
    pub other: Vec<ServerMsg>,
}

/// Estimates how old a frame is on arrival, from its `time_ns` and the local clock.
///
/// The offset between the two clocks is the smallest seen (the frame that waited least),
/// allowed to grow by [`FrameAge::DRIFT`] of elapsed time so that clocks of two machines that
/// run at slightly different rates do not make fresh frames look old. The first frame counts
/// as fresh, so the estimate is a lower bound: it sees delays that change, not a constant one.
#[derive(Clone, Copy, Debug)]
pub struct FrameAge {
    origin: Instant,
    offset_ns: Option<i128>,
    last_local_ns: i128,
}

impl Default for FrameAge {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameAge {
    /// Drift allowed between the two clocks (100 ppm; crystal clocks are within 50).
    pub const DRIFT: f64 = 1e-4;

    /// An estimator that has seen no frame.
    pub fn new() -> Self {
        Self { origin: Instant::now(), offset_ns: None, last_local_ns: 0 }
    }

    /// Records a frame received now and returns its age.
    pub fn observe(&mut self, frame_time_ns: u64) -> Duration {
        self.observe_at(frame_time_ns, Instant::now())
    }

    /// Records a frame received at `now` and returns its age.
    pub fn observe_at(&mut self, frame_time_ns: u64, now: Instant) -> Duration {
        let local_ns = now.saturating_duration_since(self.origin).as_nanos() as i128;
        let sample = local_ns - i128::from(frame_time_ns);
        let allowed = match self.offset_ns {
            None => sample,
            Some(o) => o + ((local_ns - self.last_local_ns) as f64 * Self::DRIFT) as i128,
        };
        let offset = allowed.min(sample);
        self.offset_ns = Some(offset);
        self.last_local_ns = local_ns;
        Duration::from_nanos(u64::try_from(sample - offset).unwrap_or(u64::MAX))
    }
}

/// The sending half of a connection.
pub struct ClientWriter {
    inner: FramedWrite<OwnedWriteHalf, ClientCodec>,
}

impl ClientWriter {
    /// Sends one message (flushed at once).
    pub async fn send(&mut self, msg: &ClientMsg) -> Result<(), ClientError> {
        Ok(self.inner.send(msg).await?)
    }
}

/// A connection that has completed the handshake.
pub struct Client {
    reader: ClientReader,
    writer: ClientWriter,
    welcome: Welcome,
}

fn kind(msg: &ServerMsg) -> &'static str {
    match msg {
        ServerMsg::HelloReply(_) => "a hello reply",
        ServerMsg::Frame(_) => "a sensor frame",
        ServerMsg::Status(_) => "a status report",
        ServerMsg::Error(_) => "an error report",
        ServerMsg::Pong { .. } => "a pong",
    }
}

/// Connects to the first address that answers, with TCP_NODELAY and a receive buffer of
/// [`RECV_BUFFER_BYTES`].
async fn connect_bounded(addr: impl ToSocketAddrs) -> std::io::Result<tokio::net::TcpStream> {
    let mut last = None;
    for a in lookup_host(addr).await? {
        let socket = if a.is_ipv4() { TcpSocket::new_v4()? } else { TcpSocket::new_v6()? };
        socket.set_recv_buffer_size(RECV_BUFFER_BYTES)?;
        match socket.connect(a).await {
            Ok(stream) => {
                stream.set_nodelay(true)?;
                return Ok(stream);
            }
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::new(std::io::ErrorKind::NotFound, "the address resolved to nothing")))
}

impl Client {
    /// Connects (with TCP_NODELAY and a bounded receive buffer), sends `hello` and waits for the server's answer.
    pub async fn connect(addr: impl ToSocketAddrs, hello: Hello) -> Result<Client, ClientError> {
        let stream = connect_bounded(addr).await.map_err(ClientError::Connect)?;
        let (r, w) = stream.into_split();
        let mut reader = ClientReader { inner: FramedRead::new(r, ClientCodec::default()) };
        let mut writer = ClientWriter { inner: FramedWrite::new(w, ClientCodec::default()) };
        writer.send(&ClientMsg::Hello(hello)).await?;
        let reply = tokio::time::timeout(HANDSHAKE_TIMEOUT, reader.recv())
            .await
            .map_err(|_| ClientError::Timeout(HANDSHAKE_TIMEOUT))??;
        match reply {
            ServerMsg::HelloReply(HelloReply::Accepted(welcome)) => Ok(Client { reader, writer, welcome }),
            ServerMsg::HelloReply(HelloReply::Rejected(r)) => {
                Err(ClientError::Rejected { reason: r.reason, server_version: r.version })
            }
            other => Err(ClientError::Unexpected(kind(&other))),
        }
    }

    /// The server's welcome: session, role, loop period, backend.
    pub fn welcome(&self) -> &Welcome {
        &self.welcome
    }

    /// Sends one message.
    pub async fn send(&mut self, msg: &ClientMsg) -> Result<(), ClientError> {
        self.writer.send(msg).await
    }

    /// The next message from the server.
    pub async fn recv(&mut self) -> Result<ServerMsg, ClientError> {
        self.reader.recv().await
    }

    /// Reads what has arrived without waiting; see [`ClientReader::drain`].
    pub fn drain(&mut self) -> Result<Drained, ClientError> {
        self.reader.drain()
    }

    /// Splits the connection so that one task can send while another receives.
    pub fn split(self) -> (ClientReader, ClientWriter, Welcome) {
        (self.reader, self.writer, self.welcome)
    }
}
