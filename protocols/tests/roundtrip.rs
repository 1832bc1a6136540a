//! Property tests: every codec reads back what it writes.

use proptest::collection::vec;
use proptest::prelude::*;
use pum_protocols::arrayvec::ArrayVec;
use pum_protocols::can::{
    CanFrame, Emcy, EncoderSample, EncoderStatus, ForceSample, ForceStatus, Heartbeat, Message,
    Nmt, NmtCommand, NmtState, Node, Sync, SyncCounter, from_frame, to_frame,
};
use pum_protocols::candump::{self, Timestamp};
use pum_protocols::embedded_can::{ExtendedId, Frame, Id, StandardId};
use pum_protocols::gcs::reply::{self, Shortest};
use pum_protocols::gcs::{
    AnswerAssembler, Axes, Axis, Command, CommandError, CommandLevel, CommandSplitter,
    DataRecorderConfig, GcsArray, HelpEntry, Idn, InterfaceSetting, MAX_AXES, MotionMask,
    ParamSetting, ParamValue, ParameterHelp, PerAxis, Readiness, Received, RecorderHelp,
    RecorderRead, RecorderTrigger, SaveParameters, SingleByte, Status, StoreInterface,
    StoreParameters, SyntaxVersion, Token, TriggerSetting, answer,
};
use pum_protocols::slcan;

// ---------- GCS strategies ----------

fn names<T>(items: &[(Axis, T)]) -> Vec<Axis> {
    items.iter().map(|p| p.0).collect()
}

fn axis() -> impl Strategy<Value = Axis> {
    "[A-Za-z0-9_-]{1,8}".prop_map(|s| Axis::new(&s).unwrap())
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |x| x.is_finite()),
        -20.0..20.0f64,
        (-1_000_000i64..1_000_000).prop_map(|n| n as f64 / 1e4),
    ]
}

fn token() -> impl Strategy<Value = Token> {
    "[!-~]{1,32}".prop_map(|s| Token::new(&s).unwrap())
}

/// A text parameter value must not look like a number, or it reads back as one.
fn text_value() -> impl Strategy<Value = Token> {
    "[A-Za-z_][!-~]{0,31}".prop_map(|s| Token::new(&s).unwrap())
}

fn axes() -> impl Strategy<Value = Axes> {
    vec(axis(), 0..=MAX_AXES).prop_map(|v| v.into_iter().collect())
}

fn per_axis<T: std::fmt::Debug>(
    value: impl Strategy<Value = T>,
) -> impl Strategy<Value = PerAxis<T>> {
    vec((axis(), value), 1..=MAX_AXES).prop_map(|v| v.into_iter().collect())
}

fn param_value() -> impl Strategy<Value = ParamValue> {
    prop_oneof![
        any::<i64>().prop_map(ParamValue::Int),
        finite().prop_map(ParamValue::Real),
        text_value().prop_map(ParamValue::Text),
    ]
}

fn single_byte() -> impl Strategy<Value = SingleByte> {
    prop::sample::select(SingleByte::ALL.to_vec())
}

fn command() -> impl Strategy<Value = Command> {
    let simple = prop_oneof![
        Just(Command::Idn),
        Just(Command::Csv),
        any::<bool>().prop_map(|all| Command::Sai { all }),
        Just(Command::Hlp),
        Just(Command::Hpa),
        Just(Command::Stp),
        Just(Command::Err),
        Just(Command::Rbt),
        Just(Command::RtrQuery),
        single_byte().prop_map(Command::Single),
        any::<u32>().prop_map(Command::Rtr),
        Just(Command::TnrQuery),
        Just(Command::HdrQuery),
        Just(Command::VerQuery),
        Just(Command::TviQuery),
        Just(Command::SsnQuery),
        Just(Command::CclQuery),
        Just(Command::TioQuery),
    ];
    let queries = (0..24usize, axes()).prop_map(|(i, a)| match i {
        0 => Command::CstQuery(a),
        1 => Command::SvoQuery(a),
        2 => Command::Frf(a),
        3 => Command::Fnl(a),
        4 => Command::Fpl(a),
        5 => Command::FrfQuery(a),
        6 => Command::RonQuery(a),
        7 => Command::MovQuery(a),
        8 => Command::PosQuery(a),
        9 => Command::OntQuery(a),
        10 => Command::TmnQuery(a),
        11 => Command::TmxQuery(a),
        12 => Command::VelQuery(a),
        13 => Command::AccQuery(a),
        14 => Command::DecQuery(a),
        15 => Command::SmoQuery(a),
        16 => Command::LimQuery(a),
        17 => Command::TrsQuery(a),
        18 => Command::Dfh(a),
        19 => Command::DfhQuery(a),
        20 => Command::Goh(a),
        _ => Command::Hlt(a),
    });
    let reals = (0..7usize, per_axis(finite())).prop_map(|(i, v)| match i {
        0 => Command::Pos(v),
        1 => Command::Mov(v),
        2 => Command::Mvr(v),
        3 => Command::Vel(v),
        4 => Command::Acc(v),
        5 => Command::Ste(v),
        _ => Command::Dec(v),
    });
    let settings = prop_oneof![
        per_axis(any::<bool>()).prop_map(Command::Svo),
        per_axis(any::<bool>()).prop_map(Command::Ron),
        per_axis(any::<i32>()).prop_map(Command::Smo),
        per_axis(token()).prop_map(Command::Cst),
        vec((axis(), any::<u32>(), param_value()), 1..=MAX_AXES).prop_map(|v| {
            Command::Spa(
                v.into_iter()
                    .map(|(axis, param, value)| ParamSetting { axis, param, value })
                    .collect(),
            )
        }),
        vec((axis(), any::<u32>()), 0..=MAX_AXES)
            .prop_map(|v| Command::SpaQuery(v.into_iter().collect())),
        per_axis(axis()).prop_map(Command::SaiSet),
        vec((axis(), any::<u32>()), 1..=MAX_AXES)
            .prop_map(|v| Command::SrgQuery(v.into_iter().collect())),
    ];
    let memory = prop_oneof![
        (
            token(),
            vec((axis(), any::<u32>(), param_value()), 1..=MAX_AXES)
        )
            .prop_map(|(password, v)| {
                Command::Sep(StoreParameters {
                    password,
                    settings: v
                        .into_iter()
                        .map(|(axis, param, value)| ParamSetting { axis, param, value })
                        .collect(),
                })
            }),
        vec((axis(), any::<u32>()), 0..=MAX_AXES)
            .prop_map(|v| Command::SepQuery(v.into_iter().collect())),
        vec((axis(), any::<u32>()), 0..=MAX_AXES)
            .prop_map(|v| Command::Rpa(v.into_iter().collect())),
        (token(), vec((axis(), any::<u32>()), 0..=MAX_AXES)).prop_map(|(password, v)| {
            Command::Wpa(SaveParameters {
                password,
                items: v.into_iter().collect(),
            })
        }),
        (any::<u32>(), proptest::option::of(token()))
            .prop_map(|(level, password)| Command::Ccl(CommandLevel { level, password })),
        vec((token(), token()), 1..=MAX_AXES).prop_map(|v| {
            Command::Ifc(
                v.into_iter()
                    .map(|(param, value)| InterfaceSetting { param, value })
                    .collect(),
            )
        }),
        (token(), vec((token(), token()), 1..=MAX_AXES)).prop_map(|(password, v)| {
            Command::Ifs(StoreInterface {
                password,
                settings: v
                    .into_iter()
                    .map(|(param, value)| InterfaceSetting { param, value })
                    .collect(),
            })
        }),
        vec(token(), 0..=MAX_AXES).prop_map(|v| Command::IfcQuery(v.into_iter().collect())),
        vec(token(), 0..=MAX_AXES).prop_map(|v| Command::IfsQuery(v.into_iter().collect())),
    ];
    let io = prop_oneof![
        vec((any::<u32>(), any::<bool>()), 1..=MAX_AXES)
            .prop_map(|v| Command::Dio(v.into_iter().collect())),
        vec((any::<u32>(), any::<bool>()), 1..=MAX_AXES)
            .prop_map(|v| Command::Tro(v.into_iter().collect())),
        vec((any::<u32>(), any::<bool>()), 1..=MAX_AXES)
            .prop_map(|v| Command::Jon(v.into_iter().collect())),
        (0..6usize, vec(any::<u32>(), 0..=MAX_AXES)).prop_map(|(i, v)| {
            let ids = v.into_iter().collect();
            match i {
                0 => Command::DioQuery(ids),
                1 => Command::TroQuery(ids),
                2 => Command::JonQuery(ids),
                3 => Command::DrcQuery(ids),
                4 => Command::DrtQuery(ids),
                _ => Command::DrlQuery(ids),
            }
        }),
        vec((any::<u32>(), any::<u32>(), param_value()), 1..=MAX_AXES).prop_map(|v| {
            Command::Cto(
                v.into_iter()
                    .map(|(line, param, value)| TriggerSetting { line, param, value })
                    .collect(),
            )
        }),
        vec((any::<u32>(), any::<u32>()), 0..=MAX_AXES)
            .prop_map(|v| Command::CtoQuery(v.into_iter().collect())),
    ];
    let recorder = prop_oneof![
        vec((any::<u32>(), axis(), any::<u32>()), 1..=MAX_AXES).prop_map(|v| {
            Command::Drc(
                v.into_iter()
                    .map(|(table, source, option)| DataRecorderConfig {
                        table,
                        source,
                        option,
                    })
                    .collect(),
            )
        }),
        vec((any::<u32>(), any::<u32>(), any::<i64>()), 1..=MAX_AXES).prop_map(|v| {
            Command::Drt(
                v.into_iter()
                    .map(|(table, source, value)| RecorderTrigger {
                        table,
                        source,
                        value,
                    })
                    .collect(),
            )
        }),
        (
            0..3usize,
            any::<u32>(),
            any::<u32>(),
            vec(any::<u32>(), 1..=MAX_AXES)
        )
            .prop_map(|(depth, start, count, tables)| {
                Command::DrrQuery(RecorderRead {
                    start: (depth >= 1).then_some(start),
                    count: (depth >= 1).then_some(count),
                    tables: if depth >= 2 {
                        tables.into_iter().collect()
                    } else {
                        ArrayVec::new()
                    },
                })
            }),
    ];
    prop_oneof![simple, queries, reals, settings, recorder, memory, io]
}

/// Splits `bytes` at the given cut points (sorted, deduplicated, in range).
fn chunks(bytes: &[u8], cuts: &[usize]) -> Vec<Vec<u8>> {
    let mut cuts: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
    cuts.sort_unstable();
    cuts.dedup();
    let mut out = Vec::new();
    let mut start = 0;
    for c in cuts {
        out.push(bytes[start..c].to_vec());
        start = c;
    }
    out.push(bytes[start..].to_vec());
    out
}

fn assemble(stream: &[u8], cuts: &[usize]) -> Vec<Vec<u8>> {
    let mut asm = AnswerAssembler::new();
    let mut out = Vec::new();
    for chunk in chunks(stream, cuts) {
        let mut input = &chunk[..];
        while let Some(answer) = asm.feed(&mut input) {
            out.push(answer.expect("no overflow").to_vec());
        }
    }
    out
}

proptest! {
    #[test]
    fn gcs_command_encode_parse(cmd in command(), address in proptest::option::of(any::<u8>())) {
        let mut bytes = Vec::new();
        let result = match address {
            Some(a) => cmd.encode_addressed(a, &mut bytes),
            None => cmd.encode(&mut bytes),
        };
        match result {
            Ok(()) => {
                prop_assert!(!bytes.contains(&b'\r'));
                if let Command::Single(b) = cmd {
                    prop_assert_eq!(&bytes, &[b.byte()]);
                    prop_assert_eq!(Command::parse(&bytes).unwrap(), cmd);
                } else {
                    prop_assert_eq!(bytes.last(), Some(&b'\n'));
                    let line = &bytes[..bytes.len() - 1];
                    prop_assert!(!line.contains(&b'\n'));
                    prop_assert!(!line.ends_with(b" "));
                    prop_assert!(!line.windows(2).any(|w| w == b"  "));
                    let (got_address, got) = Command::parse_addressed(line).unwrap();
                    prop_assert_eq!(got, cmd);
                    prop_assert_eq!(got_address, address);
                }
            }
            Err(e) => {
                prop_assert!(matches!(e, CommandError::CommandTooLong { .. }), "{e}");
                prop_assert!(bytes.is_empty());
            }
        }
    }

    #[test]
    fn gcs_command_stream_splits_back(cmds in vec(command(), 1..12), cuts in vec(any::<usize>(), 0..20)) {
        let mut stream = Vec::new();
        let mut sent = Vec::new();
        for c in cmds {
            if c.encode(&mut stream).is_ok() {
                sent.push(c);
            }
        }
        let mut splitter = CommandSplitter::new();
        let mut got = Vec::new();
        for chunk in chunks(&stream, &cuts) {
            let mut input = &chunk[..];
            while let Some(r) = splitter.feed(&mut input) {
                got.push(match r.unwrap() {
                    Received::Single(b) => Command::Single(b),
                    Received::Line(line) => Command::parse(line).unwrap(),
                });
            }
        }
        prop_assert_eq!(got, sent);
    }

    #[test]
    fn gcs_per_axis_answers(
        reals in vec((axis(), finite()), 1..=MAX_AXES),
        ints in vec((axis(), any::<i32>()), 1..=MAX_AXES),
        flags in vec((axis(), any::<bool>()), 1..=MAX_AXES),
        texts in vec((axis(), "([ -~]{0,20}[!-~])?"), 1..=MAX_AXES),
        cuts in vec(any::<usize>(), 0..10),
    ) {
        let mut stream = Vec::new();
        let shortest: Vec<(Axis, Shortest)> = reals.iter().map(|&(a, x)| (a, Shortest(x))).collect();
        reply::axis_values(&mut stream, &shortest).unwrap();
        reply::axis_values(&mut stream, &reals).unwrap();
        reply::axis_values(&mut stream, &ints).unwrap();
        reply::axis_values(&mut stream, &flags).unwrap();
        reply::axis_values(&mut stream, &texts).unwrap();
        let answers = assemble(&stream, &cuts);
        prop_assert_eq!(answers.len(), 5);
        let want_axes: Vec<Axis> = names(&reals);
        let exact = answer::axis_values::<f64>(&answers[0], &want_axes).unwrap();
        prop_assert_eq!(exact.as_slice(), reals.as_slice());
        let fixed = answer::axis_values::<f64>(&answers[1], &[]).unwrap();
        for ((a, got), (b, want)) in fixed.iter().zip(&reals) {
            prop_assert_eq!(a, b);
            // Seven decimals are exact to half a unit of the 7th decimal, and the parse of
            // that text to the nearest f64 adds up to one ulp (6e-8 near 3e8: proptest found
            // 292790658.3538514 read back 1 ulp off).
            let tolerance = if want.abs() < 1e9 { 5e-8 + 2.0 * want.abs() * f64::EPSILON } else { 0.0 };
            prop_assert!((got - want).abs() <= tolerance, "{} vs {}", got, want);
        }
        let got_ints = answer::axis_values::<i32>(&answers[2], &names(&ints)).unwrap();
        prop_assert_eq!(got_ints.as_slice(), ints.as_slice());
        let got_flags = answer::axis_values::<bool>(&answers[3], &names(&flags)).unwrap();
        prop_assert_eq!(got_flags.as_slice(), flags.as_slice());
        let got_texts = answer::axis_values::<String>(&answers[4], &names(&texts)).unwrap();
        prop_assert_eq!(got_texts.as_slice(), texts.as_slice());
    }

    #[test]
    fn gcs_param_answers(items in vec((axis(), any::<u32>(), any::<i64>()), 1..=MAX_AXES)) {
        let mut out = Vec::new();
        reply::param_values(&mut out, &items).unwrap();
        let expected: Vec<(Axis, u32)> = items.iter().map(|&(a, p, _)| (a, p)).collect();
        let got = answer::param_values::<i64>(&out, &expected).unwrap();
        prop_assert_eq!(got.as_slice(), items.as_slice());
    }

    #[test]
    fn gcs_register_answers(
        code in any::<i32>(),
        bits in any::<u32>(),
        mask in any::<u32>(),
        ready in any::<bool>(),
        major in any::<u16>(),
        minor in any::<u16>(),
        controller in any::<u8>(),
        cuts in vec(any::<usize>(), 0..10),
    ) {
        let readiness = if ready { Readiness::Ready } else { Readiness::Busy };
        let version = SyntaxVersion { major, minor };
        let mut stream = Vec::new();
        reply::error_code(&mut stream, code).unwrap();
        reply::status(&mut stream, Status::from_bits_retain(bits)).unwrap();
        reply::motion_mask(&mut stream, MotionMask(mask)).unwrap();
        reply::ready(&mut stream, readiness).unwrap();
        reply::syntax_version(&mut stream, version).unwrap();
        reply::daisy_chain_prefix(&mut stream, controller);
        reply::error_code(&mut stream, code).unwrap();
        let a = assemble(&stream, &cuts);
        prop_assert_eq!(a.len(), 6);
        prop_assert_eq!(answer::error_code(&a[0]).unwrap(), code);
        prop_assert_eq!(answer::status(&a[1]).unwrap().bits(), bits);
        prop_assert_eq!(answer::motion_mask(&a[2]).unwrap(), MotionMask(mask));
        prop_assert_eq!(answer::ready(&a[3]).unwrap(), readiness);
        prop_assert_eq!(answer::syntax_version(&a[4]).unwrap(), version);
        prop_assert_eq!(answer::error_code(&a[5]).unwrap(), code);
    }

    #[test]
    fn gcs_list_answers(
        fields in vec("[A-Za-z0-9().&/_-]([ A-Za-z0-9().&/_-]{0,30}[A-Za-z0-9().&/_-])?", 4),
        axis_list in vec(axis(), 1..20),
        help in vec(("[A-Z*#][A-Z0-9?]{0,5}", "([ -~]{0,30}[!-~])?"), 0..20),
        params in vec((any::<u32>(), "[!-~]([\t -~]{0,40}[!-~])?"), 0..20),
        rows in vec(vec(finite(), 1..4), 0..10),
        header in vec(("[A-Z_]{1,12}".prop_filter("REM is a remark", |k| k != "REM"), "[!-~]{1,12}"), 0..5),
        remarks in vec("[!-~]([ -~]{0,20}[!-~])?", 0..3),
        options in vec((any::<u32>(), "[!-~]([ -~]{0,20}[!-~])?"), 0..6),
        extra in vec("[!-\"$-~]([ -~]{0,20}[!-~])?", 0..4),
        keyed in vec(("[A-Za-z0-9_]{1,8}", "[!-<>-~]([ -<>-~]{0,12}[!-<>-~])?"), 1..6),
    ) {
        let idn = Idn {
            vendor: fields[0].clone(),
            model: fields[1].clone(),
            serial: fields[2].clone(),
            firmware: fields[3].clone(),
        };
        let mut out = Vec::new();
        reply::idn(&mut out, &idn).unwrap();
        prop_assert_eq!(answer::idn(&out).unwrap(), idn);

        out.clear();
        reply::axes(&mut out, &axis_list).unwrap();
        prop_assert_eq!(answer::axes(&out).unwrap(), axis_list);

        let entries: Vec<HelpEntry> = help
            .into_iter()
            .map(|(command, description)| HelpEntry { command, description: description.trim().to_owned() })
            .collect();
        out.clear();
        reply::help(&mut out, &entries).unwrap();
        prop_assert_eq!(answer::help(&out).unwrap(), entries);

        let entries: Vec<ParameterHelp> = params
            .into_iter()
            .map(|(id, description)| ParameterHelp { id, description })
            .collect();
        out.clear();
        reply::parameter_help(&mut out, &entries).unwrap();
        prop_assert_eq!(answer::parameter_help(&out).unwrap(), entries);

        let array = GcsArray { remarks, header, rows };
        out.clear();
        reply::gcs_array(&mut out, &array).unwrap();
        prop_assert_eq!(answer::gcs_array(&out).unwrap(), array);

        let n = options.len() / 3;
        let recorder = RecorderHelp {
            record_options: options[..n].to_vec(),
            trigger_options: options[n..2 * n].to_vec(),
            parameters: options[2 * n..].to_vec(),
            additional: extra.into_iter().filter(|l| l.trim() != "end of help").collect(),
        };
        out.clear();
        reply::recorder_help(&mut out, &recorder).unwrap();
        prop_assert_eq!(answer::recorder_help(&out).unwrap(), recorder);

        let keyed: Vec<(String, String)> = keyed
            .into_iter()
            .map(|(k, v)| (k, v.trim().to_owned()))
            .collect();
        out.clear();
        reply::key_values(&mut out, &keyed).unwrap();
        prop_assert_eq!(answer::key_values(&out).unwrap(), keyed);
    }
}

// ---------- CAN strategies ----------

fn can_frame() -> impl Strategy<Value = CanFrame> {
    let id = prop_oneof![
        (0u16..=0x7ff).prop_map(|i| Id::Standard(StandardId::new(i).unwrap())),
        (0u32..=0x1fff_ffff).prop_map(|i| Id::Extended(ExtendedId::new(i).unwrap())),
    ];
    (id, any::<bool>(), vec(any::<u8>(), 0..=8), 0usize..=8).prop_map(|(id, remote, data, dlc)| {
        if remote {
            CanFrame::new_remote(id, dlc).unwrap()
        } else {
            CanFrame::new(id, &data).unwrap()
        }
    })
}

fn sync_counter() -> impl Strategy<Value = Option<SyncCounter>> {
    (0u8..=240).prop_map(SyncCounter::new)
}

fn node() -> impl Strategy<Value = Node> {
    prop_oneof![Just(Node::Encoder), Just(Node::ForceSensor)]
}

fn message() -> impl Strategy<Value = Message> {
    prop_oneof![
        (
            prop::sample::select(NmtCommand::ALL.map(|e| e.0).to_vec()),
            0u8..=127
        )
            .prop_map(|(command, node)| Message::Nmt(Nmt { command, node })),
        sync_counter().prop_map(|counter| Message::Sync(Sync { counter })),
        (any::<i32>(), 0u8..4, sync_counter()).prop_map(|(counts, s, sync_counter)| {
            Message::EncoderSample(EncoderSample {
                counts,
                status: EncoderStatus::from_bits_truncate(s),
                sync_counter,
            })
        }),
        (any::<i32>(), 0u8..4, sync_counter()).prop_map(|(micronewtons, s, sync_counter)| {
            Message::ForceSample(ForceSample {
                micronewtons,
                status: ForceStatus::from_bits_truncate(s),
                sync_counter,
            })
        }),
        (
            node(),
            prop::sample::select(NmtState::ALL.map(|e| e.0).to_vec())
        )
            .prop_map(|(node, state)| Message::Heartbeat(Heartbeat { node, state })),
        (node(), any::<u16>(), any::<u8>(), any::<[u8; 5]>()).prop_map(
            |(node, error_code, error_register, vendor)| {
                Message::Emcy(Emcy {
                    node,
                    error_code,
                    error_register,
                    vendor,
                })
            }
        ),
    ]
}

proptest! {
    #[test]
    fn slcan_frame_encode_decode(frame in can_frame(), ts in proptest::option::of(0u16..=slcan::MAX_TIMESTAMP)) {
        let mut buf = [0; slcan::MAX_FRAME_LINE];
        let line = slcan::encode_frame(&frame, ts, &mut buf).unwrap();
        prop_assert_eq!(line.last(), Some(&b'\r'));
        prop_assert!(!line[1..].iter().any(u8::is_ascii_lowercase), "upper-case hex out");
        let lower = line.to_ascii_lowercase();
        let (back, back_ts) = slcan::decode_frame::<CanFrame>(line).unwrap();
        prop_assert_eq!((back, back_ts), (frame, ts));
        // Lower-case hex reads the same (the kind letter keeps its case).
        let mut mixed = lower.clone();
        mixed[0] = line[0];
        prop_assert_eq!(slcan::decode_frame::<CanFrame>(&mixed).unwrap(), (frame, ts));
    }

    #[test]
    fn slcan_command_and_reply_round_trip(
        frame in can_frame(),
        ts in proptest::option::of(0u16..=slcan::MAX_TIMESTAMP),
        code in 0u8..=8,
        word in any::<u32>(),
        b0 in any::<u8>(),
        b1 in any::<u8>(),
        serial in "[A-Za-z0-9]{4}",
        pick in 0usize..13,
    ) {
        let command = match pick {
            0 => slcan::Command::Empty,
            1 => slcan::Command::Bitrate(slcan::Bitrate::from_code(code).unwrap()),
            2 => slcan::Command::Btr { btr0: b0, btr1: b1 },
            3 => slcan::Command::Open,
            4 => slcan::Command::ListenOnly,
            5 => slcan::Command::Close,
            6 => slcan::Command::Version,
            7 => slcan::Command::Serial,
            8 => slcan::Command::Status,
            9 => slcan::Command::Timestamps(b0 & 1 == 1),
            10 => slcan::Command::AcceptanceCode(word),
            11 => slcan::Command::AcceptanceMask(word),
            _ => slcan::Command::Transmit(frame),
        };
        let mut buf = [0; slcan::MAX_FRAME_LINE];
        let line = command.encode(&mut buf).unwrap().to_vec();
        let mut splitter = slcan::LineSplitter::new();
        let mut input = &line[..];
        let l = splitter.feed(&mut input).unwrap().unwrap();
        prop_assert_eq!(l.terminator, slcan::Terminator::Cr);
        prop_assert_eq!(slcan::Command::parse(l.text).unwrap(), command);

        let reply = match pick % 7 {
            0 => slcan::Reply::Ok,
            1 => slcan::Reply::Error,
            2 => slcan::Reply::Version { hardware: b0, software: b1 },
            3 => slcan::Reply::Serial(serial.as_bytes().try_into().unwrap()),
            4 => slcan::Reply::Status(slcan::StatusFlags::from_bits_retain(b0)),
            5 => slcan::Reply::TransmitAck { extended: b1 & 1 == 1 },
            _ => slcan::Reply::Frame { frame, timestamp: ts },
        };
        let line = reply.encode(&mut buf).unwrap().to_vec();
        let mut input = &line[..];
        let l = splitter.feed(&mut input).unwrap().unwrap();
        prop_assert!(input.is_empty());
        prop_assert_eq!(slcan::Reply::parse(l.text, l.terminator).unwrap(), reply);
    }

    #[test]
    fn catalogue_to_frame_from_frame(m in message()) {
        let frame: CanFrame = to_frame(&m).unwrap();
        prop_assert!(frame.is_standard() && frame.is_data_frame());
        prop_assert_eq!(from_frame(&frame).unwrap(), m);
        // The same through slcan, as the bridge receives it from an adapter.
        let mut buf = [0; slcan::MAX_FRAME_LINE];
        let line = slcan::encode_frame(&frame, None, &mut buf).unwrap();
        let (back, _) = slcan::decode_frame::<CanFrame>(line).unwrap();
        prop_assert_eq!(from_frame(&back).unwrap(), m);
    }

    #[test]
    fn candump_format_parse(
        frame in can_frame(),
        secs in 0..=candump::MAX_SECS,
        micros in 0u32..1_000_000,
        iface in "[!-~]{1,15}",
    ) {
        let ts = Timestamp { secs, micros };
        let mut buf = [0; candump::MAX_LINE];
        let line = candump::format(ts, &iface, &frame, &mut buf).unwrap().to_owned();
        let rec = candump::parse(line.as_bytes()).unwrap();
        prop_assert_eq!(rec.timestamp, ts);
        prop_assert_eq!(rec.iface, iface.as_str());
        prop_assert_eq!(rec.frame, frame);
        prop_assert_eq!(Timestamp::from_micros(ts.as_micros()), ts);
    }
}
