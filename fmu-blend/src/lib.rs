//! `Blend`: the weighted sum of the delayed states of N masters, the slave's shared reference
//! in multilateral teleoperation, as an FMI 2.0 CS FMU.

mod blend;

pub use blend::Blend;

fmi_export::fmu!(Blend);
