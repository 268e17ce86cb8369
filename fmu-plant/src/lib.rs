//! `TwoLinkArm`: one arm of the teleoperator, eq. (1)-(3), as an FMI 2.0 Co-Simulation FMU.

mod arm;

pub use arm::TwoLinkArm;

fmi_export::fmu!(TwoLinkArm);
