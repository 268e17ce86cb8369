//! The FMU's shared library: loaded with every symbol resolved up front (FMI 2.0's common
//! functions and those of the interface it is run through, or the FMI 3.0 Co-Simulation functions this importer calls), libpython made
//! global first when the FMU needs it (pythonfmu).

use std::ffi::{OsStr, c_char, c_int, c_void};
use std::path::Path;
use std::sync::OnceLock;

#[cfg(unix)]
pub(crate) use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_LOCAL, RTLD_NOW};
#[cfg(windows)]
pub(crate) use libloading::os::windows::Library;

use crate::error::{Error, ErrorKind, Result};

pub(crate) use fmi2_types::{CallbackFunctions, Component};

type Vrs = *const u32;

/// A table of functions that can be looked up in a library, all or none.
pub(crate) trait Resolve: Sized {
    /// The standard whose functions it holds, for messages.
    const STANDARD: &'static str;
    /// Every function, or the names of those missing.
    fn resolve(library: &Library) -> std::result::Result<Self, Vec<&'static str>>;
}

macro_rules! api {
    ($api:ident, $symbols:ident, $standard:literal, $($field:ident: $symbol:literal => $ty:ty,)+) => {
        #[doc = concat!("The ", $standard, " functions of one library.")]
        pub(crate) struct $api { $(pub $field: $ty,)+ }

        /// The C name of each function, by its field: `symbol::get_real` is `"fmi2GetReal"`.
        #[allow(non_upper_case_globals, dead_code)]
        pub(crate) mod $symbols { $(pub const $field: &str = $symbol;)+ }

        impl Resolve for $api {
            const STANDARD: &'static str = $standard;
            fn resolve(library: &Library) -> std::result::Result<$api, Vec<&'static str>> {
                let mut missing = Vec::new();
                $(
                    // SAFETY: the symbol is declared with the C signature its standard gives that name.
                    let $field = unsafe { library.get::<$ty>(concat!($symbol, "\0").as_bytes()) }
                        .map(|s| *s)
                        .map_err(|_| missing.push($symbol))
                        .ok();
                )+
                match ($($field,)+) {
                    ($(Some($field),)+) => Ok($api { $($field,)+ }),
                    _ => Err(missing),
                }
            }
        }
    };
}

pub(crate) use api;

api! { Common, symbol, "FMI 2.0",
    get_types_platform: "fmi2GetTypesPlatform" => unsafe extern "C" fn() -> *const c_char,
    get_version: "fmi2GetVersion" => unsafe extern "C" fn() -> *const c_char,
    set_debug_logging: "fmi2SetDebugLogging" => unsafe extern "C" fn(Component, c_int, usize, *const *const c_char) -> c_int,
    instantiate: "fmi2Instantiate" => unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, c_int, c_int) -> Component,
    free_instance: "fmi2FreeInstance" => unsafe extern "C" fn(Component),
    setup_experiment: "fmi2SetupExperiment" => unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> c_int,
    enter_initialization_mode: "fmi2EnterInitializationMode" => unsafe extern "C" fn(Component) -> c_int,
    exit_initialization_mode: "fmi2ExitInitializationMode" => unsafe extern "C" fn(Component) -> c_int,
    terminate: "fmi2Terminate" => unsafe extern "C" fn(Component) -> c_int,
    reset: "fmi2Reset" => unsafe extern "C" fn(Component) -> c_int,
    get_real: "fmi2GetReal" => unsafe extern "C" fn(Component, Vrs, usize, *mut f64) -> c_int,
    get_integer: "fmi2GetInteger" => unsafe extern "C" fn(Component, Vrs, usize, *mut c_int) -> c_int,
    get_boolean: "fmi2GetBoolean" => unsafe extern "C" fn(Component, Vrs, usize, *mut c_int) -> c_int,
    get_string: "fmi2GetString" => unsafe extern "C" fn(Component, Vrs, usize, *mut *const c_char) -> c_int,
    set_real: "fmi2SetReal" => unsafe extern "C" fn(Component, Vrs, usize, *const f64) -> c_int,
    set_integer: "fmi2SetInteger" => unsafe extern "C" fn(Component, Vrs, usize, *const c_int) -> c_int,
    set_boolean: "fmi2SetBoolean" => unsafe extern "C" fn(Component, Vrs, usize, *const c_int) -> c_int,
    set_string: "fmi2SetString" => unsafe extern "C" fn(Component, Vrs, usize, *const *const c_char) -> c_int,
    get_fmu_state: "fmi2GetFMUstate" => unsafe extern "C" fn(Component, *mut *mut c_void) -> c_int,
    set_fmu_state: "fmi2SetFMUstate" => unsafe extern "C" fn(Component, *mut c_void) -> c_int,
    free_fmu_state: "fmi2FreeFMUstate" => unsafe extern "C" fn(Component, *mut *mut c_void) -> c_int,
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize" => unsafe extern "C" fn(Component, *mut c_void, *mut usize) -> c_int,
    serialize_fmu_state: "fmi2SerializeFMUstate" => unsafe extern "C" fn(Component, *mut c_void, *mut u8, usize) -> c_int,
    deserialize_fmu_state: "fmi2DeSerializeFMUstate" => unsafe extern "C" fn(Component, *const u8, usize, *mut *mut c_void) -> c_int,
    get_directional_derivative: "fmi2GetDirectionalDerivative" => unsafe extern "C" fn(Component, Vrs, usize, Vrs, usize, *const f64, *mut f64) -> c_int,
}

api! { CoSimulation, cs, "FMI 2.0 Co-Simulation",
    set_real_input_derivatives: "fmi2SetRealInputDerivatives" => unsafe extern "C" fn(Component, Vrs, usize, *const c_int, *const f64) -> c_int,
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives" => unsafe extern "C" fn(Component, Vrs, usize, *const c_int, *mut f64) -> c_int,
    do_step: "fmi2DoStep" => unsafe extern "C" fn(Component, f64, f64, c_int) -> c_int,
    cancel_step: "fmi2CancelStep" => unsafe extern "C" fn(Component) -> c_int,
    get_status: "fmi2GetStatus" => unsafe extern "C" fn(Component, c_int, *mut c_int) -> c_int,
    get_real_status: "fmi2GetRealStatus" => unsafe extern "C" fn(Component, c_int, *mut f64) -> c_int,
    get_integer_status: "fmi2GetIntegerStatus" => unsafe extern "C" fn(Component, c_int, *mut c_int) -> c_int,
    get_boolean_status: "fmi2GetBooleanStatus" => unsafe extern "C" fn(Component, c_int, *mut c_int) -> c_int,
    get_string_status: "fmi2GetStringStatus" => unsafe extern "C" fn(Component, c_int, *mut *const c_char) -> c_int,
}

type Ei = *mut fmi2_types::EventInfo;

api! { ModelExchange, me, "FMI 2.0 Model Exchange",
    enter_event_mode: "fmi2EnterEventMode" => unsafe extern "C" fn(Component) -> c_int,
    new_discrete_states: "fmi2NewDiscreteStates" => unsafe extern "C" fn(Component, Ei) -> c_int,
    enter_continuous_time_mode: "fmi2EnterContinuousTimeMode" => unsafe extern "C" fn(Component) -> c_int,
    completed_integrator_step: "fmi2CompletedIntegratorStep" => unsafe extern "C" fn(Component, c_int, *mut c_int, *mut c_int) -> c_int,
    set_time: "fmi2SetTime" => unsafe extern "C" fn(Component, f64) -> c_int,
    set_continuous_states: "fmi2SetContinuousStates" => unsafe extern "C" fn(Component, *const f64, usize) -> c_int,
    get_derivatives: "fmi2GetDerivatives" => unsafe extern "C" fn(Component, *mut f64, usize) -> c_int,
    get_event_indicators: "fmi2GetEventIndicators" => unsafe extern "C" fn(Component, *mut f64, usize) -> c_int,
    get_continuous_states: "fmi2GetContinuousStates" => unsafe extern "C" fn(Component, *mut f64, usize) -> c_int,
    get_nominals_of_continuous_states: "fmi2GetNominalsOfContinuousStates" => unsafe extern "C" fn(Component, *mut f64, usize) -> c_int,
}

/// An FMI 2.0 binary's functions: the common ones, and each interface's if it has them all
/// (else the names it lacks).
pub(crate) struct Api {
    pub common: Common,
    pub cs: std::result::Result<CoSimulation, Vec<&'static str>>,
    pub me: std::result::Result<ModelExchange, Vec<&'static str>>,
}

impl Resolve for Api {
    const STANDARD: &'static str = "FMI 2.0";
    fn resolve(library: &Library) -> std::result::Result<Api, Vec<&'static str>> {
        Ok(Api {
            common: Common::resolve(library)?,
            cs: CoSimulation::resolve(library),
            me: ModelExchange::resolve(library),
        })
    }
}

type B3 = fmi2_types::fmi3::Boolean;
type I3 = fmi2_types::fmi3::Instance;

api! { Api3, symbol3, "FMI 3.0 Co-Simulation",
    get_version: "fmi3GetVersion" => unsafe extern "C" fn() -> *const c_char,
    set_debug_logging: "fmi3SetDebugLogging" => unsafe extern "C" fn(I3, B3, usize, *const *const c_char) -> c_int,
    instantiate_co_simulation: "fmi3InstantiateCoSimulation" => unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, B3, B3, B3, B3, Vrs, usize, *mut c_void, Option<fmi2_types::fmi3::LogMessage>, Option<fmi2_types::fmi3::IntermediateUpdate>) -> I3,
    free_instance: "fmi3FreeInstance" => unsafe extern "C" fn(I3),
    enter_initialization_mode: "fmi3EnterInitializationMode" => unsafe extern "C" fn(I3, B3, f64, f64, B3, f64) -> c_int,
    exit_initialization_mode: "fmi3ExitInitializationMode" => unsafe extern "C" fn(I3) -> c_int,
    terminate: "fmi3Terminate" => unsafe extern "C" fn(I3) -> c_int,
    reset: "fmi3Reset" => unsafe extern "C" fn(I3) -> c_int,
    get_float32: "fmi3GetFloat32" => unsafe extern "C" fn(I3, Vrs, usize, *mut f32, usize) -> c_int,
    get_float64: "fmi3GetFloat64" => unsafe extern "C" fn(I3, Vrs, usize, *mut f64, usize) -> c_int,
    get_int8: "fmi3GetInt8" => unsafe extern "C" fn(I3, Vrs, usize, *mut i8, usize) -> c_int,
    get_uint8: "fmi3GetUInt8" => unsafe extern "C" fn(I3, Vrs, usize, *mut u8, usize) -> c_int,
    get_int16: "fmi3GetInt16" => unsafe extern "C" fn(I3, Vrs, usize, *mut i16, usize) -> c_int,
    get_uint16: "fmi3GetUInt16" => unsafe extern "C" fn(I3, Vrs, usize, *mut u16, usize) -> c_int,
    get_int32: "fmi3GetInt32" => unsafe extern "C" fn(I3, Vrs, usize, *mut i32, usize) -> c_int,
    get_uint32: "fmi3GetUInt32" => unsafe extern "C" fn(I3, Vrs, usize, *mut u32, usize) -> c_int,
    get_int64: "fmi3GetInt64" => unsafe extern "C" fn(I3, Vrs, usize, *mut i64, usize) -> c_int,
    get_uint64: "fmi3GetUInt64" => unsafe extern "C" fn(I3, Vrs, usize, *mut u64, usize) -> c_int,
    get_boolean: "fmi3GetBoolean" => unsafe extern "C" fn(I3, Vrs, usize, *mut B3, usize) -> c_int,
    get_string: "fmi3GetString" => unsafe extern "C" fn(I3, Vrs, usize, *mut *const c_char, usize) -> c_int,
    get_binary: "fmi3GetBinary" => unsafe extern "C" fn(I3, Vrs, usize, *mut usize, *mut *const u8, usize) -> c_int,
    set_float32: "fmi3SetFloat32" => unsafe extern "C" fn(I3, Vrs, usize, *const f32, usize) -> c_int,
    set_float64: "fmi3SetFloat64" => unsafe extern "C" fn(I3, Vrs, usize, *const f64, usize) -> c_int,
    set_int8: "fmi3SetInt8" => unsafe extern "C" fn(I3, Vrs, usize, *const i8, usize) -> c_int,
    set_uint8: "fmi3SetUInt8" => unsafe extern "C" fn(I3, Vrs, usize, *const u8, usize) -> c_int,
    set_int16: "fmi3SetInt16" => unsafe extern "C" fn(I3, Vrs, usize, *const i16, usize) -> c_int,
    set_uint16: "fmi3SetUInt16" => unsafe extern "C" fn(I3, Vrs, usize, *const u16, usize) -> c_int,
    set_int32: "fmi3SetInt32" => unsafe extern "C" fn(I3, Vrs, usize, *const i32, usize) -> c_int,
    set_uint32: "fmi3SetUInt32" => unsafe extern "C" fn(I3, Vrs, usize, *const u32, usize) -> c_int,
    set_int64: "fmi3SetInt64" => unsafe extern "C" fn(I3, Vrs, usize, *const i64, usize) -> c_int,
    set_uint64: "fmi3SetUInt64" => unsafe extern "C" fn(I3, Vrs, usize, *const u64, usize) -> c_int,
    set_boolean: "fmi3SetBoolean" => unsafe extern "C" fn(I3, Vrs, usize, *const B3, usize) -> c_int,
    set_string: "fmi3SetString" => unsafe extern "C" fn(I3, Vrs, usize, *const *const c_char, usize) -> c_int,
    set_binary: "fmi3SetBinary" => unsafe extern "C" fn(I3, Vrs, usize, *const usize, *const *const u8, usize) -> c_int,
    get_fmu_state: "fmi3GetFMUState" => unsafe extern "C" fn(I3, *mut *mut c_void) -> c_int,
    set_fmu_state: "fmi3SetFMUState" => unsafe extern "C" fn(I3, *mut c_void) -> c_int,
    free_fmu_state: "fmi3FreeFMUState" => unsafe extern "C" fn(I3, *mut *mut c_void) -> c_int,
    serialized_fmu_state_size: "fmi3SerializedFMUStateSize" => unsafe extern "C" fn(I3, *mut c_void, *mut usize) -> c_int,
    serialize_fmu_state: "fmi3SerializeFMUState" => unsafe extern "C" fn(I3, *mut c_void, *mut u8, usize) -> c_int,
    deserialize_fmu_state: "fmi3DeserializeFMUState" => unsafe extern "C" fn(I3, *const u8, usize, *mut *mut c_void) -> c_int,
    do_step: "fmi3DoStep" => unsafe extern "C" fn(I3, f64, f64, B3, *mut B3, *mut B3, *mut B3, *mut f64) -> c_int,
    enter_event_mode: "fmi3EnterEventMode" => unsafe extern "C" fn(I3) -> c_int,
    enter_step_mode: "fmi3EnterStepMode" => unsafe extern "C" fn(I3) -> c_int,
    update_discrete_states: "fmi3UpdateDiscreteStates" => unsafe extern "C" fn(I3, *mut B3, *mut B3, *mut B3, *mut B3, *mut B3, *mut f64) -> c_int,
}

/// A loaded library and its functions; the library and the unpacked FMU stay while this lives.
pub(crate) struct Loaded<A = Api> {
    pub api: A,
    _library: Library,
    /// The folder the FMU was unpacked to, removed only after the last instance is gone.
    pub unpacked: Option<std::sync::Arc<tempfile::TempDir>>,
}

/// How to treat libpython for FMUs that take the Python C API from their host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PythonPreload {
    /// Load libpython globally only if the library fails on a missing Python symbol.
    #[default]
    Automatic,
    /// Load it globally before the library.
    Always,
    /// Never.
    Never,
}

#[cfg(unix)]
fn libpython_path() -> std::result::Result<String, String> {
    if let Ok(path) = std::env::var("FMI_IMPORT_LIBPYTHON") {
        return Ok(path);
    }
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let output = std::process::Command::new(&python)
        .args(["-c", "import sysconfig as s, os; print(os.path.join(s.get_config_var('LIBDIR'), s.get_config_var('LDLIBRARY')))"])
        .output()
        .map_err(|e| format!("cannot run {python} to find libpython ({e}); set FMI_IMPORT_LIBPYTHON"))?;
    let path = String::from_utf8_lossy(&output.stdout).trim().to_string();
    if !output.status.success() || path.is_empty() {
        return Err(format!(
            "{python} did not report its libpython; set FMI_IMPORT_LIBPYTHON"
        ));
    }
    Ok(path)
}

/// Makes libpython's symbols global, once per process.
pub fn preload_libpython() -> std::result::Result<(), String> {
    static LOADED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            #[cfg(unix)]
            {
                let path = libpython_path()?;
                // SAFETY: libpython's initialisers are safe to run; it stays loaded for the process.
                let library = unsafe { Library::open(Some(&path), RTLD_NOW | RTLD_GLOBAL) }
                    .map_err(|e| format!("cannot load {path} globally: {}", explain(&e)))?;
                std::mem::forget(library);
                Ok(())
            }
            // A DLL names the DLLs it imports from: Windows has no global symbols to provide.
            #[cfg(windows)]
            Err("libpython cannot be made global on Windows: a pythonfmu DLL finds its own python3.dll and needs no preloading".into())
        })
        .clone()
}

/// The loader's own words (libloading keeps them in the error's source).
pub(crate) fn explain(error: &libloading::Error) -> String {
    match std::error::Error::source(error) {
        Some(source) => source.to_string(),
        None => error.to_string(),
    }
}

/// Whether a load error is a pythonfmu binary missing the host's Python C API.
fn needs_python(error: &str) -> bool {
    error.contains("undefined symbol: Py") || error.contains("undefined symbol: _Py")
}

/// Loads the shared library `name` (a path, or a name the system's loader looks for) with
/// every symbol resolved now and none made global for later libraries.
///
/// # Safety
/// The library's initialisers run: load only what is meant to run in this process.
pub(crate) unsafe fn open_local(name: &OsStr) -> std::result::Result<Library, libloading::Error> {
    // SAFETY: the caller's (see above).
    #[cfg(unix)]
    return unsafe { Library::open(Some(name), RTLD_NOW | RTLD_LOCAL) };
    // SAFETY: the caller's (Windows resolves every import when it loads a DLL, and has no
    // global symbols).
    #[cfg(windows)]
    return unsafe { Library::new(name) };
}

fn open(path: &Path) -> std::result::Result<Library, String> {
    // SAFETY: loading runs the FMU's initialisers; that is what importing an FMU means.
    unsafe { open_local(path.as_os_str()) }.map_err(|e| explain(&e))
}

/// Loads `path` and resolves the functions of table `A` (FMI 2.0's or FMI 3.0's).
/// `shown` names the binary for messages (an archive entry, not a temporary path).
pub(crate) fn load<A: Resolve + Checked>(
    path: &Path,
    shown: &str,
    python: PythonPreload,
) -> Result<Loaded<A>> {
    let fail = |message: String| {
        Error::new(
            ErrorKind::Library,
            format!("{shown}: {}", crate::text::cap(&message)),
        )
    };
    if python == PythonPreload::Always {
        preload_libpython().map_err(fail)?;
    }
    let library = match open(path) {
        Ok(library) => library,
        Err(e) if python == PythonPreload::Automatic && needs_python(&e) => {
            preload_libpython()
                .map_err(|why| fail(format!("{e}; it needs libpython, which failed: {why}")))?;
            open(path).map_err(|e| fail(format!("cannot load even with libpython global: {e}")))?
        }
        Err(e) => return Err(fail(format!("cannot load: {e}"))),
    };
    let api = A::resolve(&library).map_err(|missing| {
        fail(format!(
            "lacks {}: not a complete {} binary",
            missing.join(", "),
            A::STANDARD
        ))
    })?;
    api.check().map_err(fail)?;
    Ok(Loaded {
        api,
        _library: library,
        unpacked: None,
    })
}

/// What a resolved table checks before any instance is made.
pub(crate) trait Checked {
    /// The reason the binary cannot be used, if any.
    fn check(&self) -> std::result::Result<(), String>;
}

impl Checked for Api {
    fn check(&self) -> std::result::Result<(), String> {
        // SAFETY: fmi2GetTypesPlatform takes no arguments and returns a static string.
        let platform = crate::static_text(unsafe { (self.common.get_types_platform)() });
        if platform != "default" {
            return Err(format!(
                "its fmi2GetTypesPlatform is `{platform}`, but FMI 2.0 binaries are built with the standard's `default` types"
            ));
        }
        Ok(())
    }
}

impl Checked for Api3 {
    fn check(&self) -> std::result::Result<(), String> {
        // SAFETY: fmi3GetVersion takes no arguments and returns a static string.
        let version = crate::static_text(unsafe { (self.get_version)() });
        if !version.starts_with("3.") {
            return Err(format!(
                "its fmi3GetVersion is `{}`, but its modelDescription.xml says FMI 3.0",
                crate::text::cap(&version)
            ));
        }
        Ok(())
    }
}
