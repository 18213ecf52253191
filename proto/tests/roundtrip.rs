//! Property test: every valid message survives encode → frame → decode unchanged, and every
//! frame fits the maximum frame size.

use bytes::BytesMut;
use proptest::prelude::*;
use proto::codec::{ClientCodec, MAX_FRAME_LEN, ServerCodec, encode_frame};
use proto::msg::*;
use proto::{JOINT_COUNT, Joint, JointAngles, JointMap};
use tokio_util::codec::Decoder;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![-1e6..1e6f64, Just(0.0), Just(-0.0), Just(f64::MIN_POSITIVE), Just(f64::MAX), Just(f64::MIN)]
}

fn within_limits() -> impl Strategy<Value = JointAngles> {
    proptest::array::uniform25(0.0..=1.0f64).prop_map(|fr| {
        let mut a = JointAngles::splat(0.0);
        for (j, f) in Joint::ALL.iter().zip(fr) {
            let l = j.limits();
            a[*j] = l.min_rad + f * (l.max_rad - l.min_rad);
        }
        a
    })
}

fn joint_map() -> impl Strategy<Value = JointMap<f64>> {
    proptest::collection::vec(finite(), JOINT_COUNT).prop_map(|v| {
        let mut m = JointMap::splat(0.0);
        m.0.copy_from_slice(&v);
        m
    })
}

fn role() -> impl Strategy<Value = Role> {
    prop_oneof![Just(Role::Controller), Just(Role::Observer)]
}

fn state() -> impl Strategy<Value = ServerState> {
    prop_oneof![
        Just(ServerState::Calibrating),
        Just(ServerState::Disarmed),
        Just(ServerState::Armed),
        Just(ServerState::Faulted)
    ]
}

fn fault() -> impl Strategy<Value = Option<Fault>> {
    proptest::option::of(prop_oneof![
        Just(Fault::WatchdogTimeout),
        Just(Fault::ControllerDisconnected),
        Just(Fault::BackendFailure)
    ])
}

fn health() -> impl Strategy<Value = LoopHealth> {
    (any::<u64>(), any::<u64>(), any::<u32>(), any::<u32>()).prop_map(
        |(cycles, overruns, worst_lateness_us, worst_compute_us)| LoopHealth {
            cycles,
            overruns,
            worst_lateness_us,
            worst_compute_us,
        },
    )
}

fn timing() -> impl Strategy<Value = LoopTiming> {
    proptest::array::uniform6(any::<u32>()).prop_map(|t| LoopTiming {
        lateness_p50_us: t[0],
        lateness_p99_us: t[1],
        lateness_max_us: t[2],
        compute_p50_us: t[3],
        compute_p99_us: t[4],
        compute_max_us: t[5],
    })
}

fn client_msg() -> impl Strategy<Value = ClientMsg> {
    prop_oneof![
        (role(), proptest::option::of("[ -~]{0,64}")).prop_map(|(r, t)| ClientMsg::Hello(Hello::new(r, t))),
        (1..=u64::MAX, 0..=MAX_HORIZON_US, within_limits()).prop_map(|(seq, horizon_us, target_rad)| {
            ClientMsg::Command(JointCommand { seq, horizon_us, target_rad })
        }),
        Just(ClientMsg::Arm),
        Just(ClientMsg::Disarm),
        Just(ClientMsg::Reset),
        (proptest::array::uniform3(-57.0..57.0f64), 1..=MAX_PUSH_DURATION_US)
            .prop_map(|(force_n, duration_us)| ClientMsg::Push(Push { force_n, duration_us })),
        any::<u64>().prop_map(ClientMsg::Ping),
        Just(ClientMsg::StatusRequest),
    ]
}

fn truth() -> impl Strategy<Value = Option<GroundTruth>> {
    proptest::option::of(
        (
            proptest::array::uniform3(finite()),
            proptest::array::uniform3(finite()),
            proptest::array::uniform3(finite()),
            any::<bool>(),
        )
            .prop_map(|(position_m, roll_pitch_yaw_rad, velocity_m_s, fallen)| GroundTruth {
                position_m,
                roll_pitch_yaw_rad,
                velocity_m_s,
                fallen,
            }),
    )
}

fn frame() -> impl Strategy<Value = SensorFrame> {
    (
        (any::<u64>(), any::<u64>(), state(), fault()),
        (joint_map(), joint_map(), joint_map()),
        (proptest::array::uniform3(finite()), proptest::array::uniform3(finite()), finite(), finite()),
        (proptest::array::uniform2(finite()), any::<u64>(), health(), truth()),
    )
        .prop_map(
            |((seq, time_ns, state, fault), (a, v, t), (gyro, accel, roll, pitch), (feet, last, health, truth))| {
                SensorFrame {
                    seq,
                    time_ns,
                    state,
                    fault,
                    joint_angle_rad: a,
                    joint_velocity_rad_s: v,
                    joint_target_rad: t,
                    gyro_rad_s: gyro,
                    accel_m_s2: accel,
                    tilt: Tilt { roll_rad: roll, pitch_rad: pitch },
                    foot_force_n: feet,
                    last_command_seq: last,
                    health,
                    truth,
                }
            },
        )
}

fn server_msg() -> impl Strategy<Value = ServerMsg> {
    let welcome = (any::<u32>(), role(), any::<u32>(), 0..3u8, any::<bool>(), any::<bool>()).prop_map(
        |(session, role, period_us, b, reset, push)| {
            ServerMsg::HelloReply(HelloReply::Accepted(Welcome {
                version: PROTOCOL_VERSION,
                session,
                role,
                period_us,
                backend: [BackendKind::Mock, BackendKind::Sim, BackendKind::Hardware][usize::from(b)],
                capabilities: Capabilities { reset, push },
            }))
        },
    );
    let rejection = (any::<u16>(), 0..6u8).prop_map(|(version, r)| {
        let reason = [
            RejectReason::VersionMismatch,
            RejectReason::TokenRequired,
            RejectReason::BadToken,
            RejectReason::ControllerPresent,
            RejectReason::TooManyClients,
            RejectReason::HelloExpected,
        ][usize::from(r)];
        ServerMsg::HelloReply(HelloReply::Rejected(Rejection { version, reason }))
    });
    let status = (
        state(),
        fault(),
        proptest::option::of(1..=99u8),
        any::<bool>(),
        proptest::option::of(any::<u16>()),
        proptest::option::of(any::<u32>()),
    )
        .prop_flat_map(|(state, fault, fifo, locked, cpu, dma)| {
            (health(), timing(), any::<bool>()).prop_map(move |(health, timing, controller_connected)| {
                ServerMsg::Status(StatusReport {
                    state,
                    fault,
                    rt: RtStatus { fifo_priority: fifo, memory_locked: locked, cpu, cpu_dma_latency_us: dma },
                    health,
                    timing,
                    controller_connected,
                })
            })
        });
    let error = (0..7u8, "\\PC{0,50}").prop_map(|(c, d)| {
        let code = [
            ErrorCode::Malformed,
            ErrorCode::NotController,
            ErrorCode::WrongState,
            ErrorCode::Unsupported,
            ErrorCode::StaleCommand,
            ErrorCode::Busy,
            ErrorCode::TooSlow,
        ][usize::from(c)];
        ServerMsg::Error(ErrorReport::new(code, d))
    });
    prop_oneof![
        welcome,
        rejection,
        frame().prop_map(ServerMsg::Frame),
        status,
        error,
        (any::<u64>(), any::<u64>()).prop_map(|(nonce, time_ns)| ServerMsg::Pong { nonce, time_ns }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn client_messages_round_trip(msg in client_msg()) {
        let mut buf = BytesMut::new();
        encode_frame(&msg, &mut buf).expect("valid messages encode");
        prop_assert!(buf.len() <= MAX_FRAME_LEN + 2);
        let decoded = ServerCodec::default().decode(&mut buf).expect("decodes").expect("a whole frame");
        prop_assert_eq!(decoded, msg);
        prop_assert!(buf.is_empty());
    }

    #[test]
    fn server_messages_round_trip(msg in server_msg()) {
        let mut buf = BytesMut::new();
        encode_frame(&msg, &mut buf).expect("valid messages encode");
        prop_assert!(buf.len() <= MAX_FRAME_LEN + 2);
        let decoded = ClientCodec::default().decode(&mut buf).expect("decodes").expect("a whole frame");
        prop_assert_eq!(decoded, msg);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1100)) {
        let mut buf = BytesMut::from(&bytes[..]);
        let _ = ServerCodec::default().decode(&mut buf);
        let mut buf = BytesMut::from(&bytes[..]);
        let _ = ClientCodec::default().decode(&mut buf);
    }
}
