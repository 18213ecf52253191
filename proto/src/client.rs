//! An async TCP client for the robot-server: connect, hand-shake, then send and receive.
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

use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{TcpStream, ToSocketAddrs};
use tokio_util::codec::{FramedRead, FramedWrite};

use crate::codec::{ClientCodec, CodecError};
use crate::msg::{ClientMsg, Hello, HelloReply, RejectReason, ServerMsg, Welcome};

/// How long [`Client::connect`] waits for the server's answer to the hello.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(5);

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

impl Client {
    /// Connects (with TCP_NODELAY), sends `hello` and waits for the server's answer.
    pub async fn connect(addr: impl ToSocketAddrs, hello: Hello) -> Result<Client, ClientError> {
        let stream = TcpStream::connect(addr).await.map_err(ClientError::Connect)?;
        stream.set_nodelay(true).map_err(ClientError::Connect)?;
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

    /// Splits the connection so that one task can send while another receives.
    pub fn split(self) -> (ClientReader, ClientWriter, Welcome) {
        (self.reader, self.writer, self.welcome)
    }
}
