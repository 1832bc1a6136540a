//! `protocols/pum.dbc` and the Rust catalogue describe the same bus: every message id, DLC,
//! transmitter, signal start bit, length, byte order, sign, factor and unit agree, and a frame
//! the Rust codec writes decodes through the DBC's signal definitions to the same values.

use can_dbc::{ByteOrder, Dbc, MessageId, ValueType};
use pum_protocols::can::catalogue::{CATALOGUE, MessageDescriptor};
use pum_protocols::can::{
    CanFrame, EncoderSample, EncoderStatus, ForceSample, ForceStatus, Message, NmtCommand,
    NmtState, SyncCounter, to_frame,
};
use pum_protocols::embedded_can::Frame;

fn dbc() -> Dbc {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/pum.dbc"))
        .expect("protocols/pum.dbc is readable");
    Dbc::try_from(text.as_str()).expect("pum.dbc parses")
}

fn dbc_message<'a>(dbc: &'a Dbc, desc: &MessageDescriptor) -> &'a can_dbc::Message {
    dbc.messages
        .iter()
        .find(|m| m.id == MessageId::Standard(desc.id))
        .unwrap_or_else(|| panic!("0x{:03X} {} missing from pum.dbc", desc.id, desc.name))
}

#[test]
fn dbc_and_catalogue_have_the_same_messages_and_signals() {
    let dbc = dbc();
    assert_eq!(dbc.messages.len(), CATALOGUE.len(), "message count");
    let nodes: Vec<&str> = dbc.nodes.iter().map(|n| n.0.as_str()).collect();
    assert_eq!(nodes, ["Bridge", "Encoder", "ForceSensor"]);
    for desc in CATALOGUE {
        let m = dbc_message(&dbc, desc);
        assert_eq!(m.name, desc.name, "0x{:03X} name", desc.id);
        assert_eq!(m.size, u64::from(desc.dlc), "{} DLC", desc.name);
        assert_eq!(
            m.transmitter.as_deref(),
            Some(desc.transmitter),
            "{} sender",
            desc.name
        );
        assert_eq!(
            m.signals.len(),
            desc.signals.len(),
            "{} signal count",
            desc.name
        );
        for (sig, want) in m.signals.iter().zip(desc.signals) {
            let at = format!("{}.{}", desc.name, want.name);
            assert_eq!(sig.name, want.name, "{at} name/order");
            assert_eq!(sig.start_bit, u64::from(want.start_bit), "{at} start bit");
            assert_eq!(sig.size, u64::from(want.length), "{at} length");
            assert_eq!(sig.byte_order, ByteOrder::LittleEndian, "{at} byte order");
            let signed = sig.value_type == ValueType::Signed;
            assert_eq!(signed, want.signed, "{at} sign");
            assert_eq!(sig.factor, want.factor, "{at} factor");
            assert_eq!(sig.offset, 0.0, "{at} offset");
            assert_eq!(sig.unit, want.unit, "{at} unit");
        }
    }
}

#[test]
fn dbc_value_tables_match_the_enums() {
    let dbc = dbc();
    let nmt = dbc
        .value_descriptions_for_signal(MessageId::Standard(0x000), "Command")
        .expect("NMT Command has a value table");
    let want: Vec<(i64, &str)> = NmtCommand::ALL
        .iter()
        .map(|(_, b, name)| (i64::from(*b), *name))
        .collect();
    let got: Vec<(i64, &str)> = nmt.iter().map(|v| (v.id, v.description.as_str())).collect();
    assert_eq!(got, want);
    for id in [0x701, 0x702] {
        let states = dbc
            .value_descriptions_for_signal(MessageId::Standard(id), "State")
            .expect("heartbeat State has a value table");
        let want: Vec<(i64, &str)> = NmtState::ALL
            .iter()
            .map(|(_, b, name)| (i64::from(*b), *name))
            .collect();
        let got: Vec<(i64, &str)> = states
            .iter()
            .map(|v| (v.id, v.description.as_str()))
            .collect();
        assert_eq!(got, want, "0x{id:03X}");
    }
}

/// A DBC signal read straight from its definition, independent of the Rust descriptors.
fn dbc_physical(frame: &CanFrame, sig: &can_dbc::Signal) -> f64 {
    let mut bytes = [0u8; 8];
    bytes[..frame.data().len()].copy_from_slice(frame.data());
    let payload = u64::from_le_bytes(bytes);
    let raw = (payload >> sig.start_bit) & ((1u64 << sig.size) - 1);
    let value = if sig.value_type == ValueType::Signed && raw >> (sig.size - 1) == 1 {
        raw as i64 - (1i64 << sig.size)
    } else {
        raw as i64
    };
    value as f64 * sig.factor + sig.offset
}

#[test]
fn frames_from_the_codec_decode_through_the_dbc() {
    let dbc = dbc();
    let signal = |id: u16, name: &str| {
        dbc.signal_by_name(MessageId::Standard(id), name)
            .unwrap_or_else(|| panic!("{name}"))
            .clone()
    };
    for (counts, status, counter) in [
        (200, EncoderStatus::empty(), 10),
        (-123_456, EncoderStatus::NOT_REFERENCED, 240),
        (i32::MIN, EncoderStatus::all(), 1),
    ] {
        let sample = EncoderSample {
            counts,
            status,
            sync_counter: SyncCounter::new(counter),
        };
        let f: CanFrame = to_frame(&Message::EncoderSample(sample)).unwrap();
        let mm = dbc_physical(&f, &signal(0x181, "Position"));
        assert!(
            (mm - sample.position_mm()).abs() < 1e-9,
            "{mm} vs {}",
            sample.position_mm()
        );
        let flag = |name| dbc_physical(&f, &signal(0x181, name)) != 0.0;
        assert_eq!(
            flag("SensorFault"),
            status.contains(EncoderStatus::SENSOR_FAULT)
        );
        assert_eq!(
            flag("NotReferenced"),
            status.contains(EncoderStatus::NOT_REFERENCED)
        );
        assert_eq!(
            dbc_physical(&f, &signal(0x181, "SyncCounter")),
            f64::from(counter)
        );
    }
    let sample = ForceSample {
        micronewtons: -2_500_000,
        status: ForceStatus::OVERLOAD,
        sync_counter: SyncCounter::new(3),
    };
    let f: CanFrame = to_frame(&Message::ForceSample(sample)).unwrap();
    let n = dbc_physical(&f, &signal(0x182, "Force"));
    assert!((n - sample.force_n()).abs() < 1e-12, "{n}");
    assert_eq!(dbc_physical(&f, &signal(0x182, "Overload")), 1.0);
}
