//! `pum-bridge paper --out DIR`: per run a tracking plot (reference and measured position), an
//! error plot and a drive plot (the one that shows chatter), SVG and PNG; and the convergence
//! test's errors. Drawn in parallel: rasterising a PNG costs more than simulating its run.

use std::path::{Path, PathBuf};

use crate::report::{PlotFiles, Series, plot_series};

use super::{PaperError, PaperReport, parallel::parallel_map};

/// The convergence plot shows the first this many seconds (the paper's Fig. 6 shows 0.1 s).
const CONVERGENCE_PLOT_S: f64 = 0.1;

/// The tracking plot shows the last this many reference periods: 50 periods of a 10 Hz wave in
/// 1200 pixels show no wave at all. Error and drive plots show the whole run.
const TRACKING_PLOT_PERIODS: f64 = 2.0;

/// One plot to draw: file stem, title, axis labels and the series (owned points).
struct Job {
    stem: PathBuf,
    title: String,
    y_label: &'static str,
    series: Vec<(String, Vec<(f64, f64)>)>,
}

/// Writes every plot under `dir`; returns the files written (SVG and PNG of each).
pub fn write_plots(report: &PaperReport, dir: &Path) -> Result<Vec<PathBuf>, PaperError> {
    let mut jobs = Vec::new();
    let gains = report.options.gains;
    for r in &report.runs {
        let trace = &r.result.trace;
        let stem = r.spec.stem();
        let title = format!(
            "{} {} Hz ±{} mm, {} ({gains} gains, delay {} / compensation {})",
            r.spec.wave,
            r.spec.frequency_hz,
            r.spec.amplitude_mm,
            r.spec.law.paper_label(),
            report.options.delay.samples(),
            report.options.compensation
        );
        let points = |f: fn(&crate::sim::TraceRow) -> f64| -> Vec<(f64, f64)> {
            trace.iter().map(|row| (row.t_s, f(row))).collect()
        };
        let end_s = trace.last().map_or(0.0, |row| row.t_s);
        let from_s = end_s - TRACKING_PLOT_PERIODS / r.spec.frequency_hz;
        let last_periods = |f: fn(&crate::sim::TraceRow) -> f64| -> Vec<(f64, f64)> {
            trace
                .iter()
                .filter(|row| row.t_s >= from_s)
                .map(|row| (row.t_s, f(row)))
                .collect()
        };
        jobs.push(Job {
            stem: dir.join(format!("{stem}_tracking")),
            title: format!("tracking (last {TRACKING_PLOT_PERIODS} periods): {title}"),
            y_label: "position (mm)",
            series: vec![
                (
                    "reference x_d".to_owned(),
                    last_periods(|row| row.reference_mm),
                ),
                ("measured y".to_owned(), last_periods(|row| row.position_mm)),
            ],
        });
        jobs.push(Job {
            stem: dir.join(format!("{stem}_error")),
            title: format!("error: {title}"),
            y_label: "e = y − x_d (µm)",
            series: vec![("e".to_owned(), points(|row| row.error_mm * 1e3))],
        });
        jobs.push(Job {
            stem: dir.join(format!("{stem}_drive")),
            title: format!("drive: {title}"),
            y_label: "u applied (V)",
            series: vec![("u".to_owned(), points(|row| row.u_applied_volts))],
        });
    }
    jobs.push(Job {
        stem: dir.join("convergence_error"),
        title: "convergence (Sec. 4.3): ITSMAIBC on (47), 1 Hz sine, plant at rest at e0"
            .to_owned(),
        y_label: "e (µm)",
        series: report
            .convergence
            .iter()
            .map(|c| {
                let points = c
                    .result
                    .trace
                    .iter()
                    .take_while(|row| row.t_s <= CONVERGENCE_PLOT_S)
                    .map(|row| (row.t_s, row.error_mm * 1e3))
                    .collect();
                (format!("e0 = {} mm", c.e0_mm), points)
            })
            .collect(),
    });
    let written = parallel_map(&jobs, |job| {
        let series: Vec<Series<'_>> = job
            .series
            .iter()
            .map(|(name, points)| Series { name, points })
            .collect();
        plot_series(&job.stem, &job.title, "t (s)", job.y_label, &series)
    });
    let mut files = Vec::with_capacity(2 * written.len());
    for result in written {
        let PlotFiles { svg, png } = result?;
        files.push(svg);
        files.push(png);
    }
    Ok(files)
}
