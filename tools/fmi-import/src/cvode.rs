//! SUNDIALS' CVODE, the solver FMPy integrates Model Exchange FMUs with, loaded at run time from
//! the system (Debian's `libsundials-cvode6`, which carries its serial vectors, dense linear
//! solver and nonlinear solvers): Co-Simulation runs never need it, and its absence is one
//! line naming the package. Each call of the solver lends it the equations for that call only.

use std::cell::RefCell;
use std::ffi::{CStr, c_char, c_int, c_long, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;

use crate::library::{Library, Resolve, api, open_local};

type Vector = *mut c_void;
type Context = *mut c_void;
type RhsFn = unsafe extern "C" fn(f64, Vector, Vector, *mut c_void) -> c_int;
type RootFn = unsafe extern "C" fn(f64, Vector, *mut f64, *mut c_void) -> c_int;
type ErrorFn = unsafe extern "C" fn(c_int, *const c_char, *const c_char, *const c_char, *mut c_void);
/// `sunindextype`: 64-bit in Debian's build (a smaller count passes the same in a register).
type Index = i64;

api! { Sundials, sundials, "SUNDIALS 6 CVODE",
    get_version_number: "SUNDIALSGetVersionNumber" => unsafe extern "C" fn(*mut c_int, *mut c_int, *mut c_int, *mut c_char, c_int) -> c_int,
    context_create: "SUNContext_Create" => unsafe extern "C" fn(*mut c_void, *mut Context) -> c_int,
    context_free: "SUNContext_Free" => unsafe extern "C" fn(*mut Context) -> c_int,
    new_serial: "N_VNew_Serial" => unsafe extern "C" fn(Index, Context) -> Vector,
    destroy: "N_VDestroy" => unsafe extern "C" fn(Vector),
    data: "N_VGetArrayPointer" => unsafe extern "C" fn(Vector) -> *mut f64,
    dense_matrix: "SUNDenseMatrix" => unsafe extern "C" fn(Index, Index, Context) -> *mut c_void,
    matrix_destroy: "SUNMatDestroy" => unsafe extern "C" fn(*mut c_void),
    dense_solver: "SUNLinSol_Dense" => unsafe extern "C" fn(Vector, *mut c_void, Context) -> *mut c_void,
    solver_free: "SUNLinSolFree" => unsafe extern "C" fn(*mut c_void) -> c_int,
    fixed_point: "SUNNonlinSol_FixedPoint" => unsafe extern "C" fn(Vector, c_int, Context) -> *mut c_void,
    nonlinear_free: "SUNNonlinSolFree" => unsafe extern "C" fn(*mut c_void) -> c_int,
    create: "CVodeCreate" => unsafe extern "C" fn(c_int, Context) -> *mut c_void,
    init: "CVodeInit" => unsafe extern "C" fn(*mut c_void, RhsFn, f64, Vector) -> c_int,
    reinit: "CVodeReInit" => unsafe extern "C" fn(*mut c_void, f64, Vector) -> c_int,
    tolerances: "CVodeSVtolerances" => unsafe extern "C" fn(*mut c_void, f64, Vector) -> c_int,
    set_user_data: "CVodeSetUserData" => unsafe extern "C" fn(*mut c_void, *mut c_void) -> c_int,
    set_error_handler: "CVodeSetErrHandlerFn" => unsafe extern "C" fn(*mut c_void, ErrorFn, *mut c_void) -> c_int,
    root_init: "CVodeRootInit" => unsafe extern "C" fn(*mut c_void, c_int, RootFn) -> c_int,
    no_inactive_root_warning: "CVodeSetNoInactiveRootWarn" => unsafe extern "C" fn(*mut c_void) -> c_int,
    set_linear_solver: "CVodeSetLinearSolver" => unsafe extern "C" fn(*mut c_void, *mut c_void, *mut c_void) -> c_int,
    set_nonlinear_solver: "CVodeSetNonlinearSolver" => unsafe extern "C" fn(*mut c_void, *mut c_void) -> c_int,
    set_stop_time: "CVodeSetStopTime" => unsafe extern "C" fn(*mut c_void, f64) -> c_int,
    set_max_steps: "CVodeSetMaxNumSteps" => unsafe extern "C" fn(*mut c_void, c_long) -> c_int,
    set_max_step: "CVodeSetMaxStep" => unsafe extern "C" fn(*mut c_void, f64) -> c_int,
    solve: "CVode" => unsafe extern "C" fn(*mut c_void, f64, Vector, *mut f64, c_int) -> c_int,
    flag_name: "CVodeGetReturnFlagName" => unsafe extern "C" fn(c_long) -> *mut c_char,
    free: "CVodeFree" => unsafe extern "C" fn(*mut *mut c_void),
}

const CV_ADAMS: c_int = 1;
const CV_BDF: c_int = 2;
const CV_ONE_STEP: c_int = 2;
const CV_TSTOP_RETURN: c_int = 1;
const CV_ROOT_RETURN: c_int = 2;

/// The library names tried, newest first; `TELEOP_CVODE` names another file.
const LIBRARIES: &[&str] = if cfg!(windows) {
    &["sundials_cvode.dll"]
} else {
    &["libsundials_cvode.so.6"]
};

/// The package that provides it, for the message when it is missing.
const INSTALL: &str = if cfg!(windows) {
    "put SUNDIALS 6's sundials_cvode.dll on the PATH or set TELEOP_CVODE to it"
} else {
    "install SUNDIALS 6's CVODE (Debian/Ubuntu: apt install libsundials-cvode6) or set TELEOP_CVODE to its libsundials_cvode.so"
};

/// CVODE's functions, loaded once per process.
fn sundials() -> Result<&'static Sundials, String> {
    static LOADED: OnceLock<Result<(Library, Sundials), String>> = OnceLock::new();
    let loaded = LOADED.get_or_init(|| {
        let candidates: Vec<String> = match std::env::var("TELEOP_CVODE") {
            Ok(path) => vec![path],
            Err(_) => LIBRARIES.iter().map(|s| s.to_string()).collect(),
        };
        let mut tried = Vec::new();
        for name in &candidates {
            // SAFETY: loading runs SUNDIALS' initialisers, which only set up its own tables.
            match unsafe { open_local(name.as_ref()) } {
                Ok(library) => {
                    let functions = Sundials::resolve(&library).map_err(|missing| {
                        format!("{name} lacks {}: not SUNDIALS 6's CVODE", missing.join(", "))
                    })?;
                    check_version(&functions, name)?;
                    return Ok((library, functions));
                }
                Err(e) => tried.push(crate::library::explain(&e)),
            }
        }
        Err(format!(
            "Model Exchange needs CVODE, which cannot be loaded ({}); {INSTALL}",
            tried.join("; ")
        ))
    });
    loaded.as_ref().map(|(_, f)| f).map_err(Clone::clone)
}

fn check_version(functions: &Sundials, name: &str) -> Result<(), String> {
    let (mut major, mut minor, mut patch) = (0, 0, 0);
    let mut label = [0 as c_char; 32];
    // SAFETY: three writable ints and a label buffer of the length passed.
    unsafe { (functions.get_version_number)(&mut major, &mut minor, &mut patch, label.as_mut_ptr(), 32) };
    if major != 6 {
        return Err(format!(
            "{name} is SUNDIALS {major}.{minor}.{patch}; this importer calls SUNDIALS 6's CVODE"
        ));
    }
    Ok(())
}

/// The integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Variable-order BDF with Newton iteration and a dense Jacobian (stiff systems; FMPy's).
    #[default]
    Bdf,
    /// Variable-order Adams-Moulton with fixed-point iteration (non-stiff systems).
    Adams,
}

impl Method {
    /// The name `--solver` takes.
    pub fn name(self) -> &'static str {
        match self {
            Method::Bdf => "bdf",
            Method::Adams => "adams",
        }
    }

    /// The method `--solver` calls `name` (`None` for any other name).
    pub fn named(name: &str) -> Option<Method> {
        [Method::Bdf, Method::Adams]
            .into_iter()
            .find(|m| m.name() == name)
    }
}

/// The system CVODE integrates, lent to it for one call.
pub(crate) trait Equations {
    /// `dx = f(t, x)`.
    fn derivatives(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), String>;
    /// The event indicators `z(t, x)`.
    fn indicators(&mut self, t: f64, x: &[f64], z: &mut [f64]) -> Result<(), String>;
}

/// Where one solver call ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Reached {
    /// An internal step ended at `t`, before the stop time.
    Step(f64),
    /// The stop time.
    Stop(f64),
    /// An event indicator changed sign; located at `t`.
    Root(f64),
}

/// What the trampolines find through CVODE's user data during one call.
struct Lent<'a> {
    functions: &'static Sundials,
    equations: &'a mut dyn Equations,
    n: usize,
    nz: usize,
    /// Why the equations failed, if they did.
    failure: Option<String>,
}

/// A CVODE solver over `n` states and `nz` event indicators; freed on drop.
pub(crate) struct Cvode {
    functions: &'static Sundials,
    context: Context,
    memory: *mut c_void,
    y: Vector,
    tolerance: Vector,
    matrix: *mut c_void,
    linear: *mut c_void,
    nonlinear: *mut c_void,
    n: usize,
    nz: usize,
    /// CVODE's last error message (it would print it on stderr otherwise).
    message: Box<RefCell<String>>,
}

// SAFETY: the solver's memory is used only through `&mut self`, from one thread at a time.
unsafe impl Send for Cvode {}

impl Cvode {
    /// A solver at `t0` from `x0`, with relative tolerance `rtol` and absolute tolerances `atol`
    /// (one per state), stepping at most `max_step` at a time.
    pub fn new(
        method: Method,
        t0: f64,
        x0: &[f64],
        nz: usize,
        rtol: f64,
        atol: &[f64],
    ) -> Result<Cvode, String> {
        let functions = sundials()?;
        let n = x0.len();
        let mut solver = Cvode {
            functions,
            context: std::ptr::null_mut(),
            memory: std::ptr::null_mut(),
            y: std::ptr::null_mut(),
            tolerance: std::ptr::null_mut(),
            matrix: std::ptr::null_mut(),
            linear: std::ptr::null_mut(),
            nonlinear: std::ptr::null_mut(),
            n,
            nz,
            message: Box::default(),
        };
        let f = functions;
        // SAFETY: each call gets the live objects made before it (Drop frees what was made).
        unsafe {
            let created = (f.context_create)(std::ptr::null_mut(), &mut solver.context);
            solver.ok("SUNContext_Create", created)?;
            solver.y = solver.made("N_VNew_Serial", (f.new_serial)(n as Index, solver.context))?;
            solver.tolerance = solver.made("N_VNew_Serial", (f.new_serial)(n as Index, solver.context))?;
            let (y, tolerance) = (solver.y, solver.tolerance);
            solver.vector(y).copy_from_slice(x0);
            solver.vector(tolerance).copy_from_slice(atol);
            let lmm = if method == Method::Bdf { CV_BDF } else { CV_ADAMS };
            solver.memory = solver.made("CVodeCreate", (f.create)(lmm, solver.context))?;
            let message = &*solver.message as *const RefCell<String> as *mut c_void;
            solver.ok(
                "CVodeSetErrHandlerFn",
                (f.set_error_handler)(solver.memory, keep_message, message),
            )?;
            solver.ok("CVodeInit", (f.init)(solver.memory, rhs, t0, solver.y))?;
            solver.ok(
                "CVodeSVtolerances",
                (f.tolerances)(solver.memory, rtol, solver.tolerance),
            )?;
            if nz > 0 {
                solver.ok("CVodeRootInit", (f.root_init)(solver.memory, nz as c_int, roots))?;
                solver.ok(
                    "CVodeSetNoInactiveRootWarn",
                    (f.no_inactive_root_warning)(solver.memory),
                )?;
            }
            match method {
                Method::Bdf => {
                    solver.matrix = solver.made(
                        "SUNDenseMatrix",
                        (f.dense_matrix)(n as Index, n as Index, solver.context),
                    )?;
                    solver.linear = solver.made(
                        "SUNLinSol_Dense",
                        (f.dense_solver)(solver.y, solver.matrix, solver.context),
                    )?;
                    solver.ok(
                        "CVodeSetLinearSolver",
                        (f.set_linear_solver)(solver.memory, solver.linear, solver.matrix),
                    )?;
                }
                Method::Adams => {
                    solver.nonlinear = solver.made(
                        "SUNNonlinSol_FixedPoint",
                        (f.fixed_point)(solver.y, 0, solver.context),
                    )?;
                    solver.ok(
                        "CVodeSetNonlinearSolver",
                        (f.set_nonlinear_solver)(solver.memory, solver.nonlinear),
                    )?;
                }
            }
            // The bound on work is per call, and each call is one step.
            solver.ok("CVodeSetMaxNumSteps", (f.set_max_steps)(solver.memory, 100_000))?;
        }
        Ok(solver)
    }

    /// A vector's values, to write.
    fn vector(&mut self, v: Vector) -> &mut [f64] {
        // SAFETY: `v` is one of this solver's serial vectors of length n, owned until drop;
        // `&mut self` keeps any other view of it from being alive.
        unsafe { std::slice::from_raw_parts_mut((self.functions.data)(v), self.n) }
    }

    /// The state where the last call ended.
    pub fn state(&self) -> &[f64] {
        // SAFETY: `y` is this solver's serial vector of length n; `&self` keeps it unchanged.
        unsafe { std::slice::from_raw_parts((self.functions.data)(self.y), self.n) }
    }

    /// Starts again at `t0` from `x0` (after an event, or inputs that changed).
    pub fn restart(&mut self, t0: f64, x0: &[f64]) -> Result<(), String> {
        let y = self.y;
        self.vector(y).copy_from_slice(x0);
        // SAFETY: the memory and vector are live.
        let flag = unsafe { (self.functions.reinit)(self.memory, t0, self.y) };
        self.ok("CVodeReInit", flag)
    }

    /// New absolute tolerances (the nominals changed).
    pub fn set_tolerances(&mut self, rtol: f64, atol: &[f64]) -> Result<(), String> {
        let tolerance = self.tolerance;
        self.vector(tolerance).copy_from_slice(atol);
        // SAFETY: the memory and vector are live.
        let flag = unsafe { (self.functions.tolerances)(self.memory, rtol, self.tolerance) };
        self.ok("CVodeSVtolerances", flag)
    }

    /// Limits the step size (the communication step, so that no event is stepped over).
    pub fn set_max_step(&mut self, h: f64) -> Result<(), String> {
        // SAFETY: the memory is live.
        let flag = unsafe { (self.functions.set_max_step)(self.memory, h) };
        self.ok("CVodeSetMaxStep", flag)
    }

    /// One internal step towards `stop`, never past it; the equations are lent for the call.
    pub fn step(&mut self, equations: &mut dyn Equations, stop: f64) -> Result<Reached, String> {
        let mut lent = Lent {
            functions: self.functions,
            equations,
            n: self.n,
            nz: self.nz,
            failure: None,
        };
        let mut t = 0.0;
        let f = self.functions;
        // SAFETY: `lent` outlives the call, which is the only time CVODE reads the user data.
        let flag = unsafe {
            (f.set_stop_time)(self.memory, stop);
            (f.set_user_data)(self.memory, &mut lent as *mut Lent<'_> as *mut c_void);
            let flag = (f.solve)(self.memory, stop, self.y, &mut t, CV_ONE_STEP);
            (f.set_user_data)(self.memory, std::ptr::null_mut());
            flag
        };
        if let Some(failure) = lent.failure {
            return Err(failure);
        }
        match flag {
            CV_ROOT_RETURN => Ok(Reached::Root(t)),
            CV_TSTOP_RETURN => Ok(Reached::Stop(t)),
            0.. => Ok(Reached::Step(t)),
            _ => Err(self.failed("CVode", flag)),
        }
    }

    fn ok(&self, function: &str, flag: c_int) -> Result<(), String> {
        if flag >= 0 {
            Ok(())
        } else {
            Err(self.failed(function, flag))
        }
    }

    fn made(&self, function: &str, made: *mut c_void) -> Result<*mut c_void, String> {
        if made.is_null() {
            Err(format!("CVODE: {function} failed (out of memory?)"))
        } else {
            Ok(made)
        }
    }

    #[cold]
    fn failed(&self, function: &str, flag: c_int) -> String {
        // SAFETY: CVodeGetReturnFlagName returns a new malloc'ed string for any flag; it is
        // leaked (a few bytes, once per failed run).
        let name = unsafe { (self.functions.flag_name)(c_long::from(flag)) };
        let name = if name.is_null() {
            flag.to_string()
        } else {
            // SAFETY: non-NULL, NUL-terminated.
            unsafe { CStr::from_ptr(name) }.to_string_lossy().into_owned()
        };
        let message = self.message.borrow();
        if message.is_empty() {
            format!("CVODE: {function} returned {name}")
        } else {
            format!("CVODE: {function} returned {name}: {}", message.trim())
        }
    }
}

impl Drop for Cvode {
    fn drop(&mut self) {
        let f = self.functions;
        // SAFETY: each object is live or NULL, and freed once, the solver before what it uses.
        unsafe {
            if !self.memory.is_null() {
                (f.free)(&mut self.memory);
            }
            if !self.linear.is_null() {
                (f.solver_free)(self.linear);
            }
            if !self.nonlinear.is_null() {
                (f.nonlinear_free)(self.nonlinear);
            }
            if !self.matrix.is_null() {
                (f.matrix_destroy)(self.matrix);
            }
            for v in [self.y, self.tolerance] {
                if !v.is_null() {
                    (f.destroy)(v);
                }
            }
            if !self.context.is_null() {
                (f.context_free)(&mut self.context);
            }
        }
    }
}

/// The equations' values, or a failure kept for the caller: CVODE is told to stop (-1).
fn lend(data: *mut c_void, t: f64, y: Vector, out: *mut f64, derivatives: bool) -> c_int {
    // A panic must not unwind into CVODE's C frames.
    catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: during a `step` call the user data is that call's `Lent`.
        let Some(lent) = (unsafe { (data as *mut Lent<'_>).as_mut() }) else {
            return -1;
        };
        // SAFETY: `y` is a serial vector of n states; `out` holds n (derivatives) or nz values.
        let x = unsafe { std::slice::from_raw_parts((lent.functions.data)(y), lent.n) };
        let len = if derivatives { lent.n } else { lent.nz };
        // SAFETY: as above; CVODE does not alias `out` with `y`.
        let out = unsafe { std::slice::from_raw_parts_mut(out, len) };
        let result = if derivatives {
            lent.equations.derivatives(t, x, out)
        } else {
            lent.equations.indicators(t, x, out)
        };
        match result {
            Ok(()) => 0,
            Err(why) => {
                lent.failure.get_or_insert(why);
                -1
            }
        }
    }))
    .unwrap_or(-1)
}

unsafe extern "C" fn rhs(t: f64, y: Vector, dy: Vector, data: *mut c_void) -> c_int {
    // The derivative vector's data, found through the functions the user data carries.
    // SAFETY: during a `step` call the user data is that call's `Lent`.
    let Some(lent) = (unsafe { (data as *mut Lent<'_>).as_ref() }) else {
        return -1;
    };
    // SAFETY: `dy` is a live serial vector.
    let out = unsafe { (lent.functions.data)(dy) };
    lend(data, t, y, out, true)
}

unsafe extern "C" fn roots(t: f64, y: Vector, g: *mut f64, data: *mut c_void) -> c_int {
    lend(data, t, y, g, false)
}

unsafe extern "C" fn keep_message(
    _code: c_int,
    module: *const c_char,
    function: *const c_char,
    message: *const c_char,
    data: *mut c_void,
) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let text = |p: *const c_char| crate::instance::text(p).unwrap_or_default();
        // SAFETY: the data is the solver's boxed message cell, alive as long as the solver.
        if let Some(cell) = unsafe { (data as *const RefCell<String>).as_ref() } {
            *cell.borrow_mut() = format!("{} ({} in {})", text(message), text(function), text(module));
        }
    }));
}
