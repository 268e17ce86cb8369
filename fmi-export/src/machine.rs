//! The FMI 2.0 calling sequences, Co-Simulation (standard, section 4.2.4) and Model Exchange
//! (section 3.2.3), as one table: an instance is in the states of its interface only.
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
    /// Event Mode: FMI 3.0 (an instance made with `eventModeUsed`: inputs set there give the
    /// input-dependent outputs at that instant), or FMI 2.0 Model Exchange.
    EventMode,
    /// FMI 2.0 Model Exchange, Continuous-Time Mode: the master's solver sets time and states.
    ContinuousTimeMode,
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
            State::EventMode => "eventMode",
            State::ContinuousTimeMode => "continuousTimeMode",
        }
    }
}

/// Every `fmi2*` function that acts on an instance: the one token that selects a call's
/// allowed states and names it in every message the call logs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    /// `fmi2SetDebugLogging`.
    SetDebugLogging,
    /// `fmi2FreeInstance`.
    FreeInstance,
    /// `fmi2SetupExperiment`.
    SetupExperiment,
    /// `fmi2EnterInitializationMode`.
    EnterInitializationMode,
    /// `fmi2ExitInitializationMode`.
    ExitInitializationMode,
    /// `fmi2Terminate`.
    Terminate,
    /// `fmi2Reset`.
    Reset,
    /// `fmi2GetReal`.
    GetReal,
    /// `fmi2GetInteger`.
    GetInteger,
    /// `fmi2GetBoolean`.
    GetBoolean,
    /// `fmi2GetString`.
    GetString,
    /// `fmi2SetReal`.
    SetReal,
    /// `fmi2SetInteger`.
    SetInteger,
    /// `fmi2SetBoolean`.
    SetBoolean,
    /// `fmi2SetString`.
    SetString,
    /// `fmi2GetFMUstate`.
    GetFmuState,
    /// `fmi2SetFMUstate`.
    SetFmuState,
    /// `fmi2FreeFMUstate`.
    FreeFmuState,
    /// `fmi2SerializedFMUstateSize`.
    SerializedFmuStateSize,
    /// `fmi2SerializeFMUstate`.
    SerializeFmuState,
    /// `fmi2DeSerializeFMUstate`.
    DeserializeFmuState,
    /// `fmi2GetDirectionalDerivative`.
    GetDirectionalDerivative,
    /// `fmi2SetRealInputDerivatives`.
    SetRealInputDerivatives,
    /// `fmi2GetRealOutputDerivatives`.
    GetRealOutputDerivatives,
    /// `fmi2DoStep`.
    DoStep,
    /// `fmi2CancelStep`.
    CancelStep,
    /// `fmi2GetStatus`.
    GetStatus,
    /// `fmi2GetRealStatus`.
    GetRealStatus,
    /// `fmi2GetIntegerStatus`.
    GetIntegerStatus,
    /// `fmi2GetBooleanStatus`.
    GetBooleanStatus,
    /// `fmi2GetStringStatus`.
    GetStringStatus,
    /// `fmi2EnterEventMode`.
    EnterEventMode,
    /// `fmi2NewDiscreteStates`.
    NewDiscreteStates,
    /// `fmi2EnterContinuousTimeMode`.
    EnterContinuousTimeMode,
    /// `fmi2CompletedIntegratorStep`.
    CompletedIntegratorStep,
    /// `fmi2SetTime`.
    SetTime,
    /// `fmi2SetContinuousStates`.
    SetContinuousStates,
    /// `fmi2GetDerivatives`.
    GetDerivatives,
    /// `fmi2GetEventIndicators`.
    GetEventIndicators,
    /// `fmi2GetContinuousStates`.
    GetContinuousStates,
    /// `fmi2GetNominalsOfContinuousStates`.
    GetNominalsOfContinuousStates,
}

/// Sets of states as bit masks, for the calling-sequence tables of both standards.
pub(crate) mod states {
    use super::State;

    /// Every state.
    pub(crate) const ALL: u8 = 0b1111_1111;
    /// The bit of one state.
    pub(crate) const fn bit(s: State) -> u8 {
        1 << s as u8
    }
    pub(crate) const INSTANTIATED: u8 = bit(State::Instantiated);
    pub(crate) const INIT: u8 = bit(State::InitializationMode);
    pub(crate) const COMPLETE: u8 = bit(State::StepComplete);
    pub(crate) const FAILED: u8 = bit(State::StepFailed);
    pub(crate) const TERMINATED: u8 = bit(State::Terminated);
    pub(crate) const ERROR: u8 = bit(State::Error);
    pub(crate) const EVENT: u8 = bit(State::EventMode);
    pub(crate) const CONTINUOUS: u8 = bit(State::ContinuousTimeMode);
}
use states::{ALL, COMPLETE, CONTINUOUS, ERROR, EVENT, FAILED, INIT, INSTANTIATED, TERMINATED, bit};

/// A call token of either version: its C name, the states the standard allows it in, and
/// the rule a refusal cites; `call` in `abi` takes any of them.
pub trait Call: Copy {
    /// The standard's section on the calling sequence.
    const RULE: &'static str;
    /// The C name, which every message of the call starts with.
    fn name(self) -> &'static str;
    /// Whether the call is allowed in `state`.
    fn allowed_in(self, state: State) -> bool;
    /// The standard's name of `state`.
    fn state_name(state: State) -> &'static str;
}

impl Call for Function {
    const RULE: &'static str = "FMI 2.0 section 4.2.4";

    fn name(self) -> &'static str {
        Function::name(self)
    }

    // Every call tests it: inlined into the models' crates, which `call` is compiled in.
    #[inline]
    fn allowed_in(self, state: State) -> bool {
        Function::allowed_in(self, state)
    }

    fn state_name(state: State) -> &'static str {
        state.name()
    }
}

impl Function {
    /// The C name, which every message of the call starts with.
    pub const fn name(self) -> &'static str {
        use Function::*;
        match self {
            SetDebugLogging => "fmi2SetDebugLogging",
            FreeInstance => "fmi2FreeInstance",
            SetupExperiment => "fmi2SetupExperiment",
            EnterInitializationMode => "fmi2EnterInitializationMode",
            ExitInitializationMode => "fmi2ExitInitializationMode",
            Terminate => "fmi2Terminate",
            Reset => "fmi2Reset",
            GetReal => "fmi2GetReal",
            GetInteger => "fmi2GetInteger",
            GetBoolean => "fmi2GetBoolean",
            GetString => "fmi2GetString",
            SetReal => "fmi2SetReal",
            SetInteger => "fmi2SetInteger",
            SetBoolean => "fmi2SetBoolean",
            SetString => "fmi2SetString",
            GetFmuState => "fmi2GetFMUstate",
            SetFmuState => "fmi2SetFMUstate",
            FreeFmuState => "fmi2FreeFMUstate",
            SerializedFmuStateSize => "fmi2SerializedFMUstateSize",
            SerializeFmuState => "fmi2SerializeFMUstate",
            DeserializeFmuState => "fmi2DeSerializeFMUstate",
            GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            DoStep => "fmi2DoStep",
            CancelStep => "fmi2CancelStep",
            GetStatus => "fmi2GetStatus",
            GetRealStatus => "fmi2GetRealStatus",
            GetIntegerStatus => "fmi2GetIntegerStatus",
            GetBooleanStatus => "fmi2GetBooleanStatus",
            GetStringStatus => "fmi2GetStringStatus",
            EnterEventMode => "fmi2EnterEventMode",
            NewDiscreteStates => "fmi2NewDiscreteStates",
            EnterContinuousTimeMode => "fmi2EnterContinuousTimeMode",
            CompletedIntegratorStep => "fmi2CompletedIntegratorStep",
            SetTime => "fmi2SetTime",
            SetContinuousStates => "fmi2SetContinuousStates",
            GetDerivatives => "fmi2GetDerivatives",
            GetEventIndicators => "fmi2GetEventIndicators",
            GetContinuousStates => "fmi2GetContinuousStates",
            GetNominalsOfContinuousStates => "fmi2GetNominalsOfContinuousStates",
        }
    }

    /// The states in which the standard allows the call. A Co-Simulation instance is never in
    /// Event or Continuous-Time Mode, a Model Exchange one never in stepComplete or stepFailed,
    /// so one table serves both interfaces.
    #[inline]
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
            Terminate => COMPLETE | FAILED | EVENT | CONTINUOUS,
            GetReal | GetInteger | GetBoolean | GetString | GetDirectionalDerivative => {
                INIT | COMPLETE | FAILED | TERMINATED | ERROR | EVENT | CONTINUOUS
            }
            SetReal | SetInteger | SetBoolean | SetString => {
                INSTANTIATED | INIT | COMPLETE | EVENT | CONTINUOUS
            }
            SetRealInputDerivatives => INSTANTIATED | INIT | COMPLETE,
            GetRealOutputDerivatives => COMPLETE | FAILED | TERMINATED | ERROR,
            DoStep => COMPLETE,
            // No asynchronous stepping: there is never a step in progress to cancel.
            CancelStep => 0,
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                COMPLETE | FAILED | TERMINATED
            }
            EnterEventMode => EVENT | CONTINUOUS,
            NewDiscreteStates | EnterContinuousTimeMode => EVENT,
            CompletedIntegratorStep | SetContinuousStates => CONTINUOUS,
            SetTime => EVENT | CONTINUOUS,
            GetDerivatives | GetEventIndicators | GetContinuousStates | GetNominalsOfContinuousStates => {
                INIT | EVENT | CONTINUOUS | TERMINATED | ERROR
            }
        }
    }

    /// Whether the call is allowed in `state`.
    #[inline]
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
        assert!(!Function::GetReal.allowed_in(State::Instantiated));
        assert!(Function::GetReal.allowed_in(State::InitializationMode));
        assert!(Function::Reset.allowed_in(State::Error));
    }
}
