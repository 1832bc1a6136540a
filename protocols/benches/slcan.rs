//! slcan: the adapter → host stream of sensor frames, split and decoded; and encoding.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pum_protocols::can::CanFrame;
use pum_protocols::slcan::{self, LineSplitter, MAX_FRAME_LINE};
use std::hint::black_box;

fn stream() -> Vec<u8> {
    let mut s = Vec::new();
    while s.len() < 64 * 1024 {
        s.extend_from_slice(b"t1818C800000000070000\rt182850C3000000070000\rt080107\r");
    }
    s
}

fn decode(c: &mut Criterion) {
    let s = stream();
    let mut g = c.benchmark_group("slcan/decode");
    g.throughput(Throughput::Bytes(s.len() as u64));
    g.bench_function("split + decode_frame, 64-byte reads", |b| {
        let mut splitter = LineSplitter::new();
        b.iter(|| {
            let mut n = 0u32;
            for piece in s.chunks(64) {
                let mut input = piece;
                while let Some(line) = splitter.feed(&mut input) {
                    let (f, _) = slcan::decode_frame::<CanFrame>(line.unwrap().text).unwrap();
                    n = n.wrapping_add(f.raw_id());
                }
            }
            black_box(n)
        })
    });
    g.bench_function("decode_frame only", |b| {
        let lines: Vec<&[u8]> = s.split(|&b| b == b'\r').filter(|l| !l.is_empty()).collect();
        b.iter(|| {
            let mut n = 0u32;
            for l in &lines {
                let (f, _) = slcan::decode_frame::<CanFrame>(l).unwrap();
                n = n.wrapping_add(f.raw_id());
            }
            black_box(n)
        })
    });
    g.finish();
}

fn encode(c: &mut Criterion) {
    let frame = CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 7, 0, 0]).unwrap();
    let mut buf = [0u8; MAX_FRAME_LINE];
    c.bench_function("slcan/encode_frame 8-byte", |b| {
        b.iter(|| {
            black_box(
                slcan::encode_frame(black_box(&frame), None, &mut buf)
                    .unwrap()
                    .len(),
            )
        })
    });
}

criterion_group!(benches, decode, encode);
criterion_main!(benches);
