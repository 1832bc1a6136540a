//! Sec. 4.3 and the triangle bound: the convergence test on the nominal plant (47) settles within
//! the paper's total time T_r + T_s with the residual limit cycle control.md describes, and no law
//! beats the causal lower bound on triangle errors (a law that did would be seeing the future:
//! a reference-lead bug). Settle times against (15) are printed, not tuned (`--nocapture`).

use pum_bridge::control::{ControllerConfig, GainSet, LawKind, NominalPlant, U_MAX_V};
use pum_bridge::paper::convergence::{INITIAL_ERRORS_MM, PAPER_REACHING_TIME_S};
use pum_bridge::paper::{run_convergence, triangle_error_bound_mm, triangle_lag_split_bound_mm};
use pum_bridge::reference::Triangle;
use pum_bridge::sim::{PlantModel, SimRun, simulate};

#[test]
fn convergence_settles_within_the_papers_total_time() {
    let mut previous_bound = 0.0;
    for e0 in INITIAL_ERRORS_MM {
        let c = run_convergence(e0).unwrap();
        let settle = c
            .settle_time_s
            .unwrap_or_else(|| panic!("e0 = {e0}: never settles"));
        println!(
            "e0 = {e0} mm: settles (|e| < 1 µm) at {settle:.3} s; T_s of (15) = {:.4} s; \
             T_r + T_s = {:.4} s; limit cycle {:.2} µm",
            c.bound_s,
            PAPER_REACHING_TIME_S + c.bound_s,
            c.residual_mm * 1e3
        );
        assert!(c.bound_s > previous_bound, "(15) grows with e0");
        previous_bound = c.bound_s;
        // Reaching (σ'(0) ≠ 0: the plant starts at rest) plus sliding, as the paper counts it.
        assert!(
            settle <= PAPER_REACHING_TIME_S + c.bound_s,
            "e0 = {e0}: {settle} s"
        );
        // It takes time to get there: the drive is limited, the start error must be worked off.
        assert!(settle > 0.005, "e0 = {e0}: {settle} s");
        // control.md: a 0.1–0.3 µm limit cycle stays even on the noise-free nominal plant.
        assert!(
            c.residual_mm > 0.05e-3 && c.residual_mm < 0.3e-3,
            "e0 = {e0}: residual {} µm",
            c.residual_mm * 1e3
        );
        assert!(!c.result.diverged());
        assert!(c.result.trace.iter().all(|r| r.u_volts.abs() <= U_MAX_V));
    }
}

#[test]
fn no_law_beats_the_causal_triangle_bound_on_the_nominal_plant() {
    for amplitude_mm in [2.0, 1.0] {
        for frequency_hz in [5.0, 10.0] {
            let plant = NominalPlant::PAPER;
            let tracks = triangle_error_bound_mm(plant, amplitude_mm, frequency_hz).unwrap();
            let lags = triangle_lag_split_bound_mm(plant, amplitude_mm, frequency_hz).unwrap();
            // The bounds are on the continuous error; a sample can miss the peak by up to
            // ½·|x''|·(Ts/2)², with |x''| at most (10 V·T + b_n s + k_n A)/m_n.
            let s = 4.0 * amplitude_mm * frequency_hz;
            let peak_acceleration =
                10.0 * plant.force_constant + plant.damping * s + plant.stiffness * amplitude_mm;
            let sampling_mm = 0.5 * peak_acceleration * (0.5e-3f64).powi(2);
            for law in LawKind::ALL {
                let run = SimRun {
                    plant: PlantModel::nominal(),
                    quantize_drive: false,
                    ..SimRun::new(
                        ControllerConfig::new(law, GainSet::Stable),
                        Triangle::new(amplitude_mm, frequency_hz).into(),
                        2.0,
                    )
                };
                let result = simulate(&run).unwrap();
                let m = result.metrics.unwrap();
                println!(
                    "±{amplitude_mm} mm {frequency_hz} Hz {law:<11} e_max {:.4} mm; bounds: \
                     tracks {tracks:.4}, lags {lags:.4}",
                    m.e_max_mm
                );
                assert!(!result.diverged(), "{law}");
                assert!(
                    m.e_max_mm >= lags - sampling_mm,
                    "{law} ±{amplitude_mm} mm {frequency_hz} Hz: e_max {} below the bound {lags}",
                    m.e_max_mm
                );
            }
        }
    }
}
