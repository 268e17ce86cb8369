//! The co-simulation master behind the `cosim` command: SSP systems and single FMUs, stepped
//! exactly, with results as CSV.

pub mod csv;
pub mod master;
pub mod metrics;
pub mod plots;
pub mod setup;
pub mod ssp;
pub mod sweep;
