//! Simulation speed: simulated seconds per wall second, per law (criterion's throughput, one
//! element = one simulated second: 1000 cycles of `ClosedLoop` on the m663 plant, 20 RK4 substeps
//! each). `pum-bridge paper` runs 24 × 5 simulated seconds; at ≈ 600 s/s per core that is 0.2 s.
//!
//! `cargo bench -p pum-bridge --bench sim -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pum_bridge::control::{ControllerConfig, DelaySamples, GainSet, LawKind};
use pum_bridge::reference::Sine;
use pum_bridge::sim::{Compensation, PlantModel, SimRun, simulate};

fn bench_simulate(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulated_s_per_wall_s");
    group.throughput(Throughput::Elements(1));
    let one_second = |law, plant| SimRun {
        plant,
        ..SimRun::new(
            ControllerConfig::new(law, GainSet::Stable),
            Sine::new(2.0, 5.0).into(),
            1.0,
        )
    };
    for law in LawKind::ALL {
        let run = one_second(law, PlantModel::m663());
        group.bench_function(format!("m663/{law}"), |b| {
            b.iter(|| black_box(simulate(black_box(&run)).unwrap()))
        });
    }
    let predictor = one_second(LawKind::Itsmaibc, PlantModel::m663())
        .with_delay(DelaySamples::ONE, Compensation::Auto);
    group.bench_function("m663/itsmaibc_delay1_predictor", |b| {
        b.iter(|| black_box(simulate(black_box(&predictor)).unwrap()))
    });
    let nominal = SimRun {
        quantize_drive: false,
        ..one_second(LawKind::Itsmaibc, PlantModel::nominal())
    };
    group.bench_function("nominal/itsmaibc", |b| {
        b.iter(|| black_box(simulate(black_box(&nominal)).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench_simulate);
criterion_main!(benches);
