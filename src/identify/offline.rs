//! The identification experiment run offline on one of the mock's plants, the way `identify`
//! runs it on the real stack: each cycle the encoder is sampled, the [`OpenLoopDrive`] gives the
//! drive, the drive is quantised to one SMO count and takes effect `delay` samples later
//! (through the mock's own `DrivenStage`, as `sim::simulate` does). In lockstep the full stack
//! gives the same recording, count for count.

use pum_device_mock::plant::{Plant, PlantProfile};
use pum_device_mock::stage::DrivenStage;
use pum_protocols::can::units::counts_to_mm;
use pum_protocols::gcs::drive::{SMO_FULL_SCALE, quantize_volts};

use super::{IdentifyError, IdentifyPlan, OpenLoopDrive, Phase, Recording};

/// Runs `plan` on `profile`, the drive acting `delay_samples` after each sample, the stage at
/// rest at `start_mm` (stage coordinates, as the mock reports them: its start 9.0 mm).
pub fn run_offline(
    profile: &PlantProfile,
    plan: &IdentifyPlan,
    delay_samples: f64,
    start_mm: f64,
) -> Result<Recording, IdentifyError> {
    run_offline_slipping(profile, plan, delay_samples, start_mm, &[]).map(|(r, _)| r)
}

/// [`run_offline`] on a host that holds the cycle: before sampling cycle k of each `(k, s)` of
/// `slips` the loop is s seconds late and slips its deadlines by that (as the live cycle does,
/// runtime/deadline.rs), the stage driven meanwhile by the last drive. Also gives the real
/// instant of every sample (s), as the trace's SYNC stamps give them.
pub fn run_offline_slipping(
    profile: &PlantProfile,
    plan: &IdentifyPlan,
    delay_samples: f64,
    start_mm: f64,
    slips: &[(u64, f64)],
) -> Result<(Recording, Vec<f64>), IdentifyError> {
    if !(delay_samples.is_finite() && (0.0..=8.0).contains(&delay_samples)) {
        return Err(IdentifyError::BadPlan {
            name: "delay_samples",
            value: delay_samples,
        });
    }
    let mut drive = OpenLoopDrive::new(plan, start_mm)?;
    let resolution_mm = profile.encoder.resolution_um * 1e-3;
    let zero_counts = (start_mm / resolution_mm).round() as i32;
    let mut stage = DrivenStage::new(Plant::new(profile.clone()));
    let ts = plan.sample_period_s;
    let max = plan.max_cycles();
    let mut recording = Recording::with_capacity(ts, max as usize);
    let mut instants = Vec::with_capacity(max as usize);
    let mut late_s = 0.0;
    for k in 0..max {
        late_s += slips
            .iter()
            .filter(|(at, _)| *at == k)
            .map(|(_, s)| s)
            .sum::<f64>();
        let t = k as f64 * ts + late_s;
        stage.advance_to(t);
        let y = counts_to_mm(stage.plant().encoder_counts() + zero_counts);
        let d = drive.drive(y);
        if d.phase == Phase::Done {
            break;
        }
        let u = quantize_volts(d.volts, SMO_FULL_SCALE);
        stage
            .schedule(t + delay_samples * ts, u)
            .map_err(|_| IdentifyError::BadPlan {
                name: "delay_samples",
                value: delay_samples,
            })?;
        recording.push(d.phase, u, y);
        instants.push(t);
    }
    Ok((recording, instants))
}
