//! Cost of the stage physics: ns per 1 ms `step` (20 RK4 substeps), and the simulation speed
//! (simulated seconds per wall second = 1 s / the time of `simulate_1s`).
//!
//! `cargo bench -p pum-device-mock --bench plant`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pum_device_mock::plant::{MembraneParams, Plant, PlantProfile};

/// One second of a 5 Hz, 3 V sine at 1 kHz: stick–slip at every reversal, sliding in between.
fn sine_1s() -> Vec<f64> {
    (0..1000)
        .map(|k| 3.0 * (2.0 * std::f64::consts::PI * 5.0 * k as f64 * 1e-3).sin())
        .collect()
}

fn plant_benches(c: &mut Criterion) {
    let drive = sine_1s();
    let mut g = c.benchmark_group("plant");

    g.throughput(Throughput::Elements(1));
    let mut p = Plant::new(PlantProfile::m663());
    let mut k = 0;
    g.bench_function("step_sine", |b| {
        b.iter(|| {
            p.step(black_box(drive[k]));
            k = (k + 1) % drive.len();
        })
    });
    let mut p = Plant::new(PlantProfile::m663());
    g.bench_function("step_stuck", |b| b.iter(|| p.step(black_box(0.0))));

    g.throughput(Throughput::Elements(1000));
    let mut p = Plant::new(PlantProfile::m663());
    g.bench_function("simulate_1s", |b| {
        b.iter(|| {
            p.reset();
            for &u in &drive {
                p.step(black_box(u));
            }
            black_box(p.state())
        })
    });
    let mut p = Plant::new(PlantProfile::m663()).with_membrane(MembraneParams::pe_film(0.5));
    g.bench_function("simulate_1s_membrane", |b| {
        b.iter(|| {
            p.reset();
            for &u in &drive {
                p.step(black_box(u));
            }
            black_box(p.state())
        })
    });
    g.finish();
}

criterion_group!(benches, plant_benches);
criterion_main!(benches);
