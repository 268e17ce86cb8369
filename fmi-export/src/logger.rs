//! Logging through the master's callback, filtered by the declared `LogCategories`.

use std::ffi::{CString, c_char, c_int, c_void};

use fmi2_types::fmi3::LogMessage;
use fmi2_types::{Logger as LoggerFn, Status};

/// The categories the layer logs under; every modelDescription.xml declares them.
pub use fmi2_types::LOG_CATEGORIES as CATEGORIES;

#[cfg(test)]
thread_local! {
    /// What this thread's instances logged (status, message): the in-crate tests read it, since
    /// a C-variadic logger cannot be written in stable Rust.
    pub(crate) static LOGGED: std::cell::RefCell<Vec<(Status, String)>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// Category of a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// Errors: always passed on, whatever the debug-logging switches say.
    Error,
    /// Warnings.
    Warning,
    /// A trace of FMI calls.
    Calls,
}

/// The master's logging function: FMI 2.0's (variadic, with the instance name) or FMI 3.0's.
#[derive(Clone, Copy)]
pub(crate) enum Callback {
    /// `fmi2CallbackLogger`.
    Fmi2(LoggerFn),
    /// `fmi3LogMessageCallback`.
    Fmi3(LogMessage),
}

/// The master's logger, copied at instantiation, with the instance name and switches.
pub(crate) struct Logger {
    instance_name: CString,
    callback: Option<Callback>,
    environment: *mut c_void,
    enabled: [bool; CATEGORIES.len()],
}

fn c_text(text: &str) -> CString {
    CString::new(text.replace('\0', "?")).unwrap_or_default()
}

impl Logger {
    pub(crate) fn new(
        instance_name: &str,
        callback: Option<Callback>,
        environment: *mut c_void,
        on: bool,
    ) -> Self {
        Logger {
            instance_name: c_text(instance_name),
            callback,
            environment,
            enabled: [on; CATEGORIES.len()],
        }
    }

    /// Switches categories on or off: all of them when `names` is empty.
    pub(crate) fn set_debug_logging(&mut self, on: bool, names: &[&str]) -> Result<(), String> {
        if names.is_empty() {
            self.enabled = [on; CATEGORIES.len()];
            return Ok(());
        }
        let mut indices = Vec::with_capacity(names.len());
        for name in names {
            match CATEGORIES.iter().position(|c| c == name) {
                Some(i) => indices.push(i),
                None => {
                    return Err(format!(
                        "unknown log category `{name}`; this FMU declares {}",
                        CATEGORIES.join(", ")
                    ));
                }
            }
        }
        for i in indices {
            self.enabled[i] = on;
        }
        Ok(())
    }

    /// Whether messages of `category` reach the master.
    #[inline]
    pub(crate) fn enabled(&self, category: Category) -> bool {
        match category {
            Category::Error => true,
            Category::Warning => self.enabled[1],
            Category::Calls => self.enabled[2],
        }
    }

    /// Passes `message` to the master's logger if its category is switched on; a Discard,
    /// an Error or a Fatal always carries its reason, whatever `loggingOn` says.
    pub(crate) fn log(&self, status: Status, category: Category, message: &str) {
        if status < Status::Discard && !self.enabled(category) {
            return;
        }
        #[cfg(test)]
        LOGGED.with(|logged| logged.borrow_mut().push((status, message.to_string())));
        let Some(callback) = self.callback else { return };
        let name = match category {
            Category::Error => CATEGORIES[0],
            Category::Warning => CATEGORIES[1],
            Category::Calls => CATEGORIES[2],
        };
        let category = c_text(name);
        let message = c_text(message);
        match callback {
            Callback::Fmi2(callback) => {
                let format: &[u8] = b"%s\0";
                // SAFETY: the callback was given by the master at fmi2Instantiate for this purpose;
                // every string is NUL-terminated and outlives the call, and the text goes in as
                // the %s argument, never as the format.
                unsafe {
                    callback(
                        self.environment,
                        self.instance_name.as_ptr(),
                        status as c_int,
                        category.as_ptr(),
                        format.as_ptr() as *const c_char,
                        message.as_ptr(),
                    )
                }
            }
            // SAFETY: given by the master at fmi3Instantiate*; the strings outlive the call.
            Callback::Fmi3(callback) => unsafe {
                callback(
                    self.environment,
                    status as c_int,
                    category.as_ptr(),
                    message.as_ptr(),
                )
            },
        }
    }
}
