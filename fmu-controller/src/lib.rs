//! `AdaptiveSmc`: the paper's controller, eq. (15)-(34), for either arm, as an FMI 2.0 CS FMU.

mod smc;
mod variables {
    include!(concat!(env!("OUT_DIR"), "/variables.rs"));
}

pub use smc::AdaptiveSmc;
pub use variables::{DESCRIPTION, vr};

#[cfg(feature = "export")]
fmi_export::export_fmi2!(AdaptiveSmc);
