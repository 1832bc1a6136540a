//! After the motion: `#24` if the run stopped on a fault (after its zero drive was written),
//! the run link back to the driver, output 0 (`SMO 1 0`), `ERR?`, NMT stop, the bus closed. The
//! servo stays off: the box then holds nothing, and the report says so. Then the figures.

use std::time::{Duration, Instant};

use super::cycle::{CycleMotion, MotionRun};
use super::run_result::{OpenLoopRun, RunResult, ShutdownReport, SurgeryRun};
use super::setup::RunContext;
use super::timing_figures::{NodeTiming, RunTiming};
use super::{MotionSpec, Pace, RunSpec};
use crate::can::bus_load;
use crate::gcs::{LinkEvent, SerialLink};
use pum_protocols::can::Node;

/// How long the shutdown waits for the writer to report the zero drive and `#24` written.
const WRITE_WAIT: Duration = Duration::from_millis(100);

/// Stops everything the safe way and gathers the run's figures.
pub fn finish(mut run: MotionRun, ctx: RunContext, spec: &RunSpec) -> RunResult {
    let ended = run.ended.unwrap_or_else(Instant::now);
    let started = run.started.unwrap_or(ended);
    run.flush_records();
    let mut shutdown = ShutdownReport::default();

    // `#24` after a fault, once the zero drive has left (the writer would overtake it).
    if run.stop.is_some() && run.emergency_stops_sent == 0 {
        if run.link.handle().emergency_stop().is_ok() {
            run.emergency_stops_sent += 1;
        } else {
            shutdown
                .steps
                .push("#24 could not be queued: the serial writer has stopped".into());
        }
    }
    if run.emergency_stops_sent > 0 {
        let until = Instant::now() + WRITE_WAIT;
        while !run.emergency_stop_written {
            match run.link.events().recv_deadline(until) {
                Ok(LinkEvent::EmergencyStopWritten { .. }) => run.emergency_stop_written = true,
                Ok(_) => {}
                Err(_) => break,
            }
        }
        shutdown.steps.push(if run.emergency_stop_written {
            "#24 (stop all) written".into()
        } else {
            "#24 not written: the line is gone".into()
        });
    }
    shutdown.emergency_stop_written = run.emergency_stop_written;
    let log_dropped_link = run.link.stats().log_entries_dropped;

    let MotionRun {
        input,
        link,
        records,
        motion,
        pairing,
        metrics,
        timing,
        stop,
        recorder_dropped,
        events_dropped,
        drives_refused,
        bus_error_detail,
        next_k,
        last_position,
        settling_since,
        held_cycles,
        output_guard,
        ..
    } = run;
    let zero_cycle = settling_since.or(stop.and_then(|s| s.zero_cycle));
    let end = last_position.map(|(cycle, position_mm)| super::EndPosition {
        position_mm,
        cycle,
        cycles_after_zero: zero_cycle.and_then(|z| cycle.checked_sub(z)),
    });
    drop(records);
    let syncs_sent = input.master.syncs_sent();
    let mut log_entries_dropped = log_dropped_link + input.master.log_dropped() + events_dropped;
    let (link_stats, driver_stats) = match link.finish() {
        Ok((mut driver, stats, _events)) => {
            // The register first: after `#24` it holds 10, which would fail the SMO's check.
            match driver.error() {
                Ok(e) => shutdown.steps.push(format!(
                    "ERR? before the output reset: {} {}",
                    e.code, e.name
                )),
                Err(e) => shutdown.steps.push(format!("ERR? failed: {e}")),
            }
            match driver.set_open_loop_output(0) {
                Ok(()) => shutdown.steps.push("SMO 1 0: output 0".into()),
                Err(e) => shutdown.steps.push(format!("SMO 1 0 failed: {e}")),
            }
            match driver.error() {
                Ok(e) => {
                    shutdown.final_error_code = Some(e.code);
                    shutdown
                        .steps
                        .push(format!("ERR? after the run: {} {}", e.code, e.name));
                }
                Err(e) => shutdown.steps.push(format!("final ERR? failed: {e}")),
            }
            log_entries_dropped += driver.stats().log_entries_dropped;
            (stats, driver.stats())
        }
        Err(e) => {
            shutdown
                .steps
                .push(format!("the run link did not stop cleanly: {e}"));
            (Default::default(), Default::default())
        }
    };
    shutdown.steps.push(
        "servo left off (SVO 1 0): the box does not hold the position; SVO 1 1 hands it back to \
         the box's own loop"
            .into(),
    );
    // The motor is at 0 (or cannot be reached by anyone): the guard stands down.
    if let Some(guard) = output_guard {
        shutdown.steps.push(match guard.disarm() {
            Ok(()) => "output guard stood down".into(),
            Err(e) => format!("output guard: {e}"),
        });
    }
    let rx_now = input.rx.stats();
    // In free pace the cycles run faster than the rate against a lockstep mock: the bus load
    // at the rate is what a real bus would carry, so the window is the cycles' nominal time.
    let window_s = match ctx.pace {
        Pace::Realtime => ended.saturating_duration_since(started).as_secs_f64(),
        Pace::Free => next_k as f64 / spec.rate_hz,
    };
    let load = {
        let d = |a: u64, b: u64| a.saturating_sub(b);
        let samples = d(rx_now.encoder_samples, ctx.rx_at_start.encoder_samples)
            + d(rx_now.force_samples, ctx.rx_at_start.force_samples);
        let small =
            d(rx_now.heartbeats, ctx.rx_at_start.heartbeats) + d(syncs_sent, ctx.syncs_at_start);
        let emcys = d(rx_now.emcys, ctx.rx_at_start.emcys);
        bus_load::estimate([(1, small), (8, samples + emcys)], window_s)
    };
    let (rx_stats, bus_stats) = match input.shutdown() {
        Ok((rx, bus)) => {
            shutdown
                .steps
                .push("NMT stop all (02 00) sent; the CAN bus closed".into());
            log_entries_dropped += rx.log_dropped;
            (Some(rx), Some(bus))
        }
        Err(e) => {
            shutdown.steps.push(format!("CAN shutdown: {e}"));
            (None, None)
        }
    };

    let run_cycles = next_k;
    let encoder = pairing.counts(Node::Encoder);
    let force = pairing.counts(Node::ForceSensor);
    let period_error = timing.period_error.summary();
    let latency = timing.latency.summary();
    let samples_in = timing.samples_in.summary();
    let bridge_added = timing.bridge_added.summary();
    let naive = ctx.naive.as_ref().map(|h| h.summary());
    let period_s = 1.0 / spec.rate_hz;
    let link_transfer_s = match spec.link {
        SerialLink::Rs232 { .. } => ctx.budget.drive_wire_time_s,
        SerialLink::Usb => ctx.budget.expected_delay_s,
    };
    let real_time = ctx.pace == Pace::Realtime;
    let timing = RunTiming {
        pace: ctx.pace,
        real_time,
        note: if real_time {
            "realtime pace: deadlines on the wall clock; these figures are the loop's real timing"
                .into()
        } else {
            "free pace against a lockstep mock: each SYNC follows the previous drive at once and \
             the mock's plant advances one period per SYNC; the timing figures are NOT real-time \
             figures"
                .into()
        },
        period_jitter_us_p50: period_error.p50_us,
        period_jitter_us_p99: period_error.p99_us,
        period_jitter_us_max: period_error.max_us,
        overruns: timing.overruns,
        slipped_ms: timing.slipped.as_secs_f64() * 1e3,
        latency_us_p50: latency.p50_us,
        latency_us_p99: latency.p99_us,
        latency_us_max: latency.max_us,
        latency_us_p999: latency.p999_us,
        bridge_added_us_p50: bridge_added.p50_us,
        bridge_added_us_p99: bridge_added.p99_us,
        bridge_added_us_p999: bridge_added.p999_us,
        bridge_added_us_max: bridge_added.max_us,
        samples_in_us_p50: samples_in.p50_us,
        samples_in_us_p99: samples_in.p99_us,
        samples_in_us_max: samples_in.max_us,
        samples_in_us_p999: samples_in.p999_us,
        compute_us_p99: timing.compute.summary().p99_us,
        late_samples: encoder.late + force.late,
        missing_samples: encoder.missing + force.missing,
        encoder: NodeTiming { counts: encoder },
        force: NodeTiming { counts: force },
        serial_bytes_per_cycle: link_stats.bytes_written as f64 / run_cycles.max(1) as f64,
        serial_budget_bytes_per_cycle: ctx.budget.capacity_bytes_per_s / spec.rate_hz,
        output_queue_depth_max: timing.max_queue_depth,
        drives_refused,
        recorder_dropped,
        can_bus_load_percent: load.percent_of_1_mbit,
        naive_sleep_jitter_us_p99: naive.and_then(|n| n.p99_us),
        naive_sleep_jitter_us_p50: naive.and_then(|n| n.p50_us),
        jitter_ratio_vs_naive: match (period_error.p99_us, naive.and_then(|n| n.p99_us)) {
            (Some(ours), Some(theirs)) if real_time && theirs > 0 => {
                Some(ours as f64 / theirs as f64)
            }
            _ => None,
        },
        expected_delay_samples: ctx.budget.expected_delay_samples,
        effective_delay_samples: match (real_time, latency.p50_us) {
            (true, Some(p50)) => Some((p50 as f64 * 1e-6 + link_transfer_s) / period_s),
            _ => None,
        },
        period_error,
        latency,
        samples_in,
    };
    let experiment_cycles = match &motion {
        CycleMotion::Track {
            experiment_cycles, ..
        } => *experiment_cycles,
        CycleMotion::Surgery(_) | CycleMotion::OpenLoop(_) => ctx.planned_cycles,
    };
    let (surgery, open_loop) = match motion {
        CycleMotion::Track { .. } => (None, None),
        CycleMotion::Surgery(s) => (
            Some(SurgeryRun {
                sequencer: s.step.sequencer,
                events: s.step.events,
                events_dropped: s.step.events_dropped,
                actions: s.step.executed,
                retract_refused: s.step.retract_refused,
            }),
            None,
        ),
        CycleMotion::OpenLoop(drive) => {
            let (guard_reversals, guard_stops) = drive.guard_counts();
            (
                None,
                Some(OpenLoopRun {
                    finished: drive.is_finished(),
                    guard_reversals,
                    guard_stops,
                }),
            )
        }
    };
    let (wave, amplitude_mm, frequency_hz) = match &spec.motion {
        MotionSpec::Track(t) => (Some(t.wave), Some(t.amplitude_mm), Some(t.frequency_hz)),
        MotionSpec::Surgery(_) | MotionSpec::Identify(_) | MotionSpec::OpenLoop(_) => {
            (None, None, None)
        }
    };
    let open_loop_drive = match &spec.motion {
        MotionSpec::OpenLoop(o) => Some(o.drive),
        _ => None,
    };
    let bus = input_info(&ctx, spec);
    RunResult {
        box_info: ctx.box_info,
        bus,
        node_ids: ctx.node_ids,
        link: spec.link,
        budget: ctx.budget,
        rate_hz: spec.rate_hz,
        pace: ctx.pace,
        controller: ctx.controller,
        compensation: ctx.compensation,
        preflight: ctx.preflight,
        realtime: ctx.realtime,
        wave,
        amplitude_mm,
        frequency_hz,
        open_loop_drive,
        start_position_mm: ctx.start_position_mm,
        window_mm: ctx.window_mm,
        planned_cycles: ctx.planned_cycles,
        experiment_cycles,
        cycles: run_cycles,
        wall_time_s: window_s,
        metrics: metrics.finish(),
        timing,
        stop,
        bus_error_detail,
        surgery,
        open_loop,
        kind: spec.motion.kind(),
        shutdown,
        link_stats,
        driver_stats,
        rx_stats,
        bus_stats,
        log_entries_dropped,
        end,
        held_cycles,
        panic: None,
        record_error: None,
    }
}

fn input_info(ctx: &RunContext, spec: &RunSpec) -> crate::can::BusInfo {
    ctx.bus.clone().unwrap_or_else(|| crate::can::BusInfo {
        spec: spec.can.clone(),
        backend: match spec.can {
            crate::can::CanSpec::SocketCan { .. } => "socketcan",
            crate::can::CanSpec::Slcan { .. } => "slcan",
        },
        candump_iface: spec.can.candump_iface().to_owned(),
        adapter_replies: Vec::new(),
        serial_baud: None,
        sensors: None,
    })
}
