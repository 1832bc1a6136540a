//! GCS hot paths: the 1 kHz `SMO` write and answer assembly on the driver side.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pum_protocols::gcs::{AnswerAssembler, Axis, Command, SMO_LINE_CAPACITY, answer, encode_smo};
use std::hint::black_box;

fn smo_encode(c: &mut Criterion) {
    let mut g = c.benchmark_group("gcs/smo_encode");
    let mut buf = [0u8; SMO_LINE_CAPACITY];
    g.bench_function("encode_smo (fixed buffer)", |b| {
        let mut v = -32766;
        b.iter(|| {
            v = if v >= 32766 { -32766 } else { v + 7 };
            black_box(encode_smo(black_box(Axis::ONE), black_box(v), &mut buf).len())
        })
    });
    let mut out = Vec::with_capacity(64);
    g.bench_function("Command::Smo encode (reused Vec)", |b| {
        let cmd = Command::Smo(Axis::ONE.with(-32766));
        b.iter(|| {
            out.clear();
            black_box(&cmd).encode(&mut out).unwrap();
            black_box(out.len())
        })
    });
    g.bench_function("Command::parse SMO line (mock side)", |b| {
        b.iter(|| black_box(Command::parse(black_box(b"SMO 1 -32766")).unwrap()))
    });
    g.finish();
}

fn answer_stream() -> Vec<u8> {
    let mut stream = Vec::new();
    while stream.len() < 64 * 1024 {
        stream.extend_from_slice(b"1=2.5000000\n0\n0x9000\n\xb1\n1 \n2\n1 0x9=32767\n");
    }
    stream
}

fn answer_assembly(c: &mut Criterion) {
    let stream = answer_stream();
    let mut g = c.benchmark_group("gcs/answer_assembly");
    g.throughput(Throughput::Bytes(stream.len() as u64));
    for chunk in [1usize, 64, stream.len()] {
        g.bench_function(format!("{chunk}-byte reads"), |b| {
            let mut asm = AnswerAssembler::new();
            b.iter(|| {
                let mut n = 0usize;
                for piece in stream.chunks(chunk) {
                    let mut input = piece;
                    while let Some(a) = asm.feed(&mut input) {
                        n += a.unwrap().len();
                    }
                }
                black_box(n)
            })
        });
    }
    g.bench_function("64-byte reads + parse POS?", |b| {
        let mut pos = Vec::new();
        while pos.len() < 64 * 1024 {
            pos.extend_from_slice(b"1=2.5000000\n");
        }
        let mut asm = AnswerAssembler::new();
        b.iter(|| {
            let mut sum = 0.0;
            for piece in pos.chunks(64) {
                let mut input = piece;
                while let Some(a) = asm.feed(&mut input) {
                    sum += answer::axis_value::<f64>(a.unwrap(), Axis::ONE).unwrap();
                }
            }
            black_box(sum)
        })
    });
    g.finish();
}

criterion_group!(benches, smo_encode, answer_assembly);
criterion_main!(benches);
