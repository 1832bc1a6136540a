//! Why the demo could not go on (an experiment that ran and failed is no error: its outcome
//! says so, and the demo goes on to the next).

use std::path::PathBuf;

use crate::can::CanError;
use crate::job::JobError;
use crate::sim::SimError;
use crate::surgery::ProcedureError;

/// What stopped the demo before its end.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// An experiment's mock could not be started.
    #[error("the mock did not start: {0}")]
    Mock(#[from] pum_device_mock::MockError),
    /// The mock's CAN spec is not one the bridge reads.
    #[error("the mock's CAN side: {0}")]
    Can(#[from] CanError),
    /// The output guard needs this binary's path.
    #[error("cannot find this binary to start the output guard from: {0}")]
    Guard(std::io::Error),
    /// An experiment's run could not be made or recorded.
    #[error(transparent)]
    Job(#[from] JobError),
    /// The in-process simulation beside an experiment was refused.
    #[error("the simulation beside the experiment: {0}")]
    Simulation(#[from] SimError),
    /// The built-in ventilation-tube procedure did not load.
    #[error("the ventilation-tube procedure: {0}")]
    Procedure(#[from] ProcedureError),
    /// The demo's own report could not be written.
    #[error("writing {}: {source}", path.display())]
    Write {
        /// report.json or report.md of the demo's folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
}
