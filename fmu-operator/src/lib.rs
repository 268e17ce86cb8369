//! `OperatorForce`: the operator's hand force on the master, as an FMI 2.0 CS FMU.

mod hand;
mod variables {
    include!(concat!(env!("OUT_DIR"), "/variables.rs"));
}

pub use hand::{OperatorForce, Profile};
pub use variables::{DESCRIPTION, vr};

#[cfg(feature = "export")]
fmi_export::export_fmi2!(OperatorForce);
