//! The two ways the master steps a system, as one small enum: every decision that differs
//! between them is a method here, so the master's loop is written once.

use crate::error::Result;
use crate::plan::{Input, Plan};

/// How a communication step passes values between components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stepping {
    /// The sampled-data loop exactly: within a step, a consumer of an input-dependent output
    /// reads it after its producer stepped; every other connection carries the value from the
    /// end of the previous step. Rows at `t_k` hold the values at `t_k`, up to the stop time.
    Ordered,
    /// FMPy's `simulate_ssp`: every component steps on the previous step's outputs, in SSD
    /// order, connectors start at 0, time is a running sum, and the row labelled with a step's
    /// start holds the values after it.
    Jacobi,
}

impl Stepping {
    /// The order in which the components step.
    pub fn order(self, plan: &Plan) -> Result<Vec<usize>> {
        match self {
            Stepping::Ordered => plan.step_order(),
            Stepping::Jacobi => Ok((0..plan.components.len()).collect()),
        }
    }

    /// Whether `input` reads its source's value of this step (its producer has stepped
    /// before it), not the previous step's.
    pub fn reads_current(self, input: &Input) -> bool {
        self == Stepping::Ordered && input.fresh
    }

    /// Whether declared but unconnected input connectors are set to zero at every step.
    pub fn zeroes_open_inputs(self) -> bool {
        self == Stepping::Jacobi
    }

    /// Whether initial outputs pass along the connections in Initialization Mode.
    pub fn passes_initial_values(self) -> bool {
        self == Stepping::Ordered
    }

    /// Whether the FMUs are told the stop time (FMPy tells them none).
    pub fn tells_stop_time(self) -> bool {
        self == Stepping::Ordered
    }
}
