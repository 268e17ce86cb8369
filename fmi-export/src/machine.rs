//! The FMI 2.0 Co-Simulation calling sequence (standard, section 4.2.4), as one table.
#![forbid(unsafe_code)]

use serde::{Deserialize, Serialize};

/// The state of a Co-Simulation slave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode,
    /// `slaveInitialized` with the last step completed: ready for `fmi2DoStep`.
    StepComplete,
    /// The last `fmi2DoStep` returned `fmi2Discard`.
    StepFailed,
    /// After `fmi2Terminate`.
    Terminated,
    /// A call returned `fmi2Error`; only inspection, reset, state restore and freeing remain.
    Error,
}

impl State {
    /// The standard's name of the state, for log messages.
    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "instantiated",
            State::InitializationMode => "initializationMode",
            State::StepComplete => "stepComplete",
            State::StepFailed => "stepFailed",
            State::Terminated => "terminated",
            State::Error => "error",
        }
    }
}

/// Every `fmi2*` function that acts on an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetValues,
    SetValues,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeserializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
}

const ALL: u8 = 0b11_1111;
const fn bit(s: State) -> u8 {
    1 << s as u8
}
const INSTANTIATED: u8 = bit(State::Instantiated);
const INIT: u8 = bit(State::InitializationMode);
const COMPLETE: u8 = bit(State::StepComplete);
const FAILED: u8 = bit(State::StepFailed);
const TERMINATED: u8 = bit(State::Terminated);
const ERROR: u8 = bit(State::Error);

impl Function {
    /// The states in which the standard allows the call.
    const fn allowed_states(self) -> u8 {
        use Function::*;
        match self {
            SetDebugLogging
            | FreeInstance
            | Reset
            | GetFmuState
            | SetFmuState
            | FreeFmuState
            | SerializedFmuStateSize
            | SerializeFmuState
            | DeserializeFmuState => ALL,
            SetupExperiment | EnterInitializationMode => INSTANTIATED,
            ExitInitializationMode => INIT,
            Terminate => COMPLETE | FAILED,
            GetValues | GetDirectionalDerivative => INIT | COMPLETE | FAILED | TERMINATED | ERROR,
            SetValues => INSTANTIATED | INIT | COMPLETE,
            SetRealInputDerivatives => INSTANTIATED | INIT | COMPLETE,
            GetRealOutputDerivatives => COMPLETE | FAILED | TERMINATED | ERROR,
            DoStep => COMPLETE,
            // No asynchronous stepping: there is never a step in progress to cancel.
            CancelStep => 0,
            GetStatus => COMPLETE | FAILED | TERMINATED,
        }
    }

    /// Whether the call is allowed in `state`.
    pub fn allowed_in(self, state: State) -> bool {
        self.allowed_states() & bit(state) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn do_step_only_after_initialization() {
        assert!(Function::DoStep.allowed_in(State::StepComplete));
        for s in [
            State::Instantiated,
            State::InitializationMode,
            State::Terminated,
            State::Error,
        ] {
            assert!(!Function::DoStep.allowed_in(s), "{s:?}");
        }
    }

    #[test]
    fn get_not_before_initialization_mode() {
        assert!(!Function::GetValues.allowed_in(State::Instantiated));
        assert!(Function::GetValues.allowed_in(State::InitializationMode));
        assert!(Function::Reset.allowed_in(State::Error));
    }
}
