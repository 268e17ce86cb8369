//! `cosim info`: what an FMU or an SSP system holds, read from its XML alone (no FMU binary is
//! ever loaded here).

use std::fmt::Write;
use std::path::Path;

use fmi_import::ModelDescription;
use fmi_import::description::OutputTiming;
use fmi_import::text::cap;

use crate::error::Result;
use crate::setup::{is_fmu, load};
use crate::ssp::System;

/// The name of an output timing, as `cosim info` lists components.
pub fn timing_name(timing: OutputTiming) -> &'static str {
    match timing {
        OutputTiming::StepEnd => "standard",
        OutputTiming::SampleInstant => "sampled",
    }
}

/// When `timing` says the outputs read after `fmi2DoStep(t, h)` hold their values.
pub fn timing_words(timing: OutputTiming) -> &'static str {
    match timing {
        OutputTiming::StepEnd => "every output at t + h (FMI 2.0 section 4.1, Table 2; FMI 3.0 likewise)",
        OutputTiming::SampleInstant => {
            "outputs that depend on an input at the sample instant t, the others at t + h (the sampled-data convention, declared in its annotations)"
        }
    }
}

/// The interfaces an FMU has, as `cosim info` lists components: `CS`, `ME` or `CS+ME`.
pub fn interfaces_name(md: &ModelDescription) -> &'static str {
    match (md.co_simulation.is_some(), md.model_exchange.is_some()) {
        (true, true) => "CS+ME",
        (true, false) => "CS",
        (false, true) => "ME",
        (false, false) => "none",
    }
}

fn describe_fmu(md: &ModelDescription, out: &mut String) {
    let cs = md.co_simulation.clone().unwrap_or_default();
    let me = md.model_exchange.as_ref();
    let _ = writeln!(
        out,
        "{} (FMI {}, GUID {})",
        cap(&md.model_name),
        cap(&md.fmi_version),
        cap(&md.guid)
    );
    let fmi3 = md.fmi3.as_deref();
    let step = if fmi3.is_some() {
        "fmi3DoStep"
    } else {
        "fmi2DoStep"
    };
    let binary = |id: &str| fmi_import::binary_entry(fmi3.is_some(), id);
    let interfaces = match (md.co_simulation.is_some(), me) {
        (true, Some(_)) => {
            "Co-Simulation and Model Exchange (run as Co-Simulation; --interface me integrates it with CVODE)"
        }
        (true, None) => "Co-Simulation",
        (false, Some(_)) => "Model Exchange (integrated with CVODE: --solver, --rtol, --atol)",
        (false, None) => "none (neither <CoSimulation> nor <ModelExchange>)",
    };
    let _ = writeln!(out, "interfaces: {interfaces}");
    if let Some(me) = me {
        let _ = writeln!(
            out,
            "model exchange: {} continuous states, {} event indicators, binary {}{}",
            md.derivatives.len(),
            md.event_indicators,
            binary(&me.model_identifier),
            if me.completed_integrator_step_not_needed {
                ", fmi2CompletedIntegratorStep not needed"
            } else {
                ""
            }
        );
    }
    if md.co_simulation.is_some() {
        let _ = writeln!(out, "binary: {}", binary(&cs.model_identifier));
    }
    if fmi3.is_some() {
        let event_mode = if md.uses_event_mode() {
            "Event Mode at every communication point (it has Event Mode and direct feedthrough: its input-dependent outputs are read there, at the sample instant)"
        } else {
            "without Event Mode"
        };
        let _ = writeln!(
            out,
            "FMI 3.0: arrays are listed by element (name[i], name[i,j]); run {event_mode}, without early return or intermediate updates"
        );
    }
    let yes = |b: bool| if b { "yes" } else { "no" };
    if md.co_simulation.is_some() {
        let _ = writeln!(
            out,
            "capabilities: variable step {}, get/set state {}, serialize state {}",
            yes(cs.can_handle_variable_communication_step_size),
            yes(cs.can_get_and_set_fmu_state),
            yes(cs.can_serialize_fmu_state)
        );
    }
    for w in &md.warnings {
        let _ = writeln!(out, "warning: modelDescription.xml {w}");
    }
    if let Some(e) = md.default_experiment {
        let show = |x: Option<f64>| x.map_or("-".to_string(), |v| v.to_string());
        let _ = writeln!(
            out,
            "default experiment: start {}, stop {}, step {}",
            show(e.start_time),
            show(e.stop_time),
            show(e.step_size)
        );
    }
    let _ = writeln!(
        out,
        "outputs after {step}(t, h): {}: {}",
        timing_name(md.output_timing),
        timing_words(md.output_timing)
    );
    let _ = writeln!(
        out,
        "{:<16} {:<12} {:<11} {:<11} {:<8} {:<6} depends on",
        "variable", "causality", "variability", "type", "start", "unit"
    );
    let dependencies: std::collections::HashMap<usize, &Option<Vec<usize>>> =
        md.outputs.iter().map(|u| (u.index, &u.dependencies)).collect();
    for (i, v) in md.variables.iter().enumerate() {
        let deps = dependencies.get(&(i + 1)).map(|d| match d {
            None if md.has_inputs() => "all inputs".to_string(),
            None => "no input".to_string(),
            Some(d) if d.is_empty() => "no input".to_string(),
            Some(d) => d
                .iter()
                .filter_map(|&j| md.variables.get(j.wrapping_sub(1)))
                .map(|v| cap(&v.name))
                .collect::<Vec<_>>()
                .join(" "),
        });
        let _ = writeln!(
            out,
            "{:<16} {:<12} {:<11} {:<11} {:<8} {:<6} {}",
            cap(&v.name),
            v.causality.as_str(),
            v.variability.as_str(),
            fmi3.and_then(|e| e.get(i))
                .map_or(v.kind.as_str(), |e| e.kind.name()),
            cap(v.start.as_deref().unwrap_or("")),
            cap(v.unit.as_deref().unwrap_or("")),
            deps.unwrap_or_default()
        );
    }
}

fn describe_system(system: &System, out: &mut String) {
    let _ = writeln!(
        out,
        "system {}: {} components, {} connections",
        cap(&system.name),
        system.components.len(),
        system.connections.len()
    );
    for w in &system.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    let mut timings = Vec::new();
    // Each FMU is unpacked once, however many components use it.
    let mut read: std::collections::HashMap<&Path, String> = Default::default();
    for c in &system.components {
        let shown = system.entry(&c.shown);
        let note = if !system.has_fmu(c) {
            "(warning: missing)".to_string()
        } else if let Some(note) = read.get(c.source.as_path()) {
            note.clone()
        } else {
            let note = match fmi_import::read_description(
                system.fmu_source(c),
                &shown,
                fmi_import::Limits::default(),
            ) {
                Ok(md) => {
                    if !timings.contains(&md.output_timing) {
                        timings.push(md.output_timing);
                    }
                    format!(
                        "{}, outputs: {}",
                        interfaces_name(&md),
                        timing_name(md.output_timing)
                    )
                }
                Err(e) => format!("(warning: {e})"),
            };
            read.insert(c.source.as_path(), note.clone());
            note
        };
        let _ = writeln!(out, "  {:<14} {:<32} {note}", cap(&c.name), cap(&c.shown));
    }
    timings.sort_by_key(|t| timing_name(*t));
    for timing in timings {
        let _ = writeln!(
            out,
            "outputs after fmi2DoStep(t, h), {}: {}",
            timing_name(timing),
            timing_words(timing)
        );
    }
    let _ = writeln!(out, "connections:");
    for c in &system.connections {
        let through: Vec<String> = c
            .hops
            .iter()
            .filter_map(|h| h.transformation.as_ref().map(|t| format!("{t} ({})", h.at)))
            .collect();
        if through.is_empty() {
            let _ = writeln!(out, "  {c}");
        } else {
            let _ = writeln!(out, "  {c}  [{}]", through.join("; "));
        }
    }
    if !system.boundaries.is_empty() {
        let _ = writeln!(out, "system connectors that take a value (--param NAME=VALUE):");
        for b in &system.boundaries {
            let unit = b
                .unit
                .as_deref()
                .map(|u| format!(" ({})", cap(u)))
                .unwrap_or_default();
            let _ = writeln!(out, "  {} {}{unit}", cap(&b.name), b.kind);
        }
    }
    if !system.outputs.is_empty() {
        let _ = writeln!(out, "system outputs (columns):");
        for o in &system.outputs {
            let _ = writeln!(out, "  {} <- {}", cap(&o.name), o.from);
        }
    }
    // Each parameter once: the value that applies last, and every place that sets it.
    let mut names: Vec<String> = Vec::new();
    let mut seen: std::collections::HashMap<String, (String, Vec<String>)> = Default::default();
    for p in &system.parameters {
        let name = cap(&p.name);
        let origin = p.origin.clone();
        let entry = seen.entry(name.clone()).or_insert_with(|| {
            names.push(name);
            (String::new(), Vec::new())
        });
        entry.0 = p.value.to_string();
        if !entry.1.contains(&origin) {
            entry.1.push(origin);
        }
    }
    let _ = writeln!(out, "bound parameters: {}", names.len());
    for name in &names {
        let (value, origins) = &seen[name];
        let _ = writeln!(out, "  {name:<28} = {value:<10} ({})", origins.join(", "));
    }
    let sets = system.parameter_sets();
    if !sets.is_empty() {
        let _ = writeln!(
            out,
            "parameter sets (apply one with --parameter-set): {}",
            sets.join(", ")
        );
    }
    if let (Some(start), Some(stop)) = (system.start_time, system.stop_time) {
        let _ = writeln!(out, "default experiment: {start} to {stop} s");
    }
}

/// The text `cosim info` prints for `path`.
pub fn text(path: &Path) -> Result<String> {
    let mut out = String::new();
    let system = load(path)?;
    if is_fmu(path) {
        let md = fmi_import::read_description(
            fmi_import::Source::Path(path),
            &fmi_import::text::path(path),
            fmi_import::Limits::default(),
        )?;
        describe_fmu(&md, &mut out);
    } else {
        describe_system(&system, &mut out);
    }
    Ok(out)
}

/// The unit of every variable of the system (or FMU) at `path` that declares one, by column
/// name (`component.variable`; a connector's own unit first), read from the XML alone.
pub fn column_units(path: &Path) -> Result<std::collections::HashMap<String, String>> {
    let system = load(path)?;
    let mut units = std::collections::HashMap::new();
    for c in &system.components {
        let md = fmi_import::read_description(
            system.fmu_source(c),
            &system.entry(&c.shown),
            fmi_import::Limits::default(),
        )?;
        for v in &md.variables {
            if let Some(unit) = c
                .connector_unit(&v.name)
                .map(str::to_string)
                .or_else(|| v.unit.clone())
            {
                units.insert(format!("{}.{}", c.name, v.name), unit);
            }
        }
    }
    Ok(units)
}
