//! `simulate` is the closed loop and nothing more: against hand-written loops over the plant it
//! agrees bit for bit (no delay, a quarter-sample delay on m663) or to rounding (the exact nominal
//! plant with one sample of delay), and the SMO quantisation of the drive changes the figures by
//! tiny amounts only.

use pum_bridge::control::{
    BackwardDifference, ControlLaw, Controller, ControllerConfig, DelaySamples, GainSet, LawKind,
    NominalPlant, SamplePeriod, ZohModel,
};
use pum_bridge::reference::{Reference, Sine, Triangle};
use pum_bridge::sim::{Compensation, PlantModel, SimRun, simulate};
use pum_device_mock::plant::{Plant, PlantProfile};
use pum_protocols::gcs::drive::quantize_volts;

const TS: f64 = 1e-3;

fn sine() -> Reference {
    Sine::new(2.0, 5.0).into()
}

/// u_k by hand: encoder → backward difference → law with the reference at t_k.
struct HandLaw {
    law: Controller,
    velocity: BackwardDifference,
}

impl HandLaw {
    fn new(config: &ControllerConfig) -> Self {
        Self {
            law: Controller::new(config),
            velocity: BackwardDifference::new(config.sample_period),
        }
    }

    fn u(&mut self, k: usize, y_mm: f64, reference: &Reference) -> f64 {
        let lead = self.law.reference_lead_samples();
        let r = reference.sample(k as f64 * TS + lead * TS);
        self.law.step(self.velocity.measure(y_mm), r)
    }
}

#[test]
fn zero_delay_is_a_plain_loop_over_plant_step_bit_for_bit() {
    for law in [LawKind::Itsmaibc, LawKind::PidEso, LawKind::AibcEso] {
        for quantize in [true, false] {
            let config = ControllerConfig::new(law, GainSet::Stable);
            let run = SimRun {
                quantize_drive: quantize,
                ..SimRun::new(config, sine(), 1.0)
            };
            let result = simulate(&run).unwrap();
            assert_eq!(result.trace.len(), 1000);
            let mut plant = Plant::new(PlantProfile::m663());
            let mut hand = HandLaw::new(&config);
            let mut farthest_counts = 0;
            for (k, row) in result.trace.iter().enumerate() {
                let y = plant.encoder_mm();
                farthest_counts = farthest_counts.max(plant.encoder_counts().abs());
                let u = hand.u(k, y, &sine());
                let applied = if quantize {
                    quantize_volts(u, 32766)
                } else {
                    u
                };
                assert_eq!(row.position_mm, y, "{law} k = {k}");
                assert_eq!(row.true_position_mm, plant.state().x_mm, "{law} k = {k}");
                assert_eq!(row.u_volts, u, "{law} k = {k}");
                assert_eq!(row.u_applied_volts, applied, "{law} k = {k}");
                plant.step(applied);
            }
            assert!(farthest_counts > 10_000, "the run must move the stage");
        }
    }
}

#[test]
fn the_loop_rate_is_the_controllers_sample_period() {
    // 800 Hz (RS-232 at 115200 baud): 1.25 ms samples, 25 plant substeps each.
    let ts = SamplePeriod::from_rate_hz(800.0).unwrap();
    let config = ControllerConfig {
        sample_period: ts,
        ..ControllerConfig::new(LawKind::Itsmaibc, GainSet::Paper)
    };
    let result = simulate(&SimRun::new(config, sine(), 0.5)).unwrap();
    assert_eq!(result.trace.len(), 400);
    let mut plant = Plant::new(PlantProfile::m663());
    let mut law = Controller::new(&config);
    let mut velocity = BackwardDifference::new(ts);
    for (k, row) in result.trace.iter().enumerate() {
        let t_s = k as f64 * ts.seconds();
        assert_eq!(row.t_s, t_s);
        let y = plant.encoder_mm();
        let u = quantize_volts(law.step(velocity.measure(y), sine().sample(t_s)), 32766);
        assert_eq!((row.position_mm, row.u_applied_volts), (y, u), "k = {k}");
        plant.advance(u, ts.seconds());
    }
}

#[test]
fn a_quarter_sample_delay_goes_through_the_drive_timeline_bit_for_bit() {
    // The plant sees u_{k−1} for 0.25 ms, then u_k: DrivenStage's own lockstep convention.
    let config = ControllerConfig::new(LawKind::Itsmaibc, GainSet::Paper);
    let run = SimRun::new(config, sine(), 1.0)
        .with_delay(DelaySamples::new(0.25).unwrap(), Compensation::Off);
    let result = simulate(&run).unwrap();
    let mut plant = Plant::new(PlantProfile::m663());
    let mut hand = HandLaw::new(&config);
    let mut previous = 0.0;
    for (k, row) in result.trace.iter().enumerate() {
        let y = plant.encoder_mm();
        let u = quantize_volts(hand.u(k, y, &sine()), 32766);
        assert_eq!((row.position_mm, row.u_applied_volts), (y, u), "k = {k}");
        plant.advance(previous, 0.25 * TS);
        plant.advance(u, 0.75 * TS);
        previous = u;
    }
}

#[test]
fn one_sample_of_delay_on_the_nominal_plant_matches_an_exact_zoh_loop() {
    // Independent of both stages: the plant (47) propagated with Φ, Γ over whole samples, u_{k−1}
    // held over [t_k, t_k+1). The predictor compensates the delay (its reference at t_k + Ts).
    for compensation in [Compensation::Off, Compensation::Auto] {
        let run = SimRun {
            plant: PlantModel::nominal(),
            quantize_drive: false,
            initial_error_mm: 0.02,
            ..SimRun::new(
                ControllerConfig::new(LawKind::Itsmaibc, GainSet::Paper),
                sine(),
                0.5,
            )
            .with_delay(DelaySamples::ONE, compensation)
        };
        let result = simulate(&run).unwrap();
        let zoh = ZohModel::new(NominalPlant::PAPER, TS);
        let mut hand = HandLaw::new(&run.effective_controller());
        let (mut x, mut v, mut previous) = (0.02, 0.0, 0.0);
        let mut max_dx = 0.0f64;
        for (k, row) in result.trace.iter().enumerate() {
            let dx = (row.position_mm - x).abs();
            assert!(
                dx < 1e-11,
                "{compensation} k = {k}: {} vs {x}",
                row.position_mm
            );
            max_dx = max_dx.max(dx);
            // Feed the law the simulated sample, so that rounding cannot accumulate through it.
            let u = hand.u(k, row.position_mm, &sine());
            assert!((row.u_volts - u).abs() < 1e-9, "{compensation} k = {k}");
            (x, v) = zoh.propagate(x, v, previous);
            previous = u;
        }
        println!("nominal, delay 1, compensation {compensation}: max |Δx| = {max_dx:.1e} mm");
    }
}

#[test]
fn quantising_the_drive_changes_the_figures_by_tiny_amounts_only() {
    // One SMO count is 0.31 mV; the stick–slip plant amplifies it at most into a few tenths of µm.
    for reference in [sine(), Reference::from(Triangle::new(2.0, 1.0))] {
        for law in LawKind::ALL {
            let quantised = SimRun::new(
                ControllerConfig::new(law, GainSet::Stable),
                reference.clone(),
                3.0,
            );
            let exact = SimRun {
                quantize_drive: false,
                ..quantised.clone()
            };
            let (q, e) = (simulate(&quantised).unwrap(), simulate(&exact).unwrap());
            let differs = q
                .trace
                .iter()
                .zip(&e.trace)
                .any(|(a, b)| a.u_applied_volts != b.u_applied_volts);
            assert!(differs, "{law}: quantisation must change the applied drive");
            let (qm, em) = (q.metrics.unwrap(), e.metrics.unwrap());
            let d_rms_um = (qm.e_rms_mm - em.e_rms_mm).abs() * 1e3;
            let d_max_um = (qm.e_max_mm - em.e_max_mm).abs() * 1e3;
            println!(
                "{} {law:<11} e_rms {:.5} vs {:.5} mm, e_max {:.5} vs {:.5} mm",
                reference.name(),
                qm.e_rms_mm,
                em.e_rms_mm,
                qm.e_max_mm,
                em.e_max_mm
            );
            assert!(
                d_rms_um < 0.2 && d_max_um < 1.5,
                "{law}: Δe_rms {d_rms_um} µm, Δe_max {d_max_um} µm"
            );
            assert!(
                (qm.chatter_v_per_sample - em.chatter_v_per_sample).abs() < 0.02,
                "{law}"
            );
        }
    }
}
