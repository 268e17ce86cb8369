//! `TwoLinkArm`: one arm of the teleoperator, eq. (1)-(3), as an FMI 2.0 Co-Simulation FMU.

mod arm;
mod variables {
    include!(concat!(env!("OUT_DIR"), "/variables.rs"));
}

pub use arm::TwoLinkArm;
pub use variables::{DESCRIPTION, vr};

#[cfg(feature = "export")]
fmi_export::export_fmi2!(TwoLinkArm);
