//! The teleoperation application of docs/INTERFACE.md, built on the `cosim` library as any user
//! would build on it: the system's metrics, the paper's figures, the demo's outputs and
//! parameter sweeps (with their CSV, charts and heatmaps).
#![forbid(unsafe_code)]

pub mod demo;
pub mod figures;
pub mod journal;
pub mod measure;
pub mod metrics;
pub mod report;
pub mod sweep;

use cosim::plan::{Plan, Scalar};

/// The component whose `delay` the slave sees the master through.
pub const FORWARD_DELAY: &str = "fwd_delay";

/// The component whose `delay` the master sees the slave through.
pub const BACKWARD_DELAY: &str = "bwd_delay";

/// The delay the slave sees in `plan`: `fwd_delay.delay` as the run starts it.
pub fn forward_delay(plan: &Plan) -> Result<f64, String> {
    if !plan.has_component(FORWARD_DELAY) {
        return Err(format!(
            "the system has no component `{FORWARD_DELAY}`; is this docs/INTERFACE.md's teleoperation system?"
        ));
    }
    match plan.value_of(FORWARD_DELAY, "delay") {
        Some(Scalar::Real(delay)) => Ok(delay),
        _ => Err(format!(
            "`{FORWARD_DELAY}` has no Real `delay` with a start value"
        )),
    }
}
