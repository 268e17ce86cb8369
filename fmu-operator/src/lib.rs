//! `OperatorForce`: the operator's hand force on the master, as an FMI 2.0 CS FMU.

mod hand;

pub use hand::{OperatorForce, Profile};

fmi_export::fmu!(OperatorForce);
