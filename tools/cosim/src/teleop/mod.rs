//! What knows docs/INTERFACE.md's teleoperation system, built on the generic master: its
//! metrics, the paper's figures, the demo and delay sweeps.

pub mod demo;
pub mod figures;
pub mod metrics;
pub mod sweep;

use crate::setup::Prepared;
use crate::ssp::{Parameter, Value};

/// The component whose `delay` the slave sees the master through.
pub const FORWARD_DELAY: &str = "fwd_delay";

/// The delay the slave sees: the last `fwd_delay.delay` set (`extra` last), else the FMU's
/// start value.
pub fn forward_delay(prepared: &Prepared, extra: &[Parameter]) -> Result<f64, String> {
    let set = prepared
        .all_parameters()
        .into_iter()
        .chain(extra.iter().cloned())
        .rev()
        .find(|p| p.component == FORWARD_DELAY && p.variable == "delay")
        .and_then(|p| match p.value {
            Value::Real(x) => Some(x),
            Value::Integer(i) => Some(f64::from(i)),
            Value::Text(t) => t.trim().parse().ok(),
            _ => None,
        });
    if let Some(delay) = set {
        return Ok(delay);
    }
    let index = prepared
        .system
        .components
        .iter()
        .position(|c| c.name == FORWARD_DELAY)
        .ok_or_else(|| {
            format!("the system has no component `{FORWARD_DELAY}`; is this docs/INTERFACE.md's teleoperation system?")
        })?;
    prepared.fmus[index]
        .description()
        .variable("delay")
        .and_then(|v| v.start.as_deref())
        .and_then(|s| s.trim().parse().ok())
        .ok_or_else(|| format!("`{FORWARD_DELAY}` has no `delay` with a start value"))
}
