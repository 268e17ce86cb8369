//! `AdaptiveSmc`: the paper's controller, eq. (15)-(34), for either arm, as an FMI 2.0 CS FMU.

mod smc;

pub use smc::AdaptiveSmc;

fmi_export::fmu!(AdaptiveSmc);
