//! `TransportDelay`: one direction of the teleoperation channel, as an FMI 2.0 CS FMU.

mod channel;
mod packets;
mod trace;

pub use channel::TransportDelay;

fmi_export::fmu!(TransportDelay);
