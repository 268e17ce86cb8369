//! A component's FMU instance as the master drives it: in this process, isolated in a worker
//! process so that its crash or hang cannot take the master down, or a [`CustomSlave`]
//! written in Rust.

use std::sync::Arc;

use fmi_import::{Error, ErrorKind, Fmu, Instance, Result, Status};

use crate::isolate::{Isolation, Link, Proxy, Workers};

/// A component implemented in Rust instead of by its FMU's binary (a test double, or a model
/// run without packaging it): the FMI 2.0 calls the master makes, with their FMI meaning. Its
/// variables are still those of its model description.
pub trait CustomSlave: Send {
    /// `fmi2SetupExperiment` without a tolerance.
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<()>;
    /// `fmi2EnterInitializationMode`.
    fn enter_initialization_mode(&mut self) -> Result<()> {
        Ok(())
    }
    /// `fmi2ExitInitializationMode`.
    fn exit_initialization_mode(&mut self) -> Result<()> {
        Ok(())
    }
    /// `fmi2GetReal`.
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()>;
    /// `fmi2SetReal`.
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()>;
    /// `fmi2GetInteger` (none by default).
    fn get_integer(&mut self, vrs: &[u32], _out: &mut [i32]) -> Result<()> {
        no_variables("fmi2GetInteger", vrs)
    }
    /// `fmi2SetInteger` (none by default).
    fn set_integer(&mut self, vrs: &[u32], _values: &[i32]) -> Result<()> {
        no_variables("fmi2SetInteger", vrs)
    }
    /// `fmi2GetBoolean` (none by default).
    fn get_boolean(&mut self, vrs: &[u32], _out: &mut [bool]) -> Result<()> {
        no_variables("fmi2GetBoolean", vrs)
    }
    /// `fmi2SetBoolean` (none by default).
    fn set_boolean(&mut self, vrs: &[u32], _values: &[bool]) -> Result<()> {
        no_variables("fmi2SetBoolean", vrs)
    }
    /// `fmi2GetString` (none by default).
    fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>> {
        no_variables("fmi2GetString", vrs).map(|()| Vec::new())
    }
    /// `fmi2SetString` (none by default).
    fn set_string(&mut self, vrs: &[u32], _values: &[&str]) -> Result<()> {
        no_variables("fmi2SetString", vrs)
    }
    /// `fmi2DoStep`.
    fn do_step(&mut self, t: f64, h: f64) -> Result<()>;
    /// `fmi2GetRealStatus` (Discard by default: no such status).
    fn get_real_status(&mut self, _kind: i32) -> Result<f64> {
        Err(Error::new(
            ErrorKind::Call(Status::Discard),
            "fmi2GetRealStatus: no such status",
        ))
    }
    /// `fmi2GetBooleanStatus` (Discard by default: no such status).
    fn get_boolean_status(&mut self, _kind: i32) -> Result<bool> {
        Err(Error::new(
            ErrorKind::Call(Status::Discard),
            "fmi2GetBooleanStatus: no such status",
        ))
    }
}

/// What a [`CustomSlave`] without variables of a type answers.
fn no_variables(function: &str, vrs: &[u32]) -> Result<()> {
    match vrs.first() {
        None => Ok(()),
        Some(vr) => Err(Error::new(
            ErrorKind::Call(Status::Error),
            format!("{function}: no variable has value reference {vr}"),
        )),
    }
}

/// What a step started or finished in two halves answers for an instance that is not isolated.
fn not_isolated(call: &str) -> Error {
    Error::new(
        ErrorKind::Usage,
        format!("{call}: only an isolated instance steps in two halves; call do_step"),
    )
}

/// Makes a [`CustomSlave`] for a component, given its name.
pub type CustomFactory = Arc<dyn Fn(&str) -> Box<dyn CustomSlave> + Send + Sync>;

/// One instance, wherever it runs.
// A plain tag, tested in one comparison on every call (a niche in the variants' fields took
// arithmetic to decode: with `fmi_import::Instance`'s, 2 % of the paper case's instructions).
#[repr(u8)]
pub enum Slave {
    /// Loaded in the master's process: the fast path.
    Local(Instance),
    /// In a `cosim worker` child process.
    Isolated(Box<Proxy>),
    /// Written in Rust by the library's user.
    Custom(Box<dyn CustomSlave>),
}

macro_rules! forward {
    ($self:ident, $method:ident($($arg:expr),*)) => {
        match $self {
            Slave::Local(i) => i.$method($($arg),*).map(drop),
            Slave::Isolated(p) => p.$method($($arg),*),
            Slave::Custom(c) => c.$method($($arg),*),
        }
    };
}

impl Slave {
    /// `fmi2Instantiate` of `fmu` as `name`, isolated if `isolation` says so (in the worker of
    /// its group among `workers`, if it has one), or the custom slave `custom` makes.
    pub fn instantiate(
        fmu: &Fmu,
        name: &str,
        isolation: &Isolation,
        workers: &mut Workers,
        custom: Option<&CustomFactory>,
    ) -> Result<Slave> {
        if let Some(make) = custom {
            Ok(Slave::Custom(make(name)))
        } else if isolation.applies_to(name) {
            Proxy::spawn(fmu, name, isolation, workers).map(|p| Slave::Isolated(Box::new(p)))
        } else {
            fmu.instantiate(name, false).map(Slave::Local)
        }
    }

    /// The worker process it runs in, as an identity shared by the members of one group
    /// (`None` in this process).
    pub fn worker(&self) -> Option<usize> {
        match self {
            Slave::Isolated(p) => Some(p.worker_id()),
            Slave::Local(_) | Slave::Custom(_) => None,
        }
    }

    /// Its index among its worker's instances (`None` in this process).
    pub fn worker_index(&self) -> Option<u32> {
        match self {
            Slave::Isolated(p) => Some(p.index()),
            Slave::Local(_) | Slave::Custom(_) => None,
        }
    }

    /// `fmi2SetReal` of an isolated instance, with the values `links` name read in its worker
    /// from the other instances there.
    pub fn set_real_linked(&mut self, vrs: &[u32], values: &[f64], links: &[Link]) -> Result<()> {
        match self {
            Slave::Isolated(p) => p.set_real_linked(vrs, values, links),
            Slave::Local(_) | Slave::Custom(_) => Err(not_isolated("set_real_linked")),
        }
    }

    /// `fmi2SetupExperiment` without a tolerance.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<()> {
        match self {
            Slave::Local(i) => i.setup_experiment(None, start, stop).map(drop),
            Slave::Isolated(p) => p.setup_experiment(start, stop),
            Slave::Custom(c) => c.setup_experiment(start, stop),
        }
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Result<()> {
        forward!(self, enter_initialization_mode())
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Result<()> {
        forward!(self, exit_initialization_mode())
    }

    /// `fmi2GetReal`.
    #[inline(always)]
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        forward!(self, get_real(vrs, out))
    }

    /// `fmi2SetReal`.
    #[inline(always)]
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        forward!(self, set_real(vrs, values))
    }

    /// `fmi2GetInteger`.
    #[inline]
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<()> {
        forward!(self, get_integer(vrs, out))
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        forward!(self, set_integer(vrs, values))
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<()> {
        forward!(self, get_boolean(vrs, out))
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<()> {
        forward!(self, set_boolean(vrs, values))
    }

    /// `fmi2GetString`.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>> {
        match self {
            Slave::Local(i) => i.get_string(vrs),
            Slave::Isolated(p) => p.get_string(vrs),
            Slave::Custom(c) => c.get_string(vrs),
        }
    }

    /// `fmi2SetString`.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<()> {
        forward!(self, set_string(vrs, values))
    }

    /// `fmi2DoStep` (with `noSetFMUStatePriorToCurrentPoint` false).
    #[inline(always)]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        match self {
            Slave::Local(i) => i.do_step(t, h, false).map(drop),
            Slave::Isolated(p) => p.do_step(t, h),
            Slave::Custom(c) => c.do_step(t, h),
        }
    }

    /// Starts `fmi2DoStep` of an isolated instance, to cross with its group's other steps
    /// (see [`Proxy::start_step`]); an instance in this process steps with [`Slave::do_step`].
    pub fn start_step(&mut self, t: f64, h: f64) -> Result<()> {
        match self {
            Slave::Isolated(p) => p.start_step(t, h),
            Slave::Local(_) | Slave::Custom(_) => Err(not_isolated("start_step")),
        }
    }

    /// The outcome of the step [`Slave::start_step`] started.
    pub fn finish_step(&mut self) -> Result<()> {
        match self {
            Slave::Isolated(p) => p.finish_step(),
            Slave::Local(_) | Slave::Custom(_) => Err(not_isolated("finish_step")),
        }
    }

    /// `fmi2GetRealStatus`.
    pub fn get_real_status(&mut self, kind: i32) -> Result<f64> {
        match self {
            Slave::Local(i) => i.get_real_status(kind),
            Slave::Isolated(p) => p.get_real_status(kind),
            Slave::Custom(c) => c.get_real_status(kind),
        }
    }

    /// `fmi2GetBooleanStatus`.
    pub fn get_boolean_status(&mut self, kind: i32) -> Result<bool> {
        match self {
            Slave::Local(i) => i.get_boolean_status(kind),
            Slave::Isolated(p) => p.get_boolean_status(kind),
            Slave::Custom(c) => c.get_boolean_status(kind),
        }
    }
}
