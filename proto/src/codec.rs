//! Framing: a 2-byte big-endian length, then that many bytes of postcard.
//!
//! A frame carries exactly one message. The length may not exceed [`MAX_FRAME_LEN`]: a longer
//! prefix is refused before any of its payload is read or buffered, so a peer can never make
//! this side allocate more than one maximal frame. Decoding refuses trailing bytes, another
//! protocol version, and any value that fails [`Validate`], each with its own [`DecodeError`].

use std::io;
use std::marker::PhantomData;

use bytes::{Buf, BufMut, BytesMut};
use serde::{Serialize, de::DeserializeOwned};
use tokio_util::codec::{Decoder, Encoder};

use crate::msg::{ClientMsg, PROTOCOL_VERSION, ServerMsg, Validate, ValueError};

/// Largest payload of one frame, in bytes (the biggest message, a sensor frame, takes at most 812).
pub const MAX_FRAME_LEN: usize = 1024;
/// Size of the length prefix.
pub const LENGTH_PREFIX_LEN: usize = 2;

/// Why a frame could not be turned into a message.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// The length prefix announces more than [`MAX_FRAME_LEN`] bytes.
    #[error("frame of {len} bytes exceeds the {MAX_FRAME_LEN}-byte limit")]
    TooLong {
        /// The announced length.
        len: usize,
    },
    /// The stream ended inside a frame.
    #[error("stream ended inside a frame: {have} of {need} bytes received")]
    Truncated {
        /// Bytes received of the frame, prefix included.
        have: usize,
        /// Bytes the frame needs, prefix included.
        need: usize,
    },
    /// The payload is not a message of this protocol.
    #[error("malformed message: {0}")]
    Malformed(#[from] postcard::Error),
    /// The payload holds a message and then more bytes.
    #[error("{0} trailing bytes after the message")]
    TrailingBytes(usize),
    /// The message decoded but breaks a range rule (or speaks another version).
    #[error(transparent)]
    Invalid(#[from] ValueError),
}

/// Why a message could not be framed.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    /// The message breaks a range rule; it was not sent.
    #[error("refusing to send an invalid message: {0}")]
    Invalid(#[from] ValueError),
    /// The message does not fit in [`MAX_FRAME_LEN`] bytes.
    #[error("message does not fit in a {MAX_FRAME_LEN}-byte frame: {0}")]
    TooLong(postcard::Error),
}

/// A message type that travels in frames.
pub trait WireMessage: Serialize + DeserializeOwned + Validate + Sized {
    /// Decodes one payload (without its length prefix).
    fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        if let Some(got) = Self::peek_version(payload)
            && got != PROTOCOL_VERSION
        {
            return Err(ValueError::UnknownVersion { got }.into());
        }
        let (msg, rest) = postcard::take_from_bytes::<Self>(payload)?;
        if !rest.is_empty() {
            return Err(DecodeError::TrailingBytes(rest.len()));
        }
        msg.validate()?;
        Ok(msg)
    }

    /// Encodes one payload into `buf` and returns its length.
    fn encode_into(&self, buf: &mut [u8; MAX_FRAME_LEN]) -> Result<usize, EncodeError> {
        self.validate()?;
        postcard::to_slice(self, buf).map(|s| s.len()).map_err(EncodeError::TooLong)
    }

    /// The protocol version a handshake payload announces, read without decoding the rest, so
    /// that a peer of another version gets a version error rather than a decode error.
    fn peek_version(payload: &[u8]) -> Option<u16>;
}

/// Reads a postcard varint `u16` from the front of `bytes`.
fn varint_u16(bytes: &[u8]) -> Option<u16> {
    let mut value: u32 = 0;
    for (i, b) in bytes.iter().take(3).enumerate() {
        value |= u32::from(b & 0x7f) << (7 * i);
        if b & 0x80 == 0 {
            return u16::try_from(value).ok();
        }
    }
    None
}

impl WireMessage for ClientMsg {
    fn peek_version(payload: &[u8]) -> Option<u16> {
        // ClientMsg::Hello is variant 0 and its first field is the version.
        match payload {
            [0, rest @ ..] => varint_u16(rest),
            _ => None,
        }
    }
}

impl WireMessage for ServerMsg {
    fn peek_version(payload: &[u8]) -> Option<u16> {
        // ServerMsg::HelloReply(HelloReply::Accepted(Welcome { version, .. })) is [0, 0, version].
        // A rejection (variant 1) may carry any version: it tells the client the server's.
        match payload {
            [0, 0, rest @ ..] => varint_u16(rest),
            _ => None,
        }
    }
}

/// Writes `msg` as one frame (prefix and payload) at the end of `dst`.
pub fn encode_frame<M: WireMessage>(msg: &M, dst: &mut BytesMut) -> Result<(), EncodeError> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let len = msg.encode_into(&mut buf)?;
    dst.reserve(LENGTH_PREFIX_LEN + len);
    // len <= MAX_FRAME_LEN = 1024, so it fits in u16.
    dst.put_u16(len as u16);
    dst.put_slice(&buf[..len]);
    Ok(())
}

/// `msg` as one complete frame.
pub fn frame_bytes<M: WireMessage>(msg: &M) -> Result<bytes::Bytes, EncodeError> {
    let mut dst = BytesMut::new();
    encode_frame(msg, &mut dst)?;
    Ok(dst.freeze())
}

/// Error of a framed stream: the transport failed, or a frame was bad.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    /// The socket failed.
    #[error("connection failed: {0}")]
    Io(#[from] io::Error),
    /// A received frame was bad.
    #[error(transparent)]
    Decode(#[from] DecodeError),
    /// A message to send was bad.
    #[error(transparent)]
    Encode(#[from] EncodeError),
}

/// A tokio-util codec that decodes `In` frames and encodes `Out` frames.
pub struct Codec<In, Out> {
    _types: PhantomData<fn(Out) -> In>,
}

impl<In, Out> Default for Codec<In, Out> {
    fn default() -> Self {
        Codec { _types: PhantomData }
    }
}

/// The server's side: reads [`ClientMsg`], writes [`ServerMsg`].
pub type ServerCodec = Codec<ClientMsg, ServerMsg>;
/// A client's side: reads [`ServerMsg`], writes [`ClientMsg`].
pub type ClientCodec = Codec<ServerMsg, ClientMsg>;

impl<In: WireMessage, Out> Decoder for Codec<In, Out> {
    type Item = In;
    type Error = CodecError;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<In>, CodecError> {
        if src.len() < LENGTH_PREFIX_LEN {
            return Ok(None);
        }
        let len = usize::from(u16::from_be_bytes([src[0], src[1]]));
        if len > MAX_FRAME_LEN {
            return Err(DecodeError::TooLong { len }.into());
        }
        let need = LENGTH_PREFIX_LEN + len;
        if src.len() < need {
            src.reserve(need - src.len());
            return Ok(None);
        }
        src.advance(LENGTH_PREFIX_LEN);
        let payload = src.split_to(len);
        Ok(Some(In::decode(&payload)?))
    }

    fn decode_eof(&mut self, src: &mut BytesMut) -> Result<Option<In>, CodecError> {
        match self.decode(src)? {
            Some(msg) => Ok(Some(msg)),
            None if src.is_empty() => Ok(None),
            None => {
                let need = if src.len() >= LENGTH_PREFIX_LEN {
                    LENGTH_PREFIX_LEN + usize::from(u16::from_be_bytes([src[0], src[1]]))
                } else {
                    LENGTH_PREFIX_LEN
                };
                Err(DecodeError::Truncated { have: src.len(), need }.into())
            }
        }
    }
}

impl<In, Out: WireMessage> Encoder<&Out> for Codec<In, Out> {
    type Error = CodecError;

    fn encode(&mut self, msg: &Out, dst: &mut BytesMut) -> Result<(), CodecError> {
        Ok(encode_frame(msg, dst)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::JointAngles;
    use crate::msg::{Hello, JointCommand, Role};

    fn frame_of(msg: &ClientMsg) -> BytesMut {
        let mut b = BytesMut::new();
        encode_frame(msg, &mut b).expect("valid message");
        b
    }

    #[test]
    fn frames_split_anywhere_decode_once() {
        let mut target_rad = JointAngles::splat(0.0);
        target_rad[crate::Joint::LlegJoint4] = 0.7;
        let msg = ClientMsg::Command(JointCommand { seq: 7, horizon_us: 8000, target_rad });
        let whole = frame_of(&msg);
        for cut in 0..whole.len() {
            let mut codec = ServerCodec::default();
            let mut buf = BytesMut::from(&whole[..cut]);
            assert!(codec.decode(&mut buf).expect("partial frame is fine").is_none());
            buf.extend_from_slice(&whole[cut..]);
            assert_eq!(codec.decode(&mut buf).expect("complete frame"), Some(msg.clone()));
            assert!(buf.is_empty());
        }
    }

    #[test]
    fn oversized_prefix_is_refused_before_the_payload_arrives() {
        let mut codec = ServerCodec::default();
        let mut buf = BytesMut::from(&[0xff, 0xff][..]);
        assert!(matches!(codec.decode(&mut buf), Err(CodecError::Decode(DecodeError::TooLong { len: 65535 }))));
        assert!(buf.capacity() < 4096, "must not reserve for the announced length");
    }

    #[test]
    fn trailing_bytes_and_garbage_are_typed_errors() {
        let payload = {
            let mut b = [0u8; MAX_FRAME_LEN];
            let n = ClientMsg::Arm.encode_into(&mut b).expect("valid");
            b[..n].to_vec()
        };
        let mut with_tail = payload.clone();
        with_tail.push(0);
        assert!(matches!(ClientMsg::decode(&with_tail), Err(DecodeError::TrailingBytes(1))));
        assert!(matches!(ClientMsg::decode(&[0x55, 0x12]), Err(DecodeError::Malformed(_))));
        assert!(matches!(ClientMsg::decode(&[]), Err(DecodeError::Malformed(_))));
    }

    #[test]
    fn other_versions_are_named_even_when_the_rest_differs() {
        // A version-4 hello with fields this version does not know.
        let payload = [0u8, 4, 0, 0, 9, 9, 9];
        assert!(matches!(
            ClientMsg::decode(&payload),
            Err(DecodeError::Invalid(ValueError::UnknownVersion { got: 4 }))
        ));
        // A big version number as a multi-byte varint.
        let payload = [0u8, 0xac, 0x02, 0, 0];
        assert!(matches!(
            ClientMsg::decode(&payload),
            Err(DecodeError::Invalid(ValueError::UnknownVersion { got: 300 }))
        ));
        let ok = ClientMsg::Hello(Hello::new(Role::Controller, None));
        let b = frame_of(&ok);
        assert_eq!(ClientMsg::decode(&b[2..]).expect("current version"), ok);
    }

    #[test]
    fn truncated_stream_is_reported_at_eof() {
        let whole = frame_of(&ClientMsg::Ping(5));
        let mut codec = ServerCodec::default();
        let mut buf = BytesMut::from(&whole[..whole.len() - 1]);
        assert!(matches!(codec.decode_eof(&mut buf), Err(CodecError::Decode(DecodeError::Truncated { .. }))));
    }

    #[test]
    fn invalid_messages_are_not_sent() {
        let mut target = JointAngles::splat(0.0);
        target.0[0] = 3.0;
        let msg = ClientMsg::Command(JointCommand { seq: 1, horizon_us: 0, target_rad: target });
        assert!(matches!(encode_frame(&msg, &mut BytesMut::new()), Err(EncodeError::Invalid(_))));
    }
}
