//! One instance type for both standards and both interfaces: the master calls FMI 2.0's
//! Co-Simulation functions by name; an FMI 3.0 FMU answers them through
//! [`Instance3`](crate::instance3) (its value references those of the flattened description),
//! an FMI 2.0 Model Exchange FMU through [`InstanceMe`](crate::me), which integrates it.

#![forbid(unsafe_code)]

use crate::error::Result;
use crate::instance::{FmuState, Instance2, Status};
use crate::instance3::Instance3;
use crate::me::InstanceMe;

/// A Co-Simulation instance of an FMI 2.0 or FMI 3.0 FMU; freed on drop.
pub struct Instance(Inner);

// A plain tag, compared once per call (a niche in the variants' fields costs arithmetic).
#[repr(u8)]
enum Inner {
    Fmi2(Instance2),
    Fmi3(Box<Instance3>),
    Me(Box<InstanceMe>),
}

impl From<Instance2> for Instance {
    fn from(instance: Instance2) -> Self {
        Instance(Inner::Fmi2(instance))
    }
}

impl From<InstanceMe> for Instance {
    fn from(instance: InstanceMe) -> Self {
        Instance(Inner::Me(Box::new(instance)))
    }
}

impl From<Instance3> for Instance {
    fn from(instance: Instance3) -> Self {
        Instance(Inner::Fmi3(Box::new(instance)))
    }
}

/// Calls that both standards have.
macro_rules! both {
    ($($(#[$doc:meta])* fn $name:ident(&mut self $(, $arg:ident: $ty:ty)*) -> $ret:ty;)+) => {
        impl Instance {
            $(
                $(#[$doc])*
                #[inline]
                pub fn $name(&mut self $(, $arg: $ty)*) -> $ret {
                    match &mut self.0 {
                        Inner::Fmi2(i) => i.$name($($arg),*),
                        Inner::Fmi3(i) => i.$name($($arg),*),
                        Inner::Me(i) => i.$name($($arg),*),
                    }
                }
            )+
        }
    };
}

/// Calls of FMI 2.0 Co-Simulation only: an error naming the call for an FMI 3.0 FMU or a Model
/// Exchange one.
macro_rules! fmi2_only {
    ($($(#[$doc:meta])* fn $name:ident(&mut self $(, $arg:ident: $ty:ty)*) -> $ret:ty = $c:literal;)+) => {
        impl Instance {
            $(
                $(#[$doc])*
                pub fn $name(&mut self $(, $arg: $ty)*) -> $ret {
                    match &mut self.0 {
                        Inner::Fmi2(i) => i.$name($($arg),*),
                        Inner::Fmi3(i) => Err(i.only_fmi2($c)),
                        Inner::Me(i) => Err(i.only_cs($c)),
                    }
                }
            )+
        }
    };
}

both! {
    /// `fmi2SetDebugLogging`, `fmi3SetDebugLogging`.
    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<Status>;
    /// `fmi2SetupExperiment`; for FMI 3.0, kept for `fmi3EnterInitializationMode`.
    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<Status>;
    /// Enters Initialization Mode.
    fn enter_initialization_mode(&mut self) -> Result<Status>;
    /// Exits Initialization Mode.
    fn exit_initialization_mode(&mut self) -> Result<Status>;
    /// Terminates.
    fn terminate(&mut self) -> Result<Status>;
    /// Resets to the state after instantiation.
    fn reset(&mut self) -> Result<Status>;
    /// Reals (FMI 3.0: Float32, Float64 and the integers wider than 32 bits).
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<Status>;
    /// Sets Reals.
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<Status>;
    /// Integers (and Enumerations).
    fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<Status>;
    /// Sets Integers.
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<Status>;
    /// Booleans.
    fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<Status>;
    /// Sets Booleans.
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<Status>;
    /// Strings (FMI 3.0 Binaries as hexadecimal text), copied before the FMU reuses its buffers.
    fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>>;
    /// Sets Strings.
    fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<Status>;
    /// One communication step.
    fn do_step(&mut self, t: f64, h: f64, no_set_prior_state: bool) -> Result<Status>;
    /// A new saved FMU state.
    fn get_state(&mut self) -> Result<FmuState>;
    /// Restores a state this instance saved.
    fn set_state(&mut self, state: &FmuState) -> Result<Status>;
    /// Frees a state.
    fn free_state(&mut self, state: FmuState) -> Result<Status>;
    /// A state's serialized bytes.
    fn serialize_state(&mut self, state: &FmuState) -> Result<Vec<u8>>;
    /// A new state from serialized bytes.
    fn deserialize_state(&mut self, bytes: &[u8]) -> Result<FmuState>;
    /// `fmi2GetRealStatus` (FMI 3.0: `fmi2LastSuccessfulTime` from the last `fmi3DoStep`).
    fn get_real_status(&mut self, kind: i32) -> Result<f64>;
    /// `fmi2GetBooleanStatus` (FMI 3.0: `fmi2Terminated` from the last `fmi3DoStep`).
    fn get_boolean_status(&mut self, kind: i32) -> Result<bool>;
}

fmi2_only! {
    /// `fmi2CancelStep`.
    fn cancel_step(&mut self) -> Result<Status> = "fmi2CancelStep";
    /// `fmi2SetRealInputDerivatives`.
    fn set_real_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &[f64]) -> Result<Status> = "fmi2SetRealInputDerivatives";
    /// `fmi2GetRealOutputDerivatives`.
    fn get_real_output_derivatives(&mut self, vrs: &[u32], orders: &[i32]) -> Result<Vec<f64>> = "fmi2GetRealOutputDerivatives";
    /// `fmi2GetStatus`.
    fn get_status(&mut self, kind: i32) -> Result<Option<Status>> = "fmi2GetStatus";
    /// `fmi2GetIntegerStatus`.
    fn get_integer_status(&mut self, kind: i32) -> Result<i32> = "fmi2GetIntegerStatus";
    /// `fmi2GetStringStatus`.
    fn get_string_status(&mut self, kind: i32) -> Result<String> = "fmi2GetStringStatus";
}

impl Instance {
    /// The instance name.
    pub fn name(&self) -> &str {
        match &self.0 {
            Inner::Fmi2(i) => i.name(),
            Inner::Fmi3(i) => i.name(),
            Inner::Me(i) => i.name(),
        }
    }

    /// `fmi2GetDirectionalDerivative`.
    pub fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
    ) -> Result<Vec<f64>> {
        match &mut self.0 {
            Inner::Fmi2(i) => i.get_directional_derivative(unknowns, knowns, seed),
            Inner::Fmi3(i) => Err(i.only_fmi2("fmi2GetDirectionalDerivative")),
            Inner::Me(i) => i.get_directional_derivative(unknowns, knowns, seed),
        }
    }

    /// Whether it runs as Model Exchange, integrated here.
    pub fn is_model_exchange(&self) -> bool {
        matches!(self.0, Inner::Me(_))
    }
}
