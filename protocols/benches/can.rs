//! The CAN catalogue per frame, and candump formatting.

use criterion::{Criterion, criterion_group, criterion_main};
use pum_protocols::can::{
    CanFrame, EncoderSample, EncoderStatus, Message, SyncCounter, from_frame, to_frame,
};
use pum_protocols::candump::{self, Timestamp};
use std::hint::black_box;

fn catalogue(c: &mut Criterion) {
    let tpdo = CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 7, 0, 0]).unwrap();
    let sync = CanFrame::standard(0x080, &[7]).unwrap();
    let mut g = c.benchmark_group("can/catalogue");
    g.bench_function("from_frame encoder TPDO", |b| {
        b.iter(|| black_box(from_frame(black_box(&tpdo)).unwrap()))
    });
    g.bench_function("from_frame SYNC", |b| {
        b.iter(|| black_box(from_frame(black_box(&sync)).unwrap()))
    });
    let m = Message::EncoderSample(EncoderSample {
        counts: -123_456,
        status: EncoderStatus::empty(),
        sync_counter: SyncCounter::new(7),
    });
    g.bench_function("to_frame encoder TPDO", |b| {
        b.iter(|| black_box(to_frame::<CanFrame>(black_box(&m)).unwrap()))
    });
    g.finish();
}

fn candump_lines(c: &mut Criterion) {
    let tpdo = CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 7, 0, 0]).unwrap();
    let ts = Timestamp {
        secs: 1_700_000_000,
        micros: 123,
    };
    let mut buf = [0u8; candump::MAX_LINE];
    let mut g = c.benchmark_group("candump");
    g.bench_function("format TPDO line", |b| {
        b.iter(|| {
            black_box(
                candump::format(black_box(ts), "can0", &tpdo, &mut buf)
                    .unwrap()
                    .len(),
            )
        })
    });
    g.bench_function("parse TPDO line", |b| {
        let line = b"(1700000000.000123) can0 181#C800000000070000";
        b.iter(|| black_box(candump::parse(black_box(line)).unwrap().frame))
    });
    g.finish();
}

criterion_group!(benches, catalogue, candump_lines);
criterion_main!(benches);
