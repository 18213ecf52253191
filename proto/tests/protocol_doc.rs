//! `docs/protocol.md` is the protocol's specification: its hex examples must decode to the
//! messages they describe, and re-encode to the same bytes.
//!
//! Each example in the document is a fenced `hex` block right after a line
//! `<!-- example: NAME -->`. `PROTOCOL_DOC_PRINT=1 cargo test -p proto --test protocol_doc --
//! --nocapture` prints the current encoding of every example, for updating the document.

use proto::codec::{LENGTH_PREFIX_LEN, WireMessage, frame_bytes};
use proto::msg::*;
use proto::{Joint, JointAngles, JointMap};

#[allow(clippy::large_enum_variant)] // Test data, built once.
enum Example {
    Client(ClientMsg),
    Server(ServerMsg),
}

fn crouch() -> JointAngles {
    // The first pose of the vendor walk: hip pitch −20°, knee 40°, ankle −22°, arms down.
    let mut a = JointAngles::splat(0.0);
    for (j, deg) in [
        (Joint::LlegJoint3, -20.0),
        (Joint::LlegJoint4, 40.0),
        (Joint::LlegJoint5, -22.0),
        (Joint::RlegJoint3, -20.0),
        (Joint::RlegJoint4, 40.0),
        (Joint::RlegJoint5, -22.0),
        (Joint::LarmJoint1, 90.0),
        (Joint::RarmJoint1, 90.0),
    ] {
        a[j] = f64::to_radians(deg);
    }
    a
}

fn examples() -> Vec<(&'static str, Example)> {
    use Example::*;
    let frame = SensorFrame {
        seq: 1500,
        time_ns: 1_500_000_000,
        state: ServerState::Armed,
        fault: None,
        joint_angle_rad: crouch(),
        joint_velocity_rad_s: JointMap::splat(0.0),
        joint_target_rad: crouch(),
        gyro_rad_s: [0.0137, -0.0081, 0.0042],
        accel_m_s2: [0.0, 0.0, 9.81],
        tilt: Tilt { roll_rad: 0.0, pitch_rad: 0.0 },
        foot_force_n: [35.0, 35.0],
        last_command_seq: 42,
        health: LoopHealth { cycles: 1500, overruns: 0, worst_lateness_us: 87, worst_compute_us: 312 },
        truth: Some(GroundTruth {
            position_m: [0.25, 0.0, 0.27],
            roll_pitch_yaw_rad: [0.0; 3],
            velocity_m_s: [0.0; 3],
            fallen: false,
        }),
    };
    vec![
        ("hello_controller", Client(ClientMsg::Hello(Hello::new(Role::Controller, None)))),
        ("hello_observer_token", Client(ClientMsg::Hello(Hello::new(Role::Observer, Some("s3cret".into()))))),
        ("command", Client(ClientMsg::Command(JointCommand { seq: 42, horizon_us: 8000, target_rad: crouch() }))),
        ("arm", Client(ClientMsg::Arm)),
        ("disarm", Client(ClientMsg::Disarm)),
        ("reset", Client(ClientMsg::Reset)),
        ("push", Client(ClientMsg::Push(Push { force_n: [0.0, 20.0, 0.0], duration_us: 100_000 }))),
        ("ping", Client(ClientMsg::Ping(7))),
        ("status_request", Client(ClientMsg::StatusRequest)),
        (
            "welcome",
            Server(ServerMsg::HelloReply(HelloReply::Accepted(Welcome {
                version: PROTOCOL_VERSION,
                session: 3,
                role: Role::Controller,
                period_us: 1000,
                backend: BackendKind::Sim,
                capabilities: Capabilities { reset: true, push: true },
            }))),
        ),
        (
            "rejected",
            Server(ServerMsg::HelloReply(HelloReply::Rejected(Rejection {
                version: PROTOCOL_VERSION,
                reason: RejectReason::ControllerPresent,
            }))),
        ),
        ("frame", Server(ServerMsg::Frame(frame))),
        (
            "status",
            Server(ServerMsg::Status(StatusReport {
                state: ServerState::Faulted,
                fault: Some(Fault::WatchdogTimeout),
                rt: RtStatus {
                    fifo_priority: Some(80),
                    memory_locked: true,
                    cpu: Some(1),
                    cpu_dma_latency_us: Some(0),
                },
                health: LoopHealth { cycles: 20_000, overruns: 2, worst_lateness_us: 412, worst_compute_us: 95 },
                timing: LoopTiming {
                    lateness_p50_us: 14,
                    lateness_p99_us: 49,
                    lateness_max_us: 412,
                    compute_p50_us: 6,
                    compute_p99_us: 11,
                    compute_max_us: 95,
                },
                controller_connected: true,
            })),
        ),
        ("error", Server(ServerMsg::Error(ErrorReport::new(ErrorCode::WrongState, "not armed")))),
        ("pong", Server(ServerMsg::Pong { nonce: 7, time_ns: 1_234_567 })),
    ]
}

fn encode(e: &Example) -> Vec<u8> {
    match e {
        Example::Client(m) => frame_bytes(m).expect("valid").to_vec(),
        Example::Server(m) => frame_bytes(m).expect("valid").to_vec(),
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .chunks(16)
        .map(|row| row.iter().map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" "))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `(name, bytes)` of every example block in the document.
fn doc_examples(doc: &str) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut lines = doc.lines();
    while let Some(line) = lines.next() {
        let Some(name) = line.trim().strip_prefix("<!-- example: ").and_then(|r| r.strip_suffix(" -->")) else {
            continue;
        };
        assert_eq!(lines.next().map(str::trim), Some("```hex"), "example {name}: a ```hex block must follow");
        let mut bytes = Vec::new();
        for l in lines.by_ref() {
            if l.trim() == "```" {
                break;
            }
            for tok in l.split_whitespace() {
                bytes.push(u8::from_str_radix(tok, 16).unwrap_or_else(|_| panic!("example {name}: bad hex {tok:?}")));
            }
        }
        out.push((name.to_owned(), bytes));
    }
    out
}

#[test]
fn hex_examples_in_the_protocol_document_decode() {
    let doc = include_str!("../../docs/protocol.md");
    let expected = examples();
    if std::env::var_os("PROTOCOL_DOC_PRINT").is_some() {
        for (name, e) in &expected {
            println!("<!-- example: {name} -->\n```hex\n{}\n```\n", hex(&encode(e)));
        }
    }
    let found = doc_examples(doc);
    let names: Vec<_> = found.iter().map(|(n, _)| n.as_str()).collect();
    for (name, _) in &expected {
        assert!(names.contains(name), "docs/protocol.md has no example {name}");
    }
    for (name, bytes) in &found {
        let (_, e) = expected.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("unknown example {name}"));
        let len = usize::from(u16::from_be_bytes([bytes[0], bytes[1]]));
        assert_eq!(len + LENGTH_PREFIX_LEN, bytes.len(), "example {name}: the length prefix is wrong");
        let payload = &bytes[LENGTH_PREFIX_LEN..];
        match e {
            Example::Client(m) => assert_eq!(&ClientMsg::decode(payload).expect(name), m, "example {name}"),
            Example::Server(m) => assert_eq!(&ServerMsg::decode(payload).expect(name), m, "example {name}"),
        }
        assert_eq!(&encode(e), bytes, "example {name}: re-encoding differs");
    }
}

#[test]
fn the_joint_limit_table_in_the_protocol_document_is_the_servers() {
    let doc = include_str!("../../docs/protocol.md");
    let table = doc.split("<!-- joint-limits -->").nth(1).expect("docs/protocol.md has no joint-limit table");
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2) // the header and its rule
        .map(|l| l.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    assert_eq!(rows.len(), proto::JOINT_COUNT);
    for (i, row) in rows.iter().enumerate() {
        let joint = Joint::from_index(i).expect("index");
        let limits = joint.limits();
        assert_eq!(row[0], i.to_string());
        assert_eq!(row[1], joint.name(), "row {i}");
        let parse = |s: &str| s.parse::<f64>().unwrap_or_else(|e| panic!("row {i}: {s}: {e}"));
        assert_eq!((parse(row[2]), parse(row[3])), (limits.min_rad, limits.max_rad), "{}", joint.name());
    }
}
