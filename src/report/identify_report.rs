//! `identify.json` and the identification section of `report.md`, from typed structs.

use std::fmt::Write as _;

use serde::Serialize;

use crate::identify::{Identification, Sweep};

/// The linear model and the delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModelJson {
    /// b (1/s), m = 1.
    pub damping_per_s: f64,
    /// k (1/s²).
    pub stiffness_per_s2: f64,
    /// T (mm/s² per V).
    pub force_constant_mm_s2_per_v: f64,
    /// The input delay (samples of the run's period).
    pub delay_samples: f64,
    /// The same in ms.
    pub delay_ms: f64,
    /// The run's rate (Hz).
    pub rate_hz: f64,
}

/// The friction, as the plant file holds it, and the hysteresis seen two ways.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrictionJson {
    /// Breakaway towards +x (V): the mean of the sweeps after a motion each way, corrected.
    pub breakaway_pos_v: f64,
    /// Breakaway towards −x, as a magnitude (V).
    pub breakaway_neg_v: f64,
    /// Coulomb level while sliding in +x (V), from the square wave.
    pub sliding_pos_v: f64,
    /// Coulomb level while sliding in −x, as a magnitude (V).
    pub sliding_neg_v: f64,
    /// The hysteresis force at saturation from the linear fit (V).
    pub hysteresis_v: f64,
    /// Its width L (mm).
    pub hysteresis_width_mm: f64,
    /// The hysteresis as half the difference of the two sweep histories (V), if measured.
    pub hysteresis_from_sweeps_v: Option<f64>,
}

/// The heating the fit found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeatJson {
    /// τ (s).
    pub time_constant_s: f64,
    /// Bias per unit of heat (θ = 1 at 100 mm/s of sliding) (V).
    pub bias_v: f64,
    /// Loss of force constant per unit of heat.
    pub force_constant_loss: f64,
}

/// The run the data came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentifyRunJson {
    /// The open-loop plan ran to its end.
    pub completed: bool,
    /// Cycles run.
    pub cycles: u64,
    /// Where the run started, the plan's centre (mm).
    pub start_position_mm: f64,
    /// Pulses the window guard reversed.
    pub guard_reversals: u64,
    /// Sweeps it stopped at the window's edge.
    pub guard_stops: u64,
    /// `usb` or `rs232:BAUD`.
    pub link: String,
    /// `realtime` or `free`.
    pub pace: String,
}

/// `identify.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentifyJson {
    /// The linear part and the delay.
    pub model: ModelJson,
    /// MATLAB-`compare` fit of the simulated model on the estimation data (%).
    pub fit_percent: f64,
    /// The same on the validation segment (%).
    pub validation_fit_percent: f64,
    pub friction: FrictionJson,
    /// The heating, if the data show one.
    pub heat: Option<HeatJson>,
    /// Samples of the two segments the fits cover.
    pub samples: u64,
    /// Samples of the estimation segment.
    pub estimation_samples: usize,
    /// Samples of the validation segment.
    pub validation_samples: usize,
    /// Rows of the equation-error regression (sliding samples of the estimation segment).
    pub regression_rows: usize,
    /// RMS of its acceleration residual (mm/s²).
    pub residual_rms_mm_s2: f64,
    /// Every sweep (Fig. 5).
    pub sweeps: Vec<Sweep>,
    /// The plant file written beside (`--plant` for track, surgery, paper, demo).
    pub plant_file: String,
    pub run: IdentifyRunJson,
}

impl IdentifyJson {
    /// The figures of `id`, identified from the run `run`, the plant file written as `plant_file`.
    pub fn new(id: &Identification, run: IdentifyRunJson, plant_file: &str) -> Self {
        let n = id.plant.nominal;
        let delay = id.plant.delay.map_or((0.0, 0.0, 0.0), |d| {
            (d.samples, d.seconds() * 1e3, d.rate_hz)
        });
        let f = id
            .plant
            .friction
            .clone()
            .unwrap_or(pum_device_mock::plant::Friction {
                breakaway_pos_v: f64::NAN,
                breakaway_neg_v: f64::NAN,
                sliding_pos_v: f64::NAN,
                sliding_neg_v: f64::NAN,
                stribeck_velocity_mm_s: f64::NAN,
                viscous_ratio: f64::NAN,
            });
        Self {
            model: ModelJson {
                damping_per_s: n.damping,
                stiffness_per_s2: n.stiffness,
                force_constant_mm_s2_per_v: n.force_constant,
                delay_samples: delay.0,
                delay_ms: delay.1,
                rate_hz: delay.2,
            },
            fit_percent: id.fit_percent(),
            validation_fit_percent: id.validation_fit_percent(),
            friction: FrictionJson {
                breakaway_pos_v: f.breakaway_pos_v,
                breakaway_neg_v: f.breakaway_neg_v,
                sliding_pos_v: f.sliding_pos_v,
                sliding_neg_v: f.sliding_neg_v,
                hysteresis_v: id.linear.hysteresis_v,
                hysteresis_width_mm: id.linear.hysteresis_width_mm,
                hysteresis_from_sweeps_v: id.breakaway.hysteresis_v,
            },
            heat: id.plant.heat.as_ref().map(|h| HeatJson {
                time_constant_s: h.time_constant_s,
                bias_v: h.bias_v,
                force_constant_loss: h.force_constant_loss,
            }),
            samples: (id.estimation.range.len() + id.validation.range.len()) as u64,
            estimation_samples: id.estimation.range.len(),
            validation_samples: id.validation.range.len(),
            regression_rows: id.linear.rows,
            residual_rms_mm_s2: id.linear.residual_rms_mm_s2,
            sweeps: id.breakaway.sweeps.clone(),
            plant_file: plant_file.to_owned(),
            run,
        }
    }
}

/// `identify.json` when nothing could be identified.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentifyFailureJson {
    /// Why.
    pub error: String,
    pub run: IdentifyRunJson,
}

/// The identification section of report.md; `plots` are the stems written beside it.
pub fn identify_section(j: &IdentifyJson, plots: &[String]) -> String {
    let mut s = String::from("## Identification\n\n");
    let m = &j.model;
    let _ = writeln!(
        s,
        "Model (m = 1, the structure of the paper's (47)): **x'' + {:.2} x' + {:.2} x = {:.1} u**, \
         input delay **{:.3} samples** ({:.3} ms at {} Hz). Written to `{}` (the mock's profile \
         schema: `--plant` for `track`, `surgery`, `paper`, `demo`).\n",
        m.damping_per_s,
        m.stiffness_per_s2,
        m.force_constant_mm_s2_per_v,
        m.delay_samples,
        m.delay_ms,
        m.rate_hz,
        j.plant_file
    );
    let _ = writeln!(
        s,
        "| figure | value |\n|---|---|\n\
         | fit, estimation (MATLAB `compare`, simulated output) | {:.2} % over {} samples |\n\
         | fit, validation | {:.2} % over {} samples |\n\
         | breakaway +x / −x | {:.3} V / {:.3} V |\n\
         | sliding (Coulomb) +x / −x | {:.3} V / {:.3} V |\n\
         | hysteresis (fit; sweeps) | {:.3} V over L = {:.4} mm; {} |\n\
         | heating | {} |\n\
         | regression | {} rows, residual {:.1} mm/s² rms |\n\
         | window guard | {} pulses reversed, {} sweeps stopped |\n",
        j.fit_percent,
        j.estimation_samples,
        j.validation_fit_percent,
        j.validation_samples,
        j.friction.breakaway_pos_v,
        j.friction.breakaway_neg_v,
        j.friction.sliding_pos_v,
        j.friction.sliding_neg_v,
        j.friction.hysteresis_v,
        j.friction.hysteresis_width_mm,
        j.friction
            .hysteresis_from_sweeps_v
            .map_or("-".to_owned(), |h| format!("{h:.3} V")),
        j.heat.map_or("none found".to_owned(), |h| format!(
            "τ {:.2} s, bias {:.3} V and loss {:.3} of T per unit of heat",
            h.time_constant_s, h.bias_v, h.force_constant_loss
        )),
        j.regression_rows,
        j.residual_rms_mm_s2,
        j.run.guard_reversals,
        j.run.guard_stops,
    );
    let _ = writeln!(
        s,
        "Sweeps (Fig. 5): the drive at which the slider broke away, as applied and corrected for \
         the spring, the hysteresis and the heat of the fit.\n\n\
         | direction | after a motion | reached V | breakaway V | corrected V |\n|---|---|---|---|---|"
    );
    for w in &j.sweeps {
        let dir = |x: f64| if x > 0.0 { "+x" } else { "−x" };
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {} | {} |",
            dir(w.direction),
            dir(w.history),
            w.peak_v,
            w.raw_v
                .map_or("no motion".to_owned(), |v| format!("{v:.3}")),
            w.corrected_v.map_or("-".to_owned(), |v| format!("{v:.3}")),
        );
    }
    s.push('\n');
    for p in plots {
        let _ = writeln!(s, "![{p}]({p}.svg)");
    }
    s.push('\n');
    s
}
