//! The C side of the boundary: FMI 2.0 types and one generic body per `fmi2*` function.
//!
//! Every body is a few lines inside [`call`], which turns a NULL instance, a call in the wrong
//! state, a refused argument or a panic into a logged status. Pointers become slices only
//! through [`try_slice!`] and [`try_slice_mut!`], strings only through [`try_str`].
//! [`export_fmi2!`](crate::export_fmi2) exports these bodies under their C names.

use std::ffi::{CStr, c_char, c_int};
use std::path::PathBuf;

use fmi2_types::text::cap;
use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::failure::{Failure, Outcome};
use crate::instance::Api;
use crate::instance::{Instance, Simulation};
use crate::logger::{Callback, Category, Logger};
use crate::machine::{Call, Function, State};
use crate::model::{Model, Type};

use fmi2_types::CO_SIMULATION as FMI2_CO_SIMULATION;
use fmi2_types::MODEL_EXCHANGE as FMI2_MODEL_EXCHANGE;
use fmi2_types::status_kind::{DO_STEP_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED};
pub use fmi2_types::{
    Boolean, CallbackFunctions, Component, EventInfo, FmuState, Logger as LoggerFn, Status, ValueReference,
};

/// The component handle and its ownership, stated once (as rustls-ffi's `Castable` does): an
/// `fmi2Component` is the address of a boxed `Instance<M>` that `fmi2Instantiate` leaked to the
/// master; the master owns it until it passes it to `fmi2FreeInstance`, and every call between
/// borrows it for that call only. A component is never any other type (FMI 2.0 gives each
/// library only its own components). FMU states need no such contract: they are keys into the
/// instance's table (`snapshots.rs`) and are never dereferenced.
mod handle {
    use super::{Component, Instance, Model};

    /// Hands `instance` to the master.
    pub(super) fn into_component<M: Model>(instance: Instance<M>) -> Component {
        Box::into_raw(Box::new(instance)) as Component
    }

    /// The instance behind `c` for one call; `None` for NULL.
    ///
    /// # Safety
    /// `c` is NULL or a component of model `M` that was not freed, used by one call at a time.
    pub(super) unsafe fn borrow<'a, M: Model>(c: Component) -> Option<&'a mut Instance<M>> {
        // SAFETY: by the contract above, a non-NULL `c` is a live, unaliased Box<Instance<M>>.
        unsafe { (c as *mut Instance<M>).as_mut() }
    }

    /// Takes the instance back from the master (to drop it).
    ///
    /// # Safety
    /// `c` is a non-NULL component of model `M`, not used afterwards.
    pub(super) unsafe fn take_back<M: Model>(c: Component) -> Box<Instance<M>> {
        // SAFETY: by the contract above, `c` came from Box::into_raw and is taken back once.
        unsafe { Box::from_raw(c as *mut Instance<M>) }
    }
}

/// A slice from a C pointer and length: NULL with a non-zero length is refused.
macro_rules! try_slice {
    ($ptr:expr, $len:expr, $what:literal) => {{
        let (ptr, len) = ($ptr, $len);
        if len == 0 {
            &[][..]
        } else if ptr.is_null() {
            return Err(Failure::error(concat!("argument `", $what, "` is NULL")));
        } else {
            // SAFETY: non-NULL, and the caller promises `len` elements behind it (FMI 2.0).
            unsafe { std::slice::from_raw_parts(ptr, len) }
        }
    }};
}

/// A mutable slice from a C pointer and length: NULL with a non-zero length is refused.
macro_rules! try_slice_mut {
    ($ptr:expr, $len:expr, $what:literal) => {{
        let (ptr, len) = ($ptr, $len);
        if len == 0 {
            &mut [][..]
        } else if ptr.is_null() {
            return Err(Failure::error(concat!("argument `", $what, "` is NULL")));
        } else {
            // SAFETY: non-NULL, and the caller promises `len` writable elements (FMI 2.0).
            unsafe { std::slice::from_raw_parts_mut(ptr, len) }
        }
    }};
}

/// A mutable reference to a C out-parameter, refused when NULL.
macro_rules! try_out {
    ($ptr:expr, $what:literal) => {{
        let ptr = $ptr;
        if ptr.is_null() {
            return Err(Failure::error(concat!("argument `", $what, "` is NULL")));
        }
        // SAFETY: non-NULL; the caller passes a writable out-parameter (FMI 2.0).
        unsafe { &mut *ptr }
    }};
}

/// A C string as text; NULL and invalid UTF-8 are refused, naming the argument.
fn try_str<'a>(ptr: *const c_char, what: &str) -> Result<&'a str, String> {
    if ptr.is_null() {
        return Err(format!("argument `{what}` is NULL"));
    }
    // SAFETY: non-NULL, and FMI 2.0 strings are NUL-terminated and outlive the call.
    unsafe { CStr::from_ptr(ptr) }
        .to_str()
        .map_err(|_| format!("argument `{what}` is not valid UTF-8"))
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("unknown panic")
}

/// The one entry to every instance function: NULL check, calling-sequence check, panic
/// boundary, logging of the outcome; every message it logs starts with `function`'s name.
pub(crate) fn call<M: Model, F: Call>(
    c: Component,
    function: F,
    body: impl FnOnce(&mut Instance<M>) -> Outcome,
) -> Status {
    // SAFETY: the master passes a component of this model that it has not freed (FMI 2.0).
    let Some(instance) = (unsafe { handle::borrow::<M>(c) }) else {
        return Status::Error;
    };
    let state = instance.sim.state;
    if !function.allowed_in(state) {
        return refuse_call(&instance.log, function.name(), F::state_name(state), F::RULE);
    }
    // The outcomes other than a plain success are out of line, which keeps this path short;
    // only they look up the call's name.
    match catch_unwind(AssertUnwindSafe(|| body(instance))) {
        Ok(Ok(status)) if !instance.log.enabled(Category::Calls) => status,
        Ok(Ok(status)) => log_call(&instance.log, function.name(), status),
        Ok(Err(failure)) => log_failure(&instance.log, function.name(), failure),
        Err(panic) => {
            instance.sim.state = State::Error;
            log_panic(&instance.log, function.name(), panic)
        }
    }
}

#[cold]
fn refuse_call(log: &Logger, name: &str, state: &str, rule: &str) -> Status {
    log.log(
        Status::Error,
        Category::Error,
        &format!("{name} is not allowed in state {state} ({rule})"),
    );
    Status::Error
}

#[cold]
fn log_call(log: &Logger, name: &str, status: Status) -> Status {
    log.log(status, Category::Calls, &format!("{name}: {status:?}"));
    status
}

#[cold]
fn log_failure(log: &Logger, name: &str, failure: Failure) -> Status {
    let (status, message) = failure.into_parts();
    let category = if status == Status::Error {
        Category::Error
    } else {
        Category::Warning
    };
    log.log(status, category, &format!("{name}: {message}"));
    status
}

#[cold]
fn log_panic(log: &Logger, name: &str, panic: Box<dyn std::any::Any + Send>) -> Status {
    let fmi = &name[..4];
    let message = format!(
        "{name}: internal error ({}); the instance is now in the error state, call {fmi}Reset or {fmi}SetFMUstate",
        panic_text(panic.as_ref())
    );
    log.log(Status::Error, Category::Error, &message);
    Status::Error
}

/// `fmi2GetTypesPlatform`.
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// The folder a `file:` URI names (`file:///a%20b`, `file://localhost/x`, `file:/x`), decoded.
fn resource_folder(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = match rest.strip_prefix("//") {
        Some(authority_and_path) => {
            let slash = authority_and_path.find('/')?;
            let host = &authority_and_path[..slash];
            if !(host.is_empty() || host == "localhost") {
                return None;
            }
            &authority_and_path[slash..]
        }
        None => rest,
    };
    let bytes = path.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'%' => {
                let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
                decoded.push(u8::from_str_radix(hex, 16).ok()?);
                i += 3;
            }
            byte => {
                decoded.push(byte);
                i += 1;
            }
        }
    }
    decoded_path(decoded)
}

/// A decoded URI path as a path of this platform: any bytes on Unix.
#[cfg(unix)]
fn decoded_path(decoded: Vec<u8>) -> Option<PathBuf> {
    use std::os::unix::ffi::OsStringExt;
    Some(PathBuf::from(std::ffi::OsString::from_vec(decoded)))
}

/// A decoded URI path as a path of this platform: UTF-8 on Windows, where `/C:/x` is `C:/x`.
#[cfg(not(unix))]
fn decoded_path(decoded: Vec<u8>) -> Option<PathBuf> {
    let text = String::from_utf8(decoded).ok()?;
    let bytes = text.as_bytes();
    let drive = bytes.len() >= 3 && bytes[0] == b'/' && bytes[1].is_ascii_alphabetic() && bytes[2] == b':';
    Some(PathBuf::from(if drive { &text[1..] } else { &text[..] }))
}

/// `fmi2Instantiate`: NULL, with the reason logged, for a wrong type, GUID or resource location.
///
/// # Safety
/// Pointers as FMI 2.0 specifies them; each is checked for NULL.
pub unsafe fn instantiate<M: Model>(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    // SAFETY: non-NULL callbacks point to the master's struct; it is copied, not kept.
    let Some(functions) = (unsafe { functions.as_ref() }).copied() else {
        return std::ptr::null_mut();
    };
    let created = catch_unwind(AssertUnwindSafe(|| {
        let name = try_str(instance_name, "instanceName");
        let log = Logger::new(
            name.as_deref().unwrap_or("?"),
            functions.logger.map(Callback::Fmi2),
            functions.component_environment,
            logging_on != 0,
        );
        let model_exchange = fmu_type == FMI2_MODEL_EXCHANGE;
        let checked = name.and_then(|_| {
            if model_exchange && !M::DESCRIPTION.model_exchange {
                return Err(format!(
                    "{} is a Co-Simulation FMU only: fmuType must be fmi2CoSimulation (1), got fmi2ModelExchange (0)",
                    M::DESCRIPTION.model_identifier
                ));
            }
            if !model_exchange && fmu_type != FMI2_CO_SIMULATION {
                return Err(format!(
                    "fmuType must be fmi2ModelExchange (0) or fmi2CoSimulation (1), got {fmu_type}"
                ));
            }
            let guid = try_str(guid, "fmuGUID")?;
            if guid != M::DESCRIPTION.guid {
                return Err(format!(
                    "GUID mismatch: this binary is {} {}, the master passed {}; the modelDescription.xml does not belong to this binary",
                    M::DESCRIPTION.model_identifier,
                    M::DESCRIPTION.guid,
                    cap(guid)
                ));
            }
            if resource_location.is_null() {
                return Ok(None);
            }
            let location = try_str(resource_location, "fmuResourceLocation")?;
            resource_folder(location).map(Some).ok_or_else(|| {
                format!(
                    "fmuResourceLocation must be a file: URI (FMI 2.0 section 2.1.5), got `{}`",
                    cap(location)
                )
            })
        });
        match checked {
            Ok(resources) => {
                handle::into_component(Instance::<M>::new(log, resources, Api::Fmi2, model_exchange))
            }
            Err(message) => {
                log.log(
                    Status::Error,
                    Category::Error,
                    &format!("fmi2Instantiate: {message}"),
                );
                std::ptr::null_mut()
            }
        }
    }));
    created.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is NULL or a component of this model that is not used afterwards.
pub unsafe fn free_instance<M: Model>(c: Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: the master frees each of its components once and uses it no more (FMI 2.0).
    let instance = unsafe { handle::take_back::<M>(c) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(instance)));
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// FMI 2.0 pointers; checked for NULL.
pub unsafe fn set_debug_logging<M: Model, F: Call>(
    c: Component,
    function: F,
    on: Boolean,
    n: usize,
    categories: *const *const c_char,
) -> Status {
    call::<M, F>(c, function, |inst| {
        let pointers = try_slice!(categories, n, "categories");
        let names = pointers
            .iter()
            .map(|&p| try_str(p, "categories[i]"))
            .collect::<Result<Vec<_>, _>>()
            .map_err(Failure::error)?;
        inst.log
            .set_debug_logging(on != 0, &names)
            .map_err(Failure::error)?;
        Ok(Status::Ok)
    })
}

/// `fmi2SetupExperiment`.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn setup_experiment<M: Model>(
    c: Component,
    _tol_defined: Boolean,
    _tol: f64,
    start: f64,
    stop_defined: Boolean,
    stop: f64,
) -> Status {
    call::<M, _>(c, Function::SetupExperiment, |inst| {
        inst.setup_experiment(start, (stop_defined != 0).then_some(stop))
    })
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn enter_initialization_mode<M: Model>(c: Component) -> Status {
    call::<M, _>(c, Function::EnterInitializationMode, |i| {
        i.enter_initialization_mode()
    })
}

/// `fmi2ExitInitializationMode`: the parameters are checked here.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn exit_initialization_mode<M: Model, F: Call>(c: Component, function: F) -> Status {
    call::<M, F>(c, function, |i| i.exit_initialization_mode())
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn terminate<M: Model, F: Call>(c: Component, function: F) -> Status {
    call::<M, F>(c, function, |i| i.terminate())
}

/// `fmi2Reset`: back to the start values.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn reset<M: Model, F: Call>(c: Component, function: F) -> Status {
    call::<M, F>(c, function, |i| i.reset())
}

/// `fmi2GetReal`, `fmi2GetInteger`, `fmi2GetBoolean`.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements each; checked for NULL.
pub unsafe fn get<M: Model, F: Call, T>(
    c: Component,
    function: F,
    kind: Type,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut T,
    convert: impl Fn(f64) -> T,
) -> Status {
    call::<M, _>(c, function, |inst| {
        let vrs = try_slice!(vr, nvr, "vr");
        let out = try_slice_mut!(value, nvr, "value");
        inst.get(kind, vrs, out, convert)
    })
}

/// `fmi2SetReal`, `fmi2SetInteger`, `fmi2SetBoolean`.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements each; checked for NULL.
pub unsafe fn set<M: Model, F: Call, T: Copy>(
    c: Component,
    function: F,
    kind: Type,
    vr: *const ValueReference,
    nvr: usize,
    value: *const T,
    convert: impl Fn(T) -> f64,
) -> Status {
    call::<M, _>(c, function, |inst| {
        let vrs = try_slice!(vr, nvr, "vr");
        let values = try_slice!(value, nvr, "value");
        inst.set(kind, vrs, values, convert)
    })
}

/// `fmi2GetString`: the strings stay valid until the next call on this instance.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements each; checked for NULL.
pub unsafe fn get_string<M: Model, F: Call>(
    c: Component,
    function: F,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut *const c_char,
) -> Status {
    call::<M, F>(c, function, |inst| {
        let vrs = try_slice!(vr, nvr, "vr");
        let out = try_slice_mut!(value, nvr, "value");
        let texts = inst.get_texts(vrs)?;
        for (slot, text) in out.iter_mut().zip(texts) {
            *slot = text.as_ptr();
        }
        Ok(Status::Ok)
    })
}

/// `fmi2SetString`.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements each, every string NUL-terminated; checked for NULL.
pub unsafe fn set_string<M: Model, F: Call>(
    c: Component,
    function: F,
    vr: *const ValueReference,
    nvr: usize,
    value: *const *const c_char,
) -> Status {
    call::<M, F>(c, function, |inst| {
        let vrs = try_slice!(vr, nvr, "vr");
        let pointers = try_slice!(value, nvr, "value");
        let texts = pointers
            .iter()
            .map(|&p| try_str(p, "value[i]"))
            .collect::<Result<Vec<_>, _>>()
            .map_err(Failure::error)?;
        inst.set_texts(vrs, &texts)
    })
}

/// `fmi2GetFMUstate`.
///
/// # Safety
/// `state` is a writable `fmi2FMUstate*`; checked for NULL.
pub unsafe fn get_fmu_state<M: Model, F: Call>(c: Component, function: F, state: *mut FmuState) -> Status {
    call::<M, F>(c, function, |inst| {
        let sim = inst.sim.clone();
        inst.snapshots.store(try_out!(state, "FMUstate"), sim)?;
        Ok(Status::Ok)
    })
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `state` from fmi2GetFMUstate or fmi2DeSerializeFMUstate of this model.
pub unsafe fn set_fmu_state<M: Model, F: Call>(c: Component, function: F, state: FmuState) -> Status {
    call::<M, F>(c, function, |inst| {
        inst.sim = inst.snapshots.get(state)?.clone();
        Ok(Status::Ok)
    })
}

/// `fmi2FreeFMUstate`.
///
/// # Safety
/// `state` is a writable `fmi2FMUstate*` holding NULL or a state of this model.
pub unsafe fn free_fmu_state<M: Model, F: Call>(c: Component, function: F, state: *mut FmuState) -> Status {
    call::<M, F>(c, function, |inst| {
        inst.snapshots.free(try_out!(state, "FMUstate"))?;
        Ok(Status::Ok)
    })
}

/// The first bytes of every serialized state of an FMU built on this layer (any model).
const STATE_MAGIC: &[u8; 8] = b"FMIXSTA1";

/// `STATE_MAGIC`, the postcard encoding of (GUID, simulation), and a CRC-32 of both.
fn serialize<M: Model>(sim: &Simulation<M>) -> Result<Vec<u8>, Failure> {
    let mut bytes = postcard::to_extend(&(M::DESCRIPTION.guid, sim), STATE_MAGIC.to_vec())
        .map_err(|e| Failure::error(format!("cannot serialize the FMU state: {e}")))?;
    let checksum = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&checksum.to_le_bytes());
    Ok(bytes)
}

/// The payload of serialized bytes, if magic and checksum are intact.
fn verified_payload(bytes: &[u8]) -> Result<&[u8], &'static str> {
    let (content, checksum) = bytes
        .split_last_chunk::<4>()
        .ok_or("the serialized state is truncated")?;
    let payload = content
        .strip_prefix(STATE_MAGIC)
        .ok_or("these bytes are not a serialized state of an FMU built on fmi-export (wrong magic)")?;
    if crc32fast::hash(content) != u32::from_le_bytes(*checksum) {
        return Err("the serialized state is corrupt (checksum mismatch)");
    }
    Ok(payload)
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `state` of this model, `size` writable; checked for NULL.
pub unsafe fn serialized_fmu_state_size<M: Model, F: Call>(
    c: Component,
    function: F,
    state: FmuState,
    size: *mut usize,
) -> Status {
    call::<M, F>(c, function, |inst| {
        let bytes = serialize(inst.snapshots.get(state)?)?;
        *try_out!(size, "size") = bytes.len();
        Ok(Status::Ok)
    })
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// `state` of this model, `out` writable for `size` bytes; checked for NULL.
pub unsafe fn serialize_fmu_state<M: Model, F: Call>(
    c: Component,
    function: F,
    state: FmuState,
    out: *mut u8,
    size: usize,
) -> Status {
    call::<M, F>(c, function, |inst| {
        let bytes = serialize(inst.snapshots.get(state)?)?;
        let out = try_slice_mut!(out, size, "serializedState");
        if out.len() < bytes.len() {
            return Err(Failure::error(format!(
                "the buffer holds {size} bytes, the state needs {} (ask fmi2SerializedFMUstateSize)",
                bytes.len()
            )));
        }
        out[..bytes.len()].copy_from_slice(&bytes);
        Ok(Status::Ok)
    })
}

/// `fmi2DeSerializeFMUstate`.
///
/// # Safety
/// `bytes` readable for `size` bytes, `state` writable; checked for NULL.
pub unsafe fn deserialize_fmu_state<M: Model, F: Call>(
    c: Component,
    function: F,
    bytes: *const u8,
    size: usize,
    state: *mut FmuState,
) -> Status {
    call::<M, F>(c, function, |inst| {
        let bytes = try_slice!(bytes, size, "serializedState");
        let refuse = |why: &str| Failure::error(why);
        let body = verified_payload(bytes).map_err(refuse)?;
        let (guid, sim): (String, Simulation<M>) =
            postcard::from_bytes(body).map_err(|e| refuse(&format!("the state is corrupt ({e})")))?;
        if guid != M::DESCRIPTION.guid {
            return Err(refuse(&format!(
                "the state belongs to the FMU with GUID {guid}, not {}",
                M::DESCRIPTION.guid
            )));
        }
        sim.validate(inst.resources.as_deref())
            .map_err(|why| refuse(&format!("the state is refused: {why}")))?;
        inst.snapshots.store(try_out!(state, "FMUstate"), sim)?;
        Ok(Status::Ok)
    })
}

/// Functions of capabilities these FMUs do not declare: refused with a reason.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn unsupported<M: Model, F: Call>(c: Component, function: F, why: &str) -> Status {
    call::<M, _>(c, function, |_| Err(Failure::error(why)))
}

/// `fmi2DoStep`.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn do_step<M: Model>(c: Component, t: f64, h: f64, _no_set_prior: Boolean) -> Status {
    call::<M, _>(c, Function::DoStep, |inst| inst.do_step(t, h))
}

/// `fmi2GetStatus`, `fmi2GetIntegerStatus`, `fmi2GetStringStatus`: steps are never
/// asynchronous, so there is no such status to report.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn no_status<M: Model>(c: Component, function: Function) -> Status {
    call::<M, _>(c, function, |_| {
        Err(Failure::discard(
            "steps are never asynchronous, there is no such status",
        ))
    })
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` is the FMU's time.
///
/// # Safety
/// `value` writable; checked for NULL.
pub unsafe fn get_real_status<M: Model>(c: Component, kind: c_int, value: *mut f64) -> Status {
    call::<M, _>(c, Function::GetStatus, |inst| {
        if kind != LAST_SUCCESSFUL_TIME {
            return Err(Failure::discard(format!(
                "fmi2GetRealStatus: status kind {kind} has no Real value"
            )));
        }
        *try_out!(value, "value") = inst.sim.time;
        Ok(Status::Ok)
    })
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` is always false (the FMU never ends a run itself).
///
/// # Safety
/// `value` writable; checked for NULL.
pub unsafe fn get_boolean_status<M: Model>(c: Component, kind: c_int, value: *mut Boolean) -> Status {
    call::<M, _>(c, Function::GetStatus, |_| {
        if kind != TERMINATED {
            let what = if kind == DO_STEP_STATUS {
                "fmi2DoStepStatus"
            } else {
                "this kind"
            };
            return Err(Failure::discard(format!("{what} has no Boolean value")));
        }
        *try_out!(value, "value") = 0;
        Ok(Status::Ok)
    })
}

/// `fmi2EnterEventMode`, `fmi2NewDiscreteStates`, `fmi2EnterContinuousTimeMode`,
/// `fmi2CompletedIntegratorStep`: the Model Exchange modes (these models have no events).
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn enter_event_mode<M: Model>(c: Component) -> Status {
    call::<M, _>(c, Function::EnterEventMode, |i| i.enter_event_mode())
}

/// `fmi2NewDiscreteStates`.
///
/// # Safety
/// `info` is a writable `fmi2EventInfo`; checked for NULL.
pub unsafe fn new_discrete_states<M: Model>(c: Component, info: *mut EventInfo) -> Status {
    call::<M, _>(c, Function::NewDiscreteStates, |i| {
        i.new_discrete_states(try_out!(info, "fmi2eventInfo"))
    })
}

/// `fmi2EnterContinuousTimeMode`.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn enter_continuous_time_mode<M: Model>(c: Component) -> Status {
    call::<M, _>(c, Function::EnterContinuousTimeMode, |i| {
        i.enter_continuous_time_mode()
    })
}

/// `fmi2CompletedIntegratorStep`: never an event, never a terminate request.
///
/// # Safety
/// Both out-parameters writable; checked for NULL.
pub unsafe fn completed_integrator_step<M: Model>(
    c: Component,
    _no_set_prior: Boolean,
    enter_event_mode: *mut Boolean,
    terminate: *mut Boolean,
) -> Status {
    call::<M, _>(c, Function::CompletedIntegratorStep, |_| {
        *try_out!(enter_event_mode, "enterEventMode") = 0;
        *try_out!(terminate, "terminateSimulation") = 0;
        Ok(Status::Ok)
    })
}

/// `fmi2SetTime`.
///
/// # Safety
/// `c` as returned by instantiate.
pub unsafe fn set_time<M: Model>(c: Component, t: f64) -> Status {
    call::<M, _>(c, Function::SetTime, |i| i.set_time(t))
}

/// `fmi2SetContinuousStates`.
///
/// # Safety
/// `x` points to `nx` values; checked for NULL.
pub unsafe fn set_continuous_states<M: Model>(c: Component, x: *const f64, nx: usize) -> Status {
    call::<M, _>(c, Function::SetContinuousStates, |i| {
        i.set_continuous_states(try_slice!(x, nx, "x"))
    })
}

/// What [`get_vector`] reads.
#[derive(Debug, Clone, Copy)]
pub enum Vector {
    /// `fmi2GetDerivatives`.
    Derivatives,
    /// `fmi2GetEventIndicators`.
    EventIndicators,
    /// `fmi2GetContinuousStates`.
    ContinuousStates,
    /// `fmi2GetNominalsOfContinuousStates`.
    Nominals,
}

/// `fmi2GetDerivatives`, `fmi2GetEventIndicators`, `fmi2GetContinuousStates`,
/// `fmi2GetNominalsOfContinuousStates`: `n` values into `out`.
///
/// # Safety
/// `out` points to `n` writable values; checked for NULL.
pub unsafe fn get_vector<M: Model>(c: Component, vector: Vector, out: *mut f64, n: usize) -> Status {
    let function = match vector {
        Vector::Derivatives => Function::GetDerivatives,
        Vector::EventIndicators => Function::GetEventIndicators,
        Vector::ContinuousStates => Function::GetContinuousStates,
        Vector::Nominals => Function::GetNominalsOfContinuousStates,
    };
    call::<M, _>(c, function, |i| {
        let out = try_slice_mut!(out, n, "values");
        match vector {
            Vector::Derivatives => i.get_derivatives(out),
            Vector::EventIndicators => i.get_event_indicators(out),
            Vector::ContinuousStates => i.get_continuous_states(out),
            Vector::Nominals => i.get_nominals(out),
        }
    })
}

pub mod fmi3;
