//! SIGINT and SIGTERM (on Windows Ctrl-C, through the console's control handler) stop a run at
//! the next communication point; a second one ends the process at once (the next run removes
//! what it leaves in the temp folder).

use std::sync::atomic::AtomicUsize;

/// The flag the master watches: 0, or the number of the signal received.
#[cfg(unix)]
pub fn flag() -> &'static AtomicUsize {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use signal_hook::flag;
    use std::sync::atomic::AtomicBool;
    use std::sync::{Arc, OnceLock};

    static FLAG: OnceLock<Arc<AtomicUsize>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let received = Arc::new(AtomicUsize::new(0));
        let again = Arc::new(AtomicBool::new(false));
        for signal in [SIGINT, SIGTERM] {
            // Registration fails only for forbidden signals, which these are not; without it a
            // signal keeps its default action, which still stops the run.
            let _ = flag::register_conditional_shutdown(signal, 128 + signal, again.clone());
            let _ = flag::register(signal, again.clone());
            let _ = flag::register_usize(signal, received.clone(), signal as usize);
        }
        received
    })
}

/// The flag the master watches: 0, or 2 (SIGINT's number) once Ctrl-C was pressed.
#[cfg(windows)]
pub fn flag() -> &'static AtomicUsize {
    use std::sync::Once;
    use std::sync::atomic::Ordering;
    const SIGINT: usize = 2;
    static RECEIVED: AtomicUsize = AtomicUsize::new(0);
    static HANDLED: Once = Once::new();
    HANDLED.call_once(|| {
        // The console's control handler, not the C runtime's `signal` (through which
        // signal-hook's handler crashed the process under Wine at Ctrl-C). Without it Ctrl-C
        // keeps its default action, which still stops the run.
        let _ = ctrlc::set_handler(|| {
            if RECEIVED.swap(SIGINT, Ordering::SeqCst) != 0 {
                std::process::exit(exit_code(SIGINT).into());
            }
        });
    });
    &RECEIVED
}

/// The exit code for a run stopped by `signal`: 128 + its number (130 for SIGINT).
pub fn exit_code(signal: usize) -> u8 {
    (128 + signal.min(127)) as u8
}
