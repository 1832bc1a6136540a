//! ns per `step` of each law (the 1 kHz budget is 1 ms; the law must be a negligible part of it).
//!
//! `cargo bench -p pum-bridge --bench control_step -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pum_bridge::control::{
    ControlLaw, Controller, ControllerConfig, DelaySamples, GainSet, LawKind, Measurement,
    SamplePeriod,
};
use pum_bridge::reference::{Reference, Sine};

fn bench_laws(c: &mut Criterion) {
    let reference = Reference::from(Sine::new(1.0, 5.0));
    let ts = SamplePeriod::DEFAULT.seconds();
    let mut cases: Vec<(String, ControllerConfig)> = LawKind::ALL
        .iter()
        .map(|&law| {
            (
                law.name().to_owned(),
                ControllerConfig::new(law, GainSet::Stable),
            )
        })
        .collect();
    cases.push((
        "itsmaibc_predictor_d1".to_owned(),
        ControllerConfig {
            delay_compensation: DelaySamples::ONE,
            ..ControllerConfig::new(LawKind::Itsmaibc, GainSet::Stable)
        },
    ));
    cases.push((
        "itsmaibc_predictor_d1.5".to_owned(),
        ControllerConfig {
            delay_compensation: DelaySamples::new(1.5).unwrap(),
            ..ControllerConfig::new(LawKind::Itsmaibc, GainSet::Stable)
        },
    ));
    let mut group = c.benchmark_group("control_step");
    for (name, config) in cases {
        let mut law = Controller::new(&config);
        // Realistic inputs: the reference and a slightly lagging measurement, cycling over 1 s.
        let samples: Vec<_> = (0..1000)
            .map(|k| {
                let t = k as f64 * ts;
                let r = reference.sample(t);
                let m = Measurement {
                    position_mm: r.position_mm - 1e-3,
                    velocity_mm_s: r.velocity_mm_s * 0.99,
                };
                (m, r)
            })
            .collect();
        let mut k = 0;
        group.bench_function(&name, |b| {
            b.iter(|| {
                let (m, r) = samples[k];
                k = (k + 1) % samples.len();
                black_box(law.step(black_box(m), black_box(r)))
            })
        });
    }
    group.finish();
}

fn bench_reference(c: &mut Criterion) {
    let mut sequence = pum_bridge::reference::Sequence::new(0.0).unwrap();
    for i in 0..20 {
        sequence
            .move_to(i as f64 * 0.1, 0.05)
            .unwrap()
            .hold(0.02)
            .unwrap();
    }
    let sequence = Reference::from(sequence);
    let sine = Reference::from(Sine::new(1.0, 5.0));
    let mut t = 0.0;
    c.bench_function("reference_sample/sine", |b| {
        b.iter(|| {
            t = (t + 1e-3) % 1.0;
            black_box(sine.sample(black_box(t)))
        })
    });
    c.bench_function("reference_sample/sequence_40_segments", |b| {
        b.iter(|| {
            t = (t + 1e-3) % 1.4;
            black_box(sequence.sample(black_box(t)))
        })
    });
}

criterion_group!(benches, bench_laws, bench_reference);
criterion_main!(benches);
