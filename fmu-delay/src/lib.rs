//! `TransportDelay`: one direction of the teleoperation channel, as an FMI 2.0 CS FMU.

mod channel;
mod variables {
    include!(concat!(env!("OUT_DIR"), "/variables.rs"));
}

pub use channel::TransportDelay;
pub use variables::{DESCRIPTION, vr};

#[cfg(feature = "export")]
fmi_export::export_fmi2!(TransportDelay);
