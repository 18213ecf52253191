//! A controller session with a robot-server: the handshake and arming sequence, and the
//! errors a controller must act on.

use std::time::Duration;

use proto::client::{Client, ClientError};
use proto::msg::{ClientMsg, ErrorReport, Hello, Role, SensorFrame, ServerMsg, ServerState};

/// Why a remote session failed.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    /// The connection or the protocol failed.
    #[error(transparent)]
    Client(#[from] ClientError),
    /// The server did not reach a state in time.
    #[error("the robot-server did not reach {want:?} within {timeout:?} (last state {last:?})")]
    StateTimeout {
        /// The state waited for.
        want: ServerState,
        /// How long.
        timeout: Duration,
        /// The last state seen.
        last: Option<ServerState>,
    },
    /// The server latched a fault.
    #[error("the robot-server latched a fault: {0}")]
    Fault(String),
    /// The server refused a request.
    #[error("the robot-server refused a request: {0:?}: {1}")]
    Refused(proto::msg::ErrorCode, String),
}

/// Connects as the controller.
pub async fn connect(server: &str, token: Option<String>) -> Result<Client, RemoteError> {
    Ok(Client::connect(server, Hello::new(Role::Controller, token)).await?)
}

/// Reads until a frame shows `want`; returns that frame.
pub async fn wait_for_state(
    client: &mut Client,
    want: ServerState,
    timeout: Duration,
) -> Result<SensorFrame, RemoteError> {
    let mut last = None;
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        let msg = match tokio::time::timeout_at(deadline, client.recv()).await {
            Ok(m) => m?,
            Err(_) => return Err(RemoteError::StateTimeout { want, timeout, last }),
        };
        match msg {
            ServerMsg::Frame(f) => {
                if f.state == want {
                    return Ok(f);
                }
                last = Some(f.state);
            }
            ServerMsg::Error(ErrorReport { code, detail }) => return Err(RemoteError::Refused(code, detail)),
            _ => {}
        }
    }
}

/// Resets a simulated robot if the server can, waits for calibration, and arms.
pub async fn prepare(client: &mut Client) -> Result<SensorFrame, RemoteError> {
    let timeout = Duration::from_secs(10);
    if client.welcome().capabilities.reset {
        // A reset leaves the server disarmed (or faulted, if a fault was latched).
        client.send(&ClientMsg::Reset).await?;
    }
    let first = loop {
        match client.recv().await? {
            ServerMsg::Frame(f) if f.state != ServerState::Calibrating => break f,
            ServerMsg::Frame(_) => {}
            ServerMsg::Error(e) => return Err(RemoteError::Refused(e.code, e.detail)),
            _ => {}
        }
    };
    if first.state != ServerState::Armed {
        client.send(&ClientMsg::Arm).await?;
    }
    wait_for_state(client, ServerState::Armed, timeout).await
}
