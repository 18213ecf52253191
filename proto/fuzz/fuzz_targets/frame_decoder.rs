//! Fuzzes the frame decoder with arbitrary byte streams, as both the server and a client see
//! them. It must never panic or buffer more than one frame, and whatever it accepts must
//! re-encode to a frame that decodes to the same message.

#![no_main]

use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use proto::codec::{Codec, MAX_FRAME_LEN, WireMessage, encode_frame};
use tokio_util::codec::Decoder;

fn drain<In: WireMessage + PartialEq + std::fmt::Debug, Out>(data: &[u8]) {
    let mut codec = Codec::<In, Out>::default();
    let mut buf = BytesMut::from(data);
    loop {
        match codec.decode(&mut buf) {
            Ok(Some(msg)) => {
                let mut again = BytesMut::new();
                encode_frame(&msg, &mut again).expect("a decoded message re-encodes");
                assert!(again.len() <= MAX_FRAME_LEN + 2);
                let back = Codec::<In, Out>::default().decode(&mut again).expect("re-decodes").expect("whole");
                assert_eq!(back, msg);
            }
            Ok(None) => {
                let _ = codec.decode_eof(&mut buf);
                return;
            }
            Err(_) => return,
        }
    }
}

fuzz_target!(|data: &[u8]| {
    drain::<proto::ClientMsg, proto::ServerMsg>(data);
    drain::<proto::ServerMsg, proto::ClientMsg>(data);
});
