//! Before any motion (DESIGN.md "Safety"): the link budget, the box, the sensors with both
//! heartbeats, the first samples, the travel limits, servo off, output 0, `ERR?` = 0; then the
//! law and the cycle are built around the measured start position.

use std::time::{Duration, Instant};

use pum_protocols::can::{EncoderStatus, ForceStatus, Node};
use pum_protocols::gcs::MockClock;
use pum_protocols::gcs::drive::{SMO_FULL_SCALE, volts_from_smo};

use super::cycle::{
    CycleMotion, MotionRun, RunEnd, SurgeryCycle, TRACK_SETTLE_PHASE, TRACK_STOPPED_PHASE,
};
use super::error::{FirstSamplesError, ParameterError};
use super::output_guard::{GUARD_LOG, GuardError, OutputGuard};
use super::preflight::{
    DelaySource, ExpectedDelay, PreflightReport, PreflightVerdict, expected_delay, predict,
};
use super::realtime::RealtimeReport;
use super::run_result::CompensationReport;
use super::sample_guard::SampleGuard;
use super::timing::MicrosHistogram;
use super::timing_figures::measure_naive_sleep;
use super::track_end::TrackEnd;
use super::{MotionSpec, Pace, RunSpec, RuntimeError, interrupt};
use crate::can::heartbeat::{NODES, node_index};
use crate::can::{Gathered, SampleWait, SensorEvent, SensorInput, SensorRxConfig, SensorRxStats};
use crate::control::{
    ClosedLoop, ClosedLoopError, ControllerConfig, DelaySamples, LawKind, MAX_DELAY_SAMPLES,
    SamplePeriod, eso,
};
use crate::gcs::link_budget::DEFAULT_ERROR_POLL;
use crate::gcs::{BoxInfo, C867, DriverConfig, LinkBudget, RunLinkConfig, Verdict};
use crate::identify::{IdentifyPlan, OpenLoopDrive, Phase as IdentifyPhase};
use crate::metrics::MetricsAccumulator;
use crate::record::RecorderLinks;
use crate::sim::{Compensation, SimRun};
use crate::surgery::SurgeryStep;

/// The phase of `identify`'s records after a stop: after the plan's phases (job.rs names them).
pub(crate) const IDENTIFY_STOPPED_PHASE: u16 = IdentifyPhase::ALL.len() as u16;
/// The phase of `identify`'s settle.
pub(crate) const IDENTIFY_SETTLE_PHASE: u16 = IDENTIFY_STOPPED_PHASE + 1;

/// How long the first samples may take, per try (three tries).
const FIRST_SAMPLE_WAIT: Duration = Duration::from_millis(200);
/// SYNCs sent for the first samples before the setup gives up.
const FIRST_SAMPLE_SYNCS: u32 = 3;

/// Longest run accepted (s): an hour at 1 kHz is 3.6 M trace rows (~400 MB of CSV).
pub const MAX_DURATION_S: f64 = 3600.0;

/// The box and the sensors, connected and checked; nothing has moved.
#[derive(Debug)]
pub struct Connected {
    /// The driver (setup phase).
    pub driver: C867,
    /// The sensors.
    pub input: SensorInput,
    /// The box as found.
    pub box_info: BoxInfo,
    /// The link budget at the rate.
    pub budget: LinkBudget,
    /// The first encoder sample (mm): the law's origin.
    pub start_position_mm: f64,
    /// The first force sample (N).
    pub start_force_n: f64,
    /// The pace, matched to the box (`--pace auto`) or checked against it.
    pub pace: Pace,
    /// The box is `pum-mock`, and this is how it runs (None: a real box).
    pub mock_clock: Option<MockClock>,
}

/// What the report needs from the setup, beside the result of the motion.
#[derive(Debug, Clone)]
pub struct RunContext {
    /// The box.
    pub box_info: BoxInfo,
    pub budget: LinkBudget,
    /// The law as it runs.
    pub controller: ControllerConfig,
    pub compensation: CompensationReport,
    /// The pre-flight's prediction.
    pub preflight: Option<PreflightReport>,
    /// Start position (mm).
    pub start_position_mm: f64,
    /// The run's position window (mm).
    pub window_mm: (f64, f64),
    /// Cycles planned.
    pub planned_cycles: u64,
    /// The naive sleep loop's period error, if measured.
    pub naive: Option<MicrosHistogram>,
    /// Real-time settings (filled by the session).
    pub realtime: RealtimeReport,
    /// Rx counters at the start of the motion (for the bus load of the run).
    pub rx_at_start: SensorRxStats,
    /// SYNCs sent before the motion.
    pub syncs_at_start: u64,
    /// The bus as opened.
    pub bus: Option<crate::can::BusInfo>,
    /// The sensors' node ids.
    pub node_ids: crate::can::NodeIds,
    /// The pace the cycle runs at.
    pub pace: Pace,
}

fn check_parameters(spec: &RunSpec) -> Result<(), ParameterError> {
    if !(spec.rate_hz.is_finite() && spec.rate_hz >= 1.0 && spec.rate_hz <= 10_000.0) {
        return Err(ParameterError::Rate {
            rate_hz: spec.rate_hz,
        });
    }
    let max_frequency_hz = spec.rate_hz / 10.0;
    let cycles_fit = |duration_s: f64| {
        duration_s.is_finite() && duration_s * spec.rate_hz >= 1.0 && duration_s <= MAX_DURATION_S
    };
    if let MotionSpec::OpenLoop(o) = &spec.motion {
        if !o.drive.is_valid() || o.drive.frequency_hz > max_frequency_hz {
            return Err(ParameterError::OpenLoopDrive {
                amplitude_v: o.drive.amplitude_v,
                frequency_hz: o.drive.frequency_hz,
                max_frequency_hz,
            });
        }
        if !cycles_fit(o.duration_s) {
            return Err(ParameterError::OpenLoopDuration {
                duration_s: o.duration_s,
                max_s: MAX_DURATION_S,
            });
        }
        if !(o.window_mm.is_finite() && o.window_mm > 0.0) {
            return Err(ParameterError::OpenLoopWindow {
                window_mm: o.window_mm,
            });
        }
    }
    if let MotionSpec::Track(t) = &spec.motion {
        if !(t.amplitude_mm.is_finite() && t.amplitude_mm > 0.0 && t.amplitude_mm <= 9.0) {
            return Err(ParameterError::Amplitude {
                amplitude_mm: t.amplitude_mm,
            });
        }
        if !(t.frequency_hz.is_finite()
            && t.frequency_hz > 0.0
            && t.frequency_hz <= max_frequency_hz)
        {
            return Err(ParameterError::Frequency {
                frequency_hz: t.frequency_hz,
                max_frequency_hz,
            });
        }
        if !cycles_fit(t.duration_s) {
            return Err(ParameterError::Duration {
                duration_s: t.duration_s,
                max_s: MAX_DURATION_S,
            });
        }
    }
    if let MotionSpec::Identify(plan) = &spec.motion {
        let at_rate = IdentifyPlan {
            sample_period_s: 1.0 / spec.rate_hz,
            ..(**plan).clone()
        };
        at_rate.validate()?;
    }
    Ok(())
}

/// The stages of the setup, in order. After each one, a Ctrl-C (or SIGTERM) that came at any
/// time so far stops the run before any motion: nothing but a zero drive is ever written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetupStage {
    /// The arguments are checked, the link budget allows the rate.
    Validated,
    /// The box answered `*IDN?` and the connect's queries.
    BoxConnected,
    /// The pace is matched to the box.
    PaceMatched,
    /// The CAN bus is open, NMT start sent.
    BusOpen,
    /// Both heartbeats came.
    Heartbeats,
    /// The first samples came: the start position.
    FirstSamples,
    /// Travel checked, servo off, output 0, error register 0, the law built.
    Prepared,
    /// The naive sleep baseline is measured (realtime pace).
    Baseline,
    /// The real-time settings are applied; the next step is the first SYNC.
    Realtime,
}

impl SetupStage {
    /// Every stage, in order.
    pub const ALL: [SetupStage; 9] = [
        SetupStage::Validated,
        SetupStage::BoxConnected,
        SetupStage::PaceMatched,
        SetupStage::BusOpen,
        SetupStage::Heartbeats,
        SetupStage::FirstSamples,
        SetupStage::Prepared,
        SetupStage::Baseline,
        SetupStage::Realtime,
    ];

    /// `validated`, `box`, `pace`, `bus`, `heartbeats`, `first-samples`, `prepared`,
    /// `baseline`, `realtime`.
    pub fn name(self) -> &'static str {
        match self {
            SetupStage::Validated => "validated",
            SetupStage::BoxConnected => "box",
            SetupStage::PaceMatched => "pace",
            SetupStage::BusOpen => "bus",
            SetupStage::Heartbeats => "heartbeats",
            SetupStage::FirstSamples => "first-samples",
            SetupStage::Prepared => "prepared",
            SetupStage::Baseline => "baseline",
            SetupStage::Realtime => "realtime",
        }
    }
}

/// A test seam, and nothing else: `PUM_BRIDGE_PAUSE_AFTER=<stage name>` holds the setup for
/// [`STAGE_PAUSE`] after that stage (and logs that it does), so that a test can send SIGINT
/// into exactly that window of the setup (tests/edges_interrupt.rs).
pub const PAUSE_AFTER_ENV: &str = "PUM_BRIDGE_PAUSE_AFTER";

/// How long [`PAUSE_AFTER_ENV`] holds the setup.
pub const STAGE_PAUSE: Duration = Duration::from_millis(400);

/// Marks `stage` passed: the test seam's pause, then any Ctrl-C so far stops the run.
pub fn stage_passed(stage: SetupStage) -> Result<(), RuntimeError> {
    log::debug!("setup: {} passed", stage.name());
    if std::env::var_os(PAUSE_AFTER_ENV).is_some_and(|v| v == stage.name()) {
        log::info!(
            "setup: holding {} ms after stage {} ({PAUSE_AFTER_ENV})",
            STAGE_PAUSE.as_millis(),
            stage.name()
        );
        std::thread::sleep(STAGE_PAUSE);
    }
    if interrupt::interrupts() > 0 {
        Err(RuntimeError::InterruptedBeforeMotion)
    } else {
        Ok(())
    }
}

/// Everything about `spec` that can be checked without the hardware: the rate, the motion's
/// amplitude, frequency and duration, the delay compensation, and whether the link can carry the
/// rate. A run's caller checks this before it creates anything (the run folder), so that a typo
/// leaves nothing behind.
pub fn validate(spec: &RunSpec) -> Result<LinkBudget, RuntimeError> {
    check_parameters(spec)?;
    SamplePeriod::from_rate_hz(spec.rate_hz).map_err(ParameterError::from)?;
    if let Compensation::Samples(d) = spec.compensate {
        DelaySamples::new(d.samples()).map_err(ParameterError::from)?;
    }
    let budget = LinkBudget::compute(spec.link, spec.rate_hz, Some(DEFAULT_ERROR_POLL));
    if budget.verdict == Verdict::Refused && !spec.force_rate {
        return Err(RuntimeError::RateTooHigh(Box::new(budget)));
    }
    Ok(budget)
}

/// Budget, box, sensors, first samples. Refuses with a message that names what is wrong.
pub fn connect(spec: &RunSpec, links: &RecorderLinks) -> Result<Connected, RuntimeError> {
    let budget = validate(spec)?;
    stage_passed(SetupStage::Validated)?;
    match budget.verdict {
        Verdict::Refused => log::warn!("{} (forced)", budget.refusal_message()),
        Verdict::Marginal => log::warn!("{}", budget.summary()),
        Verdict::Fits => log::info!("{}", budget.summary()),
    }
    let config = DriverConfig {
        transcript: Some(links.serial.clone()),
        ..DriverConfig::default()
    };
    let mut driver = C867::connect(&spec.port, spec.link, config)?;
    let box_info = driver.box_info()?;
    stage_passed(SetupStage::BoxConnected)?;
    let mock_clock = MockClock::from_firmware(&box_info.firmware);
    let pace = spec.pace.resolve(mock_clock)?;
    log::info!(
        "box {} {} (firmware {}), stage {}, travel {}…{} mm, max output {}",
        box_info.model,
        box_info.serial_number,
        box_info.firmware,
        box_info.stage,
        box_info.travel.min_mm,
        box_info.travel.max_mm,
        box_info.max_motor_output
    );
    let rx_config = SensorRxConfig {
        log: Some(links.can.clone()),
        ..SensorRxConfig::default()
    };
    log::info!(
        "pace {pace}{}",
        match (spec.pace, mock_clock) {
            (super::PaceRequest::Auto, Some(_)) =>
                " (auto: the box is pum-mock and says how it runs)",
            (super::PaceRequest::Auto, None) => " (auto: a real box)",
            _ => "",
        }
    );
    stage_passed(SetupStage::PaceMatched)?;
    let mut input = SensorInput::connect_with(&spec.can, rx_config, spec.sensors.as_deref())?;
    stage_passed(SetupStage::BusOpen)?;
    wait_for_heartbeats(&input, spec.heartbeat_wait)?;
    log::info!("sensors: both heartbeats heard");
    stage_passed(SetupStage::Heartbeats)?;
    let (start_position_mm, start_force_n) = first_samples(&mut input)?;
    log::info!("start at {start_position_mm:.4} mm, force {start_force_n:.6} N");
    stage_passed(SetupStage::FirstSamples)?;
    Ok(Connected {
        driver,
        input,
        box_info,
        budget,
        start_position_mm,
        start_force_n,
        pace,
        mock_clock,
    })
}

fn wait_for_heartbeats(input: &SensorInput, wait: Duration) -> Result<(), RuntimeError> {
    let until = Instant::now() + wait;
    let mut heard = [false; 2];
    while !heard.iter().all(|&h| h) {
        match input.rx.events().recv_deadline(until) {
            Ok(SensorEvent::Heartbeat { node, .. } | SensorEvent::NodeRecovered { node, .. }) => {
                heard[node_index(node)] = true;
            }
            Ok(SensorEvent::BusError { detail, .. }) => {
                return Err(FirstSamplesError::BusFailed { detail }.into());
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    let missing: Vec<String> = NODES
        .into_iter()
        .filter(|&n| !heard[node_index(n)])
        .map(|n| input.node_ids().name(n))
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(RuntimeError::NoHeartbeat {
            nodes: missing.join(" and the "),
            waited_ms: wait.as_millis() as u64,
        })
    }
}

/// One SYNC, both samples (three tries): the start position and force.
fn first_samples(input: &mut SensorInput) -> Result<(f64, f64), RuntimeError> {
    let ids = input.node_ids();
    let mut pairing = input.pairing();
    let mut missing = Vec::new();
    for _ in 0..FIRST_SAMPLE_SYNCS {
        let sent = input.sync(&mut pairing)?;
        let mut wait = SampleWait::new(sent.at + FIRST_SAMPLE_WAIT, None);
        while let Gathered::Event { .. } = wait.next(input, &mut pairing) {}
        let Some(samples) = pairing.close() else {
            continue;
        };
        match (samples.encoder, samples.force) {
            (Some(e), Some(f)) => {
                if e.status.contains(EncoderStatus::SENSOR_FAULT) {
                    let node = Node::Encoder;
                    return Err(FirstSamplesError::SensorFault { node, ids }.into());
                }
                if f.status.contains(ForceStatus::SENSOR_FAULT) {
                    let node = Node::ForceSensor;
                    return Err(FirstSamplesError::SensorFault { node, ids }.into());
                }
                if f.status.contains(ForceStatus::OVERLOAD) {
                    return Err(FirstSamplesError::Overload { ids }.into());
                }
                return Ok((e.position_mm, f.force_n));
            }
            (e, f) => {
                missing = [
                    (e.is_none(), Node::Encoder),
                    (f.is_none(), Node::ForceSensor),
                ]
                .into_iter()
                .filter(|&(m, _)| m)
                .map(|(_, n)| n)
                .collect();
            }
        }
    }
    if missing.is_empty() {
        // No SYNC's pairing closed at all: nothing came from either node.
        missing = NODES.to_vec();
    }
    Err(FirstSamplesError::NoSample {
        missing,
        ids,
        syncs: FIRST_SAMPLE_SYNCS,
        wait_ms: FIRST_SAMPLE_WAIT.as_millis() as u64,
    }
    .into())
}

/// The link budget's upper end `budget_samples` when `law` compensates it instead of the plant
/// file's `measured` delay: in realtime, for a law that tolerates over-compensation, when the
/// budget is the longer; None: the measured delay.
fn upper_end_over_measured(
    measured: f64,
    budget_samples: f64,
    pace: Pace,
    law: LawKind,
) -> Option<f64> {
    (pace == Pace::Realtime && law.tolerates_over_compensation() && budget_samples > measured)
        .then_some(budget_samples)
}

/// The delay the law compensates, and why.
fn compensation(
    spec: &RunSpec,
    budget: &LinkBudget,
    pace: Pace,
    mock_clock: Option<MockClock>,
    expected: ExpectedDelay,
) -> Result<CompensationReport, RuntimeError> {
    let (samples, note) = match (spec.compensate, pace) {
        (Compensation::Off, _) => (0.0, "off: the laws as printed".to_owned()),
        (Compensation::Samples(d), _) => {
            (d.samples(), format!("{} samples, as given", d.samples()))
        }
        // A measured delay is what the host did while identify ran; a host slower on the day
        // under-compensates it. A law that tolerates over-compensation (ITSMAIBC's predictor:
        // m663 at auto gains, 1 kHz, one sample compensated, 2.18 µm on a 1 Hz sine with a real
        // 0.1 and 2.26 µm with the real 1, 8.62 µm with a real 1.5; tests/control_auto_gains.rs)
        // compensates the link budget's upper end in realtime when that is the longer.
        (Compensation::Auto, pace) if expected.source == DelaySource::PlantFile => {
            let budget_samples =
                super::preflight::link_budget_samples(budget, spec.rate_hz).min(MAX_DELAY_SAMPLES);
            let measured = format!(
                "the delay the plant file measured, {:.3} samples at {} Hz",
                expected.samples, spec.rate_hz
            );
            if let Some(upper) =
                upper_end_over_measured(expected.samples, budget_samples, pace, spec.law)
            {
                (
                    upper,
                    format!(
                        "auto: the link budget's upper end, {budget_samples:.3} samples ({} and \
                         the host's {:.3} ms), longer than {measured}: {} tolerates \
                         over-compensation, not a host slower than when identify ran",
                        budget.link,
                        super::preflight::HOST_LATENCY_S * 1e3,
                        spec.law.name()
                    ),
                )
            } else {
                (expected.samples, format!("auto: {measured}"))
            }
        }
        // The delay the pre-flight expects: the link's and the host's (SYNC → samples → the
        // law → the writer). Compensating only the link's left a quarter sample that the
        // pre-flight's simulation — rightly — saw chatter at 1.8 V per sample with ITSMAIBC.
        // The estimate is an upper end (a pty or a fast adapter adds next to nothing: the mock's
        // realtime stage 0.1 samples where the estimate over usb is 0.76): each law takes its
        // share of it (LawKind::share_of_estimated_delay).
        (Compensation::Auto, Pace::Realtime) => {
            let whole = expected.samples.min(MAX_DELAY_SAMPLES);
            let share = spec.law.share_of_estimated_delay();
            let link = format!(
                "the link's {:.3} ms ({}) and the host's {:.3} ms",
                budget.expected_delay_s * 1e3,
                budget.link,
                super::preflight::HOST_LATENCY_S * 1e3
            );
            let note = if share == 1.0 {
                format!("auto: the expected delay, {whole:.3} samples: {link}")
            } else {
                format!(
                    "auto: {share} of the expected delay, {:.3} of {whole:.3} samples ({link}): \
                     the delay-aware ESO chatters when it compensates more delay than there is, \
                     and the estimate is an upper end (a measured delay: --plant)",
                    whole * share
                )
            };
            (whole * share, note)
        }
        (Compensation::Auto, Pace::Free) => match mock_clock {
            Some(MockClock::Lockstep {
                apply_delay_samples,
            }) => (
                apply_delay_samples.min(MAX_DELAY_SAMPLES),
                format!(
                    "auto in free pace: {apply_delay_samples} samples, the lockstep mock's own \
                     apply delay (its *IDN? says so; a virtual delay cannot be measured)"
                ),
            ),
            _ => (
                0.0,
                "auto in free pace: 0 — the delay of a lockstep mock is virtual and this one did \
                 not state it; give --compensate SAMPLES to compensate it"
                    .to_owned(),
            ),
        },
    };
    DelaySamples::new(samples).map_err(ParameterError::from)?;
    Ok(CompensationReport {
        requested: spec.compensate.to_string(),
        applied_samples: samples,
        note,
    })
}

/// Checks the travel, switches the servo off and the output to 0, builds the law and the cycle
/// around the start position, and starts the run link. Nothing moves yet.
pub fn prepare_motion(
    spec: &RunSpec,
    connected: Connected,
    links: &RecorderLinks,
) -> Result<(MotionRun, RunContext), RuntimeError> {
    let Connected {
        mut driver,
        input,
        box_info,
        budget,
        start_position_mm,
        start_force_n,
        pace,
        mock_clock,
    } = connected;
    let travel = box_info.travel;
    if !travel.contains(start_position_mm) {
        return Err(RuntimeError::Travel {
            what: "the start position".into(),
            low_mm: start_position_mm,
            high_mm: start_position_mm,
            margin_mm: 0.0,
            tmn_mm: travel.min_mm,
            tmx_mm: travel.max_mm,
        });
    }
    let period = SamplePeriod::from_rate_hz(spec.rate_hz).map_err(ParameterError::from)?;
    let expected_delay = expected_delay(spec, &budget, pace, mock_clock);
    let compensation = compensation(spec, &budget, pace, mock_clock, expected_delay)?;
    let mut controller = ControllerConfig {
        sample_period: period,
        delay_compensation: DelaySamples::new(compensation.applied_samples)
            .map_err(ParameterError::from)?,
        plant: spec.law_plant(),
        adaptation: spec.adaptation,
        ..ControllerConfig::new(spec.law, spec.gains)
    };
    if spec.rate_hz < 1000.0 {
        // The forward-Euler ESO at 150 Hz chatters below ≈ 950 Hz (control::eso).
        controller.eso_bandwidth_hz = eso::bandwidth_for_rate_hz(period);
    }
    let margin = spec.safety.window_margin_mm;
    let ts_s = period.seconds();
    let (
        closed_loop,
        motion,
        window_mm,
        planned_cycles,
        metrics_start_s,
        (stopped_phase, settle_phase),
    ) = match &spec.motion {
        MotionSpec::Track(t) => {
            let (lo, hi) = t.wave.extent_mm(t.amplitude_mm);
            let (low_mm, high_mm) = (
                start_position_mm + lo - margin,
                start_position_mm + hi + margin,
            );
            if !(travel.contains(low_mm) && travel.contains(high_mm)) {
                return Err(RuntimeError::Travel {
                    what: format!(
                        "the {} of ±{} mm around the start at {start_position_mm:.4} mm",
                        t.wave, t.amplitude_mm
                    ),
                    low_mm: start_position_mm + lo,
                    high_mm: start_position_mm + hi,
                    margin_mm: margin,
                    tmn_mm: travel.min_mm,
                    tmx_mm: travel.max_mm,
                });
            }
            let reference = t
                .wave
                .reference(t.amplitude_mm, t.frequency_hz, start_position_mm);
            let experiment_cycles = (t.duration_s / ts_s).round() as u64;
            // The same window as the offline simulation of the same run.
            let window_start_s =
                SimRun::new(controller, reference.clone(), t.duration_s).window_start_s();
            // The end: to rest, back to the start, a hold (track_end.rs).
            let end = TrackEnd::new(
                t.wave,
                reference.clone(),
                t.frequency_hz,
                start_position_mm,
                experiment_cycles as f64 * ts_s,
            )
            .map_err(ClosedLoopError::from)?;
            let cycles = experiment_cycles + end.cycles(ts_s);
            let cycle = ClosedLoop::new(&controller, reference, start_position_mm)?;
            (
                cycle,
                CycleMotion::Track {
                    experiment_cycles,
                    end,
                },
                (low_mm, high_mm),
                cycles,
                window_start_s,
                (TRACK_STOPPED_PHASE, TRACK_SETTLE_PHASE),
            )
        }
        MotionSpec::OpenLoop(o) => {
            let (low_mm, high_mm) = (
                start_position_mm - o.window_mm,
                start_position_mm + o.window_mm,
            );
            if !(travel.contains(low_mm) && travel.contains(high_mm)) {
                return Err(RuntimeError::Travel {
                    what: format!(
                        "the open-loop window of ±{} mm around the start at \
                         {start_position_mm:.4} mm",
                        o.window_mm
                    ),
                    low_mm,
                    high_mm,
                    margin_mm: 0.0,
                    tmn_mm: travel.min_mm,
                    tmx_mm: travel.max_mm,
                });
            }
            let cycles = (o.duration_s / ts_s).round() as u64;
            // The law is built (the cycle owns one) but never stepped: the drive is the
            // waveform's, one step of an open-loop plan.
            let drive = OpenLoopDrive::sine(o.drive, ts_s, cycles, start_position_mm)
                .map_err(ParameterError::from)?;
            let cycle = ClosedLoop::with_external_reference(&controller, start_position_mm)?;
            (
                cycle,
                CycleMotion::OpenLoop(Box::new(drive)),
                (low_mm, high_mm),
                cycles,
                0.0,
                (IDENTIFY_STOPPED_PHASE, IDENTIFY_SETTLE_PHASE),
            )
        }
        MotionSpec::Surgery(procedure) => {
            procedure.check_stage_travel(travel.min_mm, travel.max_mm)?;
            let step = SurgeryStep::new(procedure, start_position_mm, period)?;
            let limit_s = step.worst_case_duration_s(procedure);
            let steps = procedure.steps.len() as u16;
            let cycle = ClosedLoop::with_external_reference(&controller, start_position_mm)?;
            let surgery = SurgeryCycle {
                step,
                pending_abort: None,
                hold_phase: steps,
            };
            (
                cycle,
                CycleMotion::Surgery(Box::new(surgery)),
                (travel.min_mm, travel.max_mm),
                (limit_s / ts_s).ceil() as u64,
                0.0,
                // `stopped` after the hold, retract and done phases; the settle is `done`.
                (steps + 3, steps + 2),
            )
        }
        MotionSpec::Identify(plan) => {
            // The plan's soft window is what its guard keeps; the hard window (the sample
            // guard's stop) lies the run's margin beyond it, as a track's around its wave.
            let plan = IdentifyPlan {
                sample_period_s: ts_s,
                ..(**plan).clone()
            };
            let half_mm = plan.window_mm + margin;
            let (low_mm, high_mm) = (start_position_mm - half_mm, start_position_mm + half_mm);
            if !(travel.contains(low_mm) && travel.contains(high_mm)) {
                return Err(RuntimeError::Travel {
                    what: format!(
                        "the identification window of ±{} mm around the start at \
                         {start_position_mm:.4} mm",
                        plan.window_mm
                    ),
                    low_mm: start_position_mm - plan.window_mm,
                    high_mm: start_position_mm + plan.window_mm,
                    margin_mm: margin,
                    tmn_mm: travel.min_mm,
                    tmx_mm: travel.max_mm,
                });
            }
            let drive =
                OpenLoopDrive::new(&plan, start_position_mm).map_err(ParameterError::from)?;
            let cycle = ClosedLoop::with_external_reference(&controller, start_position_mm)?;
            (
                cycle,
                CycleMotion::OpenLoop(Box::new(drive)),
                (low_mm, high_mm),
                plan.max_cycles(),
                0.0,
                (IDENTIFY_STOPPED_PHASE, IDENTIFY_SETTLE_PHASE),
            )
        }
    };
    // Before any command that moves or enables anything: the run, simulated (preflight.rs).
    // An open-loop run (`identify`, a voltage waveform) runs no law: nothing to predict.
    let preflight = match &spec.motion {
        MotionSpec::Identify(_) | MotionSpec::OpenLoop(_) => None,
        _ => Some(predict(
            spec,
            &controller,
            start_position_mm,
            expected_delay,
            margin,
        )?),
    };
    match &preflight {
        Some(p) if p.verdict == PreflightVerdict::Refused => {
            return Err(RuntimeError::Preflight(Box::new(p.clone())));
        }
        Some(p) if p.verdict == PreflightVerdict::Overridden => {
            log::warn!("{} (overridden: --no-preflight)", p.refusal())
        }
        Some(p) => log::info!(
            "pre-flight: e_rms {:.2} µm, {:.1} % saturated, mean |Δu| {:.3} V predicted",
            p.e_rms_mm * 1e3,
            p.saturated_fraction * 100.0,
            p.mean_abs_du_v
        ),
        None => {}
    }
    // The box's clamp on |SMO| (parameter 0x9; 32767 in the reference means "full scale").
    let bound = box_info.max_motor_output.clamp(1, SMO_FULL_SCALE);
    let closed_loop = closed_loop.with_drive_bound_smo(bound)?;

    // From here on the box may be driven: the output guard watches this process first, so
    // that the motor is stopped whatever ends it (runtime/output_guard.rs).
    let output_guard = match &spec.guard {
        Some(exe) => Some(OutputGuard::start(
            exe,
            driver
                .duplicate_port_fd()
                .map_err(|source| GuardError::Start {
                    what: "duplicate the box's line",
                    source,
                })?,
            driver.axis(),
            Some(&links.dir.join(GUARD_LOG)),
        )?),
        None => None,
    };
    let armed = (move || -> Result<_, RuntimeError> {
        // Open loop, output 0, a clean error register.
        driver.set_servo(false)?;
        driver.set_open_loop_output(0)?;
        let error = driver.error()?;
        if !error.is_ok() {
            return Err(RuntimeError::BoxError {
                code: error.code,
                name: error.name,
                meaning: error.meaning,
            });
        }
        log::info!("servo off, output 0, error register 0");
        stage_passed(SetupStage::Prepared)?;
        let naive = match pace {
            Pace::Realtime if !spec.naive_baseline.is_zero() => {
                log::info!(
                    "measuring a naive sleep loop for {:.1} s (the jitter baseline)",
                    spec.naive_baseline.as_secs_f64()
                );
                // A Ctrl-C during the baseline ends it at once, and the run with it.
                let naive =
                    measure_naive_sleep(period_duration(spec.rate_hz), spec.naive_baseline, || {
                        interrupt::interrupts() == 0
                    });
                Some(naive)
            }
            _ => None,
        };
        stage_passed(SetupStage::Baseline)?;
        let link = driver.into_run_link(RunLinkConfig {
            transcript: Some(links.serial.clone()),
            ..RunLinkConfig::default()
        })?;
        Ok((naive, link))
    })();
    let (naive, link) = match armed {
        Ok(armed) => armed,
        Err(e) => {
            // Nothing moved: stand the guard down rather than let it #24 an idle box.
            if let Some(g) = output_guard {
                let _ = g.disarm();
            }
            return Err(e);
        }
    };
    let rx_at_start = input.rx.stats();
    let bus_info = input.info.clone();
    let node_ids = input.node_ids();
    let syncs_at_start = input.master.syncs_sent();
    let guard = SampleGuard::new(
        spec.safety.misses_held(pace),
        start_position_mm,
        start_force_n,
        window_mm.0,
        window_mm.1,
    );
    let metrics = MetricsAccumulator::new(metrics_start_s, volts_from_smo(bound));
    let mut run = MotionRun::new(
        input,
        link,
        links.cycles.clone(),
        pace,
        period_duration(spec.rate_hz),
        spec.sample_wait(pace),
        spec.partner_wait(pace),
        closed_loop,
        motion,
        guard,
        metrics,
        planned_cycles,
        RunEnd {
            stopped_phase,
            settle_phase,
            // The zero must have taken effect: the delay the law compensates (a lockstep mock's
            // apply delay), or the link's expected delay on the wall clock.
            settle_cycles: RunEnd::settle_cycles_for(compensation.applied_samples.max(
                match pace {
                    Pace::Realtime => budget.expected_delay_samples,
                    Pace::Free => 0.0,
                },
            )),
        },
    );
    run.output_guard = output_guard;
    run.record_health = Some(links.health.clone());
    run.run_events = Some(links.events.clone());
    run.record_best_effort = spec.record_best_effort;
    Ok((
        run,
        RunContext {
            box_info,
            budget,
            controller,
            compensation,
            start_position_mm,
            window_mm,
            planned_cycles,
            naive,
            preflight,
            realtime: RealtimeReport::default(),
            rx_at_start,
            syncs_at_start,
            bus: Some(bus_info),
            node_ids,
            pace,
        },
    ))
}

/// The period of `rate_hz` as a `Duration`, to the nanosecond.
pub fn period_duration(rate_hz: f64) -> Duration {
    Duration::from_nanos((1e9 / rate_hz).round() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn itsmaibc_compensates_the_budget_over_a_shorter_measured_delay_in_realtime_only() {
        let it = LawKind::Itsmaibc;
        assert_eq!(
            upper_end_over_measured(0.12, 0.76, Pace::Realtime, it),
            Some(0.76)
        );
        // A measured delay longer than the budget (a real USB frame) is kept.
        assert_eq!(upper_end_over_measured(1.0, 0.76, Pace::Realtime, it), None);
        // Lockstep: the delay is the mock's own, exactly.
        assert_eq!(upper_end_over_measured(0.12, 0.76, Pace::Free, it), None);
        // The delay-aware ESO chatters over-compensated: the measured delay, always.
        for law in [LawKind::PidEso, LawKind::AibcEso, LawKind::PidsmcEso] {
            assert_eq!(
                upper_end_over_measured(0.12, 0.76, Pace::Realtime, law),
                None
            );
        }
    }
}
