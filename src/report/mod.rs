//! The presentation of runs: report.json's types ([`run_report`]), report.md ([`markdown`]),
//! the figures and plots shared by the offline simulation (`pum-bridge paper`) and the live
//! runs; [`plot`] draws SVG and PNG line plots with an embedded font. The figures themselves are
//! computed in `crate::metrics`.

pub mod adaptive_figure;
pub mod figure;
pub mod friction_figure;
pub mod identify_plots;
pub mod identify_report;
pub mod markdown;
pub mod overlay_figure;
pub mod plot;
pub mod procedure_check;
pub mod run_plots;
pub mod run_report;
pub mod surgery_figure;
pub mod sweep_figure;

pub use plot::{PlotError, PlotFiles, Series, plot_series};
