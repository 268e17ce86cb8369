//! The co-simulation master: a fixed communication step that reproduces the sampled-data loop.
//!
//! Within a step, components are visited in the order that input-dependent outputs require
//! (FMI 2.0 `ModelStructure`): the consumer of an input-dependent output reads it after its
//! producer has stepped, because under the contract's stepping convention that output, read
//! after `doStep(t_k, h)`, is the value at `t_k`; every other connection carries the value
//! from the end of the previous step, which is also the value at `t_k`. No output is ever read
//! between setting an input and the next step. `--jacobi` instead reproduces FMPy's
//! `simulate_ssp`: all components step on the previous step's outputs, in SSD order.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use fmi_import::description::{Causality, ModelDescription, Type};
use fmi_import::{Fmu, Instance};

use crate::ssp::{Connection, Parameter, System, Value};

/// How to run a system.
#[derive(Clone)]
pub struct Options {
    /// Communication step.
    pub step: f64,
    /// Start and stop time.
    pub start: f64,
    pub stop: f64,
    /// FMPy's Jacobi stepping instead of the ordered one.
    pub jacobi: bool,
    /// Applied after the system's own bindings, in order.
    pub parameters: Vec<Parameter>,
    /// How FMUs are opened.
    pub import: fmi_import::Options,
    /// Components whose outputs are known not to depend on their inputs at the same instant,
    /// whatever their ModelStructure says (pythonfmu, for one, declares no dependencies).
    pub no_feedthrough: Vec<String>,
}

/// The results of a run: one row per communication point, and why it stopped early if it did.
#[derive(Debug, Clone, Default)]
pub struct Run {
    /// `time`, then `component.variable` for every output of every component.
    pub columns: Vec<String>,
    /// `[t, outputs...]` per row.
    pub rows: Vec<Vec<f64>>,
    /// The error that stopped the run, if it stopped before the stop time.
    pub stopped_by: Option<String>,
}

/// Where an input takes its value from.
#[derive(Debug, Clone, Copy)]
enum Source {
    /// An input-dependent output, read after its producer stepped in this step.
    Fresh(usize),
    /// Any other output: its value from the end of the previous step.
    Previous(usize),
    /// A declared but unconnected connector (Jacobi mode sets it to 0.0, as FMPy does).
    Zero,
}

struct Unit {
    instance: Instance,
    output_vrs: Vec<u32>,
    /// First slot of this unit's outputs in the value vectors.
    first_slot: usize,
    input_vrs: Vec<u32>,
    input_sources: Vec<Source>,
    /// Where each input is read in `Master::values` while stepping (the sources resolved).
    input_index: Vec<usize>,
    inputs: Vec<f64>,
}

/// A system ready to step.
pub struct Master {
    units: Vec<Unit>,
    columns: Vec<String>,
    /// The output slots that depend on inputs (reported at the step's start).
    dependent_slots: Vec<usize>,
    /// The outputs at the end of the previous step (`[..slots]`), those of this step
    /// (`[slots..2 slots]`), and a constant 0.0 (`[2 slots]`) for unconnected connectors.
    values: Vec<f64>,
    slots: usize,
    options: Options,
}

fn describe(unit: &str, variable: &str) -> String {
    format!("{unit}.{variable}")
}

/// Whether `name` (an output of `md`) depends on inputs: an absent `dependencies` attribute, or
/// an output missing from `ModelStructure`, counts as depending on all of them.
fn depends_on_inputs(md: &ModelDescription, name: &str) -> bool {
    let Some(index) = md.variables.iter().position(|v| v.name == name) else {
        return true;
    };
    match md.outputs.iter().find(|u| u.index == index + 1) {
        None => true,
        Some(unknown) => unknown.dependencies.as_ref().is_none_or(|d| {
            d.iter().any(|&i| {
                md.variables
                    .get(i - 1)
                    .is_some_and(|v| v.causality == Causality::Input)
            })
        }),
    }
}

fn set_parameter(instance: &mut Instance, md: &ModelDescription, p: &Parameter) -> Result<(), String> {
    let name = describe(&p.component, &p.variable);
    let v = md.variable(&p.variable).ok_or_else(|| {
        format!(
            "parameter {name}: component `{}` has no variable `{}`",
            p.component, p.variable
        )
    })?;
    let vr = [v.value_reference];
    let mismatch = || {
        format!(
            "parameter {name}: {:?} does not fit a {:?} variable",
            p.value, v.kind
        )
    };
    let result = match (v.kind, &p.value) {
        (Type::Real, Value::Real(x)) => instance.set_real(&vr, &[*x]),
        (Type::Real, Value::Integer(i)) => instance.set_real(&vr, &[f64::from(*i)]),
        (Type::Integer | Type::Enumeration, Value::Integer(i)) => instance.set_integer(&vr, &[*i]),
        (Type::Integer | Type::Enumeration, Value::Real(x)) if x.fract() == 0.0 && x.abs() < 2e9 => {
            instance.set_integer(&vr, &[*x as i32])
        }
        (Type::Boolean, Value::Boolean(b)) => instance.set_boolean(&vr, &[*b]),
        (Type::String, Value::String(s)) => instance.set_string(&vr, &[s.as_str()]),
        _ => return Err(mismatch()),
    };
    result.map(|_| ()).map_err(|e| format!("parameter {name}: {e}"))
}

/// Checks that `p` names a parameter of one of the system's components (its FMU's
/// description is read; nothing is instantiated).
pub fn check_parameter(system: &System, p: &Parameter, import: &fmi_import::Options) -> Result<(), String> {
    let component = system
        .components
        .iter()
        .find(|c| c.name == p.component)
        .ok_or_else(|| {
            let names: Vec<&str> = system.components.iter().map(|c| c.name.as_str()).collect();
            format!(
                "parameter {}: there is no component `{}` (components: {})",
                describe(&p.component, &p.variable),
                p.component,
                names.join(", ")
            )
        })?;
    let fmu = Fmu::open(&component.source, import).map_err(|e| e.to_string())?;
    match fmu.description().variable(&p.variable) {
        Some(v) if matches!(v.causality, Causality::Parameter | Causality::Input) => Ok(()),
        Some(v) => Err(format!(
            "{} is {}, not a parameter",
            describe(&p.component, &p.variable),
            v.causality.as_str()
        )),
        None => Err(format!(
            "parameter {}: component `{}` has no variable `{}`",
            describe(&p.component, &p.variable),
            p.component,
            p.variable
        )),
    }
}

/// The order in which units must step so that every input-dependent output is read after its
/// producer stepped; an algebraic loop is reported with the connections that close it.
fn step_order(names: &[String], feedthrough: &[(usize, usize, String)]) -> Result<Vec<usize>, String> {
    let n = names.len();
    let mut indegree = vec![0usize; n];
    for (_, to, _) in feedthrough {
        indegree[*to] += 1;
    }
    let mut order = Vec::with_capacity(n);
    let mut ready: Vec<usize> = (0..n).filter(|&i| indegree[i] == 0).rev().collect();
    while let Some(i) = ready.pop() {
        order.push(i);
        let mut freed = Vec::new();
        for (from, to, _) in feedthrough {
            if *from == i {
                indegree[*to] -= 1;
                if indegree[*to] == 0 {
                    freed.push(*to);
                }
            }
        }
        freed.sort_unstable_by(|a, b| b.cmp(a));
        ready.extend(freed);
        ready.sort_unstable_by(|a, b| b.cmp(a));
    }
    if order.len() == n {
        return Ok(order);
    }
    let stuck: Vec<usize> = (0..n).filter(|i| !order.contains(i)).collect();
    let links: Vec<&str> = feedthrough
        .iter()
        .filter(|(a, b, _)| stuck.contains(a) && stuck.contains(b))
        .map(|(_, _, text)| text.as_str())
        .collect();
    Err(format!(
        "algebraic loop: {} feed inputs through to outputs in a cycle ({}); break it with a component whose output does not depend on its inputs, or use --jacobi",
        stuck
            .iter()
            .map(|&i| names[i].as_str())
            .collect::<Vec<_>>()
            .join(", "),
        links.join("; ")
    ))
}

impl Master {
    /// Opens every FMU, checks the connections, applies the parameters and initializes.
    pub fn new(system: &System, options: Options) -> Result<Master, String> {
        let mut fmus: HashMap<PathBuf, Arc<Fmu>> = HashMap::new();
        let mut opened = Vec::new();
        for component in &system.components {
            let fmu = match fmus.get(&component.source) {
                Some(fmu) => fmu.clone(),
                None => {
                    let fmu = Arc::new(
                        Fmu::open(&component.source, &options.import)
                            .map_err(|e| format!("component {}: {e}", component.name))?,
                    );
                    fmus.insert(component.source.clone(), fmu.clone());
                    fmu
                }
            };
            opened.push(fmu);
        }
        let index_of = |name: &str| system.components.iter().position(|c| c.name == name);
        if let Some(unknown) = options.no_feedthrough.iter().find(|n| index_of(n).is_none()) {
            return Err(format!("--no-feedthrough {unknown}: there is no such component"));
        }
        // Check each connection against the FMUs' variables.
        let mut driven: HashMap<(usize, String), &Connection> = HashMap::new();
        for c in &system.connections {
            let (from, to) = (
                index_of(&c.from.0).unwrap_or(usize::MAX),
                index_of(&c.to.0).unwrap_or(usize::MAX),
            );
            if from == usize::MAX || to == usize::MAX {
                return Err(format!(
                    "dangling connection {} -> {}",
                    describe(&c.from.0, &c.from.1),
                    describe(&c.to.0, &c.to.1)
                ));
            }
            let (src_md, dst_md) = (opened[from].description(), opened[to].description());
            let src = src_md.variable(&c.from.1).ok_or_else(|| {
                format!(
                    "connection from {}: the FMU of `{}` has no variable `{}`",
                    describe(&c.from.0, &c.from.1),
                    c.from.0,
                    c.from.1
                )
            })?;
            let dst = dst_md.variable(&c.to.1).ok_or_else(|| {
                format!(
                    "connection to {}: the FMU of `{}` has no variable `{}`",
                    describe(&c.to.0, &c.to.1),
                    c.to.0,
                    c.to.1
                )
            })?;
            if src.causality != Causality::Output {
                return Err(format!(
                    "causality mismatch: {} is {}, a connection must start at an output",
                    describe(&c.from.0, &c.from.1),
                    src.causality.as_str()
                ));
            }
            if dst.causality != Causality::Input {
                return Err(format!(
                    "causality mismatch: {} is {}, a connection must end at an input",
                    describe(&c.to.0, &c.to.1),
                    dst.causality.as_str()
                ));
            }
            if src.kind != dst.kind {
                return Err(format!(
                    "type mismatch: {} is {:?} but {} is {:?}",
                    describe(&c.from.0, &c.from.1),
                    src.kind,
                    describe(&c.to.0, &c.to.1),
                    dst.kind
                ));
            }
            if src.kind != Type::Real {
                return Err(format!(
                    "connection {} -> {}: only Real connections are supported",
                    describe(&c.from.0, &c.from.1),
                    describe(&c.to.0, &c.to.1)
                ));
            }
            if let Some(first) = driven.insert((to, c.to.1.clone()), c) {
                return Err(format!(
                    "input {} is driven twice: by {} and by {}",
                    describe(&c.to.0, &c.to.1),
                    describe(&first.from.0, &first.from.1),
                    describe(&c.from.0, &c.from.1)
                ));
            }
        }
        // Output slots: every output of every component, in SSD order.
        let mut columns = vec!["time".to_string()];
        let mut dependent = Vec::new();
        let mut slot_of: HashMap<(usize, String), usize> = HashMap::new();
        let mut first_slots = Vec::new();
        for (i, component) in system.components.iter().enumerate() {
            first_slots.push(dependent.len());
            let md = opened[i].description();
            for v in md
                .variables
                .iter()
                .filter(|v| v.causality == Causality::Output && v.kind == Type::Real)
            {
                slot_of.insert((i, v.name.clone()), dependent.len());
                columns.push(describe(&component.name, &v.name));
                dependent.push(
                    !options.no_feedthrough.contains(&component.name) && depends_on_inputs(md, &v.name),
                );
            }
        }
        let names: Vec<String> = system.components.iter().map(|c| c.name.clone()).collect();
        let mut feedthrough = Vec::new();
        for c in &system.connections {
            let (from, to) = (index_of(&c.from.0).unwrap_or(0), index_of(&c.to.0).unwrap_or(0));
            if dependent[slot_of[&(from, c.from.1.clone())]] {
                feedthrough.push((
                    from,
                    to,
                    format!(
                        "{} -> {}",
                        describe(&c.from.0, &c.from.1),
                        describe(&c.to.0, &c.to.1)
                    ),
                ));
            }
        }
        let order = if options.jacobi {
            (0..names.len()).collect()
        } else {
            step_order(&names, &feedthrough)?
        };
        // Instantiate and apply parameters: the system's bindings, then the caller's.
        let mut units_by_index: Vec<Option<Unit>> = Vec::new();
        for (i, component) in system.components.iter().enumerate() {
            let fmu = &opened[i];
            let md = fmu.description();
            let mut instance = fmu
                .instantiate(&component.name, false)
                .map_err(|e| e.to_string())?;
            let stop = (!options.jacobi).then_some(options.stop);
            instance
                .setup_experiment(None, options.start, stop)
                .map_err(|e| e.to_string())?;
            for p in system
                .parameters
                .iter()
                .chain(&options.parameters)
                .filter(|p| p.component == component.name)
            {
                set_parameter(&mut instance, md, p)?;
            }
            let output_vrs = md
                .variables
                .iter()
                .filter(|v| v.causality == Causality::Output && v.kind == Type::Real)
                .map(|v| v.value_reference)
                .collect();
            let mut input_vrs = Vec::new();
            let mut input_sources = Vec::new();
            for c in system.connections.iter().filter(|c| c.to.0 == component.name) {
                let from = index_of(&c.from.0).unwrap_or(0);
                let slot = slot_of[&(from, c.from.1.clone())];
                input_vrs.push(md.variable(&c.to.1).map(|v| v.value_reference).unwrap_or(0));
                input_sources.push(if dependent[slot] && !options.jacobi {
                    Source::Fresh(slot)
                } else {
                    Source::Previous(slot)
                });
            }
            if options.jacobi {
                for (name, kind) in &component.connectors {
                    let connected = system
                        .connections
                        .iter()
                        .any(|c| c.to.0 == component.name && &c.to.1 == name);
                    if kind == "input"
                        && !connected
                        && let Some(v) = md.variable(name)
                    {
                        input_vrs.push(v.value_reference);
                        input_sources.push(Source::Zero);
                    }
                }
            }
            let inputs = vec![0.0; input_vrs.len()];
            let slots = dependent.len();
            let input_index = input_sources
                .iter()
                .map(|source| match *source {
                    Source::Previous(s) => s,
                    Source::Fresh(s) => slots + s,
                    Source::Zero => 2 * slots,
                })
                .collect();
            units_by_index.push(Some(Unit {
                instance,
                output_vrs,
                first_slot: first_slots[i],
                input_vrs,
                input_sources,
                input_index,
                inputs,
            }));
        }
        let units: Vec<Unit> = order
            .iter()
            .map(|&i| units_by_index[i].take().expect("each index once"))
            .collect();
        let slots = dependent.len();
        let dependent_slots = (0..slots).filter(|&s| dependent[s]).collect();
        let mut master = Master {
            units,
            columns,
            dependent_slots,
            values: vec![0.0; 2 * slots + 1],
            slots,
            options,
        };
        master.initialize()?;
        Ok(master)
    }

    /// Initialization Mode. Ordered: each connected input gets its source's initial output,
    /// sweeping in step order once per component so chains settle. Jacobi: like FMPy, no
    /// values pass and every connector starts at 0.0.
    fn initialize(&mut self) -> Result<(), String> {
        for unit in &mut self.units {
            unit.instance
                .enter_initialization_mode()
                .map_err(|e| e.to_string())?;
        }
        if !self.options.jacobi {
            for _ in 0..self.units.len() {
                for unit in &mut self.units {
                    // Initial values pass through the current outputs: all read from `[slots..]`.
                    for (value, source) in unit.inputs.iter_mut().zip(&unit.input_sources) {
                        if let Source::Fresh(s) | Source::Previous(s) = source {
                            *value = self.values[self.slots + *s];
                        }
                    }
                    unit.instance
                        .set_real(&unit.input_vrs, &unit.inputs)
                        .map_err(|e| e.to_string())?;
                    let first = self.slots + unit.first_slot;
                    let outputs = &mut self.values[first..first + unit.output_vrs.len()];
                    unit.instance
                        .get_real(&unit.output_vrs, outputs)
                        .map_err(|e| e.to_string())?;
                }
            }
        }
        for unit in &mut self.units {
            unit.instance
                .exit_initialization_mode()
                .map_err(|e| e.to_string())?;
        }
        if !self.options.jacobi {
            for unit in &mut self.units {
                let outputs = &mut self.values[unit.first_slot..unit.first_slot + unit.output_vrs.len()];
                unit.instance
                    .get_real(&unit.output_vrs, outputs)
                    .map_err(|e| e.to_string())?;
            }
            self.values.copy_within(..self.slots, self.slots);
        }
        Ok(())
    }

    /// One communication step from `t`; writes the row for `t` (ordered) or, in Jacobi mode,
    /// FMPy's row: labelled `t`, holding the outputs after the step.
    pub fn step(&mut self, t: f64, row: &mut Vec<f64>) -> Result<(), String> {
        let h = self.options.step;
        let slots = self.slots;
        for unit in &mut self.units {
            for (value, &index) in unit.inputs.iter_mut().zip(&unit.input_index) {
                *value = self.values[index];
            }
            if !unit.input_vrs.is_empty() {
                unit.instance
                    .set_real(&unit.input_vrs, &unit.inputs)
                    .map_err(|e| format!("at t = {t}: {e}"))?;
            }
            unit.instance
                .do_step(t, h, false)
                .map_err(|e| format!("at t = {t}: {e}"))?;
            let first = slots + unit.first_slot;
            let outputs = &mut self.values[first..first + unit.output_vrs.len()];
            unit.instance
                .get_real(&unit.output_vrs, outputs)
                .map_err(|e| format!("at t = {t}: {e}"))?;
        }
        row.clear();
        row.push(t);
        if self.options.jacobi {
            row.extend_from_slice(&self.values[slots..2 * slots]);
        } else {
            // Values at t: the previous step's end, but input-dependent outputs from this step.
            row.extend_from_slice(&self.values[..slots]);
            for &slot in &self.dependent_slots {
                row[1 + slot] = self.values[slots + slot];
            }
        }
        self.values.copy_within(slots..2 * slots, 0);
        Ok(())
    }

    /// Runs to the stop time; `progress(done, total)` is called now and then. A failing step
    /// ends the run cleanly with the rows computed so far.
    pub fn run(&mut self, mut progress: impl FnMut(usize, usize)) -> Run {
        let Options {
            start,
            stop,
            step,
            jacobi,
            ..
        } = self.options;
        let total = if jacobi {
            ((stop - start) / step).ceil() as usize
        } else {
            ((stop - start) / step + 1e-9).floor() as usize
        };
        let mut run = Run {
            columns: self.columns.clone(),
            rows: Vec::with_capacity(total + 1),
            stopped_by: None,
        };
        let mut row = Vec::with_capacity(self.columns.len());
        let mut t = start;
        let mut k = 0usize;
        loop {
            // FMPy adds the step to a running sum; the ordered master counts steps exactly.
            let time = if jacobi { t } else { start + k as f64 * step };
            if (jacobi && time >= stop) || (!jacobi && k >= total) {
                break;
            }
            if let Err(e) = self.step(time, &mut row) {
                run.stopped_by = Some(e);
                break;
            }
            run.rows.push(row.clone());
            k += 1;
            t += step;
            if k.is_multiple_of(1000) {
                progress(k, total);
            }
        }
        progress(k, total);
        run
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("c{i}")).collect()
    }

    #[test]
    fn producers_of_input_dependent_outputs_step_first() {
        // c2 -> c0 -> c1 by feedthrough: c2, c0, c1, with c3 free (kept in SSD order).
        let links = vec![(2, 0, "a".into()), (0, 1, "b".into())];
        assert_eq!(step_order(&names(4), &links).unwrap(), vec![2, 0, 1, 3]);
    }

    #[test]
    fn a_feedthrough_cycle_is_an_algebraic_loop_named_by_its_connections() {
        let links = vec![
            (0, 1, "c0.y -> c1.u".into()),
            (1, 0, "c1.y -> c0.u".into()),
            (2, 0, "c2.y -> c0.v".into()),
        ];
        let err = step_order(&names(3), &links).unwrap_err();
        assert!(err.contains("algebraic loop") && err.contains("c0, c1"), "{err}");
        assert!(
            err.contains("c0.y -> c1.u") && err.contains("c1.y -> c0.u") && !err.contains("c2.y"),
            "{err}"
        );
    }
}
