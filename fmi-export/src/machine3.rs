//! The FMI 3.0 Co-Simulation calling sequence (standard, sections 2.3 and 4.2), as one table over
//! the states of FMI 2.0's machine, which FMI 3.0's Co-Simulation states match one to one, and
//! Event Mode (entered only by an instance made with `eventModeUsed`).
#![forbid(unsafe_code)]

use crate::machine::states::{ALL, COMPLETE, ERROR, EVENT, FAILED, INIT, INSTANTIATED, TERMINATED, bit};
use crate::machine::{Call, State};

const READABLE: u8 = INIT | COMPLETE | FAILED | TERMINATED | ERROR | EVENT;
const SETTABLE: u8 = INSTANTIATED | INIT | COMPLETE | EVENT;

macro_rules! functions {
    ($($variant:ident => $name:literal, $states:expr;)+) => {
        /// Every `fmi3*` function that acts on an instance: its name and allowed states.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum Function3 {
            $(#[doc = concat!("`", $name, "`.")] $variant,)+
        }

        impl Function3 {
            /// The C name, which every message of the call starts with.
            pub const fn name(self) -> &'static str {
                match self { $(Function3::$variant => $name,)+ }
            }

            #[inline]
            const fn allowed_states(self) -> u8 {
                match self { $(Function3::$variant => $states,)+ }
            }
        }
    };
}

functions! {
    SetDebugLogging => "fmi3SetDebugLogging", ALL;
    FreeInstance => "fmi3FreeInstance", ALL;
    EnterInitializationMode => "fmi3EnterInitializationMode", INSTANTIATED;
    ExitInitializationMode => "fmi3ExitInitializationMode", INIT;
    Terminate => "fmi3Terminate", COMPLETE | FAILED | EVENT;
    Reset => "fmi3Reset", ALL;
    GetFloat32 => "fmi3GetFloat32", READABLE;
    GetFloat64 => "fmi3GetFloat64", READABLE;
    GetInt8 => "fmi3GetInt8", READABLE;
    GetUInt8 => "fmi3GetUInt8", READABLE;
    GetInt16 => "fmi3GetInt16", READABLE;
    GetUInt16 => "fmi3GetUInt16", READABLE;
    GetInt32 => "fmi3GetInt32", READABLE;
    GetUInt32 => "fmi3GetUInt32", READABLE;
    GetInt64 => "fmi3GetInt64", READABLE;
    GetUInt64 => "fmi3GetUInt64", READABLE;
    GetBoolean => "fmi3GetBoolean", READABLE;
    GetString => "fmi3GetString", READABLE;
    GetBinary => "fmi3GetBinary", READABLE;
    SetFloat32 => "fmi3SetFloat32", SETTABLE;
    SetFloat64 => "fmi3SetFloat64", SETTABLE;
    SetInt8 => "fmi3SetInt8", SETTABLE;
    SetUInt8 => "fmi3SetUInt8", SETTABLE;
    SetInt16 => "fmi3SetInt16", SETTABLE;
    SetUInt16 => "fmi3SetUInt16", SETTABLE;
    SetInt32 => "fmi3SetInt32", SETTABLE;
    SetUInt32 => "fmi3SetUInt32", SETTABLE;
    SetInt64 => "fmi3SetInt64", SETTABLE;
    SetUInt64 => "fmi3SetUInt64", SETTABLE;
    SetBoolean => "fmi3SetBoolean", SETTABLE;
    SetString => "fmi3SetString", SETTABLE;
    SetBinary => "fmi3SetBinary", SETTABLE;
    GetNumberOfVariableDependencies => "fmi3GetNumberOfVariableDependencies", READABLE;
    GetVariableDependencies => "fmi3GetVariableDependencies", READABLE;
    GetFmuState => "fmi3GetFMUState", ALL;
    SetFmuState => "fmi3SetFMUState", ALL;
    FreeFmuState => "fmi3FreeFMUState", ALL;
    SerializedFmuStateSize => "fmi3SerializedFMUStateSize", ALL;
    SerializeFmuState => "fmi3SerializeFMUState", ALL;
    DeserializeFmuState => "fmi3DeserializeFMUState", ALL;
    GetDirectionalDerivative => "fmi3GetDirectionalDerivative", READABLE;
    GetAdjointDerivative => "fmi3GetAdjointDerivative", READABLE;
    GetOutputDerivatives => "fmi3GetOutputDerivatives", COMPLETE | FAILED | TERMINATED | ERROR;
    DoStep => "fmi3DoStep", COMPLETE;
    EnterEventMode => "fmi3EnterEventMode", COMPLETE;
    EnterStepMode => "fmi3EnterStepMode", EVENT;
    UpdateDiscreteStates => "fmi3UpdateDiscreteStates", EVENT;
    // What these FMUs do not have: allowed in every state, so that the call is refused with
    // its reason (no clocks, no structural parameters, no Model Exchange).
    EvaluateDiscreteStates => "fmi3EvaluateDiscreteStates", ALL;
    EnterConfigurationMode => "fmi3EnterConfigurationMode", ALL;
    ExitConfigurationMode => "fmi3ExitConfigurationMode", ALL;
    GetClock => "fmi3GetClock", ALL;
    SetClock => "fmi3SetClock", ALL;
    GetIntervalDecimal => "fmi3GetIntervalDecimal", ALL;
    GetIntervalFraction => "fmi3GetIntervalFraction", ALL;
    GetShiftDecimal => "fmi3GetShiftDecimal", ALL;
    GetShiftFraction => "fmi3GetShiftFraction", ALL;
    SetIntervalDecimal => "fmi3SetIntervalDecimal", ALL;
    SetIntervalFraction => "fmi3SetIntervalFraction", ALL;
    SetShiftDecimal => "fmi3SetShiftDecimal", ALL;
    SetShiftFraction => "fmi3SetShiftFraction", ALL;
    EnterContinuousTimeMode => "fmi3EnterContinuousTimeMode", ALL;
    CompletedIntegratorStep => "fmi3CompletedIntegratorStep", ALL;
    SetTime => "fmi3SetTime", ALL;
    SetContinuousStates => "fmi3SetContinuousStates", ALL;
    GetContinuousStateDerivatives => "fmi3GetContinuousStateDerivatives", ALL;
    GetEventIndicators => "fmi3GetEventIndicators", ALL;
    GetContinuousStates => "fmi3GetContinuousStates", ALL;
    GetNominalsOfContinuousStates => "fmi3GetNominalsOfContinuousStates", ALL;
    GetNumberOfEventIndicators => "fmi3GetNumberOfEventIndicators", ALL;
    GetNumberOfContinuousStates => "fmi3GetNumberOfContinuousStates", ALL;
    ActivateModelPartition => "fmi3ActivateModelPartition", ALL;
}

impl Call for Function3 {
    const RULE: &'static str = "FMI 3.0 section 4.2";

    fn name(self) -> &'static str {
        Function3::name(self)
    }

    // Every call tests it: inlined into the models' crates, which `call` is compiled in.
    #[inline]
    fn allowed_in(self, state: State) -> bool {
        self.allowed_states() & bit(state) != 0
    }

    fn state_name(state: State) -> &'static str {
        match state {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "Initialization Mode",
            State::StepComplete | State::StepFailed => "Step Mode",
            State::Terminated => "Terminated",
            State::Error => "error",
            State::EventMode => "Event Mode",
            // FMI 2.0 Model Exchange only: an FMI 3.0 instance is never there.
            State::ContinuousTimeMode => "Continuous-Time Mode",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_only_in_step_mode_and_values_not_before_initialization() {
        assert!(Function3::DoStep.allowed_in(State::StepComplete));
        assert!(!Function3::DoStep.allowed_in(State::InitializationMode));
        assert!(!Function3::GetFloat64.allowed_in(State::Instantiated));
        assert!(Function3::SetFloat64.allowed_in(State::Instantiated));
        assert!(!Function3::EnterInitializationMode.allowed_in(State::StepComplete));
        assert!(Function3::SetFloat64.allowed_in(State::EventMode));
        assert!(!Function3::DoStep.allowed_in(State::EventMode));
        assert!(Function3::EnterStepMode.allowed_in(State::EventMode));
    }
}
