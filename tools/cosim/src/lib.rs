//! The co-simulation master behind the `cosim` command: SSP systems and single FMUs, stepped
//! exactly, with results streamed to CSV.
#![forbid(unsafe_code)]

pub mod cli;
pub mod csv;
pub mod error;
pub mod grid;
pub mod info;
pub mod interrupt;
pub mod isolate;
pub mod master;
pub mod plan;
pub mod plot;
pub mod progress;
pub mod run;
pub mod setup;
pub mod shortest;
pub mod sink;
pub mod slave;
pub mod ssp;
pub mod stepping;
pub mod teleop;

/// Prints `text` on stdout; a closed stdout (`cosim info X | head -1`) is not an error.
pub fn say(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{text}").and_then(|()| out.flush());
}
