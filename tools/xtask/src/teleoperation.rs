//! The wired system of INTERFACE.md: components, connections and the paper's parameter sets,
//! written as `target/fmu/Teleoperation.ssp` (SSP 1.0).

use std::fmt::Write;

/// A parameter value, typed as the FMU declares it.
#[derive(Debug, Clone, Copy)]
pub enum Value {
    Real(f64),
    Integer(i32),
}

/// One parameter value: (component, variable, value).
pub type Parameter = (&'static str, &'static str, Value);

/// The seven components: instance name and FMU model identifier.
pub const COMPONENTS: &[(&str, &str)] = &[
    ("operator", "OperatorForce"),
    ("master_arm", "TwoLinkArm"),
    ("master_ctrl", "AdaptiveSmc"),
    ("fwd_delay", "TransportDelay"),
    ("slave_ctrl", "AdaptiveSmc"),
    ("slave_arm", "TwoLinkArm"),
    ("bwd_delay", "TransportDelay"),
];

/// Every connection of INTERFACE.md's table, as (from component, output, to component, input).
pub fn connections() -> Vec<(&'static str, String, &'static str, String)> {
    let mut all = Vec::new();
    for k in 1..=2 {
        let mut wire = |from: &'static str, output: String, to: &'static str, input: String| {
            all.push((from, output, to, input));
        };
        wire("operator", format!("F[{k}]"), "master_arm", format!("F[{k}]"));
        wire("master_arm", format!("q[{k}]"), "master_ctrl", format!("q[{k}]"));
        wire(
            "master_arm",
            format!("qd[{k}]"),
            "master_ctrl",
            format!("qd[{k}]"),
        );
        wire("master_arm", format!("q[{k}]"), "fwd_delay", format!("u[{k}]"));
        wire(
            "master_arm",
            format!("qd[{k}]"),
            "fwd_delay",
            format!("u[{}]", k + 2),
        );
        wire(
            "master_arm",
            format!("tau_ext[{k}]"),
            "fwd_delay",
            format!("u[{}]", k + 4),
        );
        wire(
            "fwd_delay",
            format!("y[{k}]"),
            "slave_ctrl",
            format!("q_remote[{k}]"),
        );
        wire(
            "fwd_delay",
            format!("y[{}]", k + 2),
            "slave_ctrl",
            format!("qd_remote[{k}]"),
        );
        wire(
            "fwd_delay",
            format!("y[{}]", k + 4),
            "slave_ctrl",
            format!("tau_ff[{k}]"),
        );
        wire("slave_arm", format!("q[{k}]"), "slave_ctrl", format!("q[{k}]"));
        wire("slave_arm", format!("qd[{k}]"), "slave_ctrl", format!("qd[{k}]"));
        wire("slave_arm", format!("q[{k}]"), "bwd_delay", format!("u[{k}]"));
        wire(
            "slave_arm",
            format!("qd[{k}]"),
            "bwd_delay",
            format!("u[{}]", k + 2),
        );
        wire(
            "bwd_delay",
            format!("y[{k}]"),
            "master_ctrl",
            format!("q_remote[{k}]"),
        );
        wire(
            "bwd_delay",
            format!("y[{}]", k + 2),
            "master_ctrl",
            format!("qd_remote[{k}]"),
        );
        wire(
            "master_ctrl",
            format!("u[{k}]"),
            "master_arm",
            format!("tau[{k}]"),
        );
        wire("slave_ctrl", format!("u[{k}]"), "slave_arm", format!("tau[{k}]"));
    }
    all
}

/// The paper's case (section 4, as INTERFACE.md states it), with the given position noise.
pub fn paper_case(noise: f64) -> Vec<Parameter> {
    use Value::{Integer, Real};
    let mut set = vec![
        ("operator", "profile", Integer(1)),
        ("operator", "amplitude", Real(5.0)),
    ];
    for (arm, seed) in [("master_arm", 1), ("slave_arm", 2)] {
        set.extend([
            (arm, "m1", Real(1.01)),
            (arm, "m2", Real(1.01)),
            (arm, "l1", Real(1.0)),
            (arm, "l2", Real(1.0)),
            (arm, "noise", Real(noise)),
            (arm, "seed", Integer(seed)),
        ]);
    }
    for ctrl in ["master_ctrl", "slave_ctrl"] {
        set.extend([
            (ctrl, "C1", Real(2.0)),
            (ctrl, "C2", Real(0.001)),
            (ctrl, "W", Real(2.0)),
            (ctrl, "Gamma", Real(100.0)),
            (ctrl, "eps", Real(0.1)),
            (ctrl, "k0", Real(0.0)),
            (ctrl, "m1", Real(1.0)),
            (ctrl, "m2", Real(1.0)),
        ]);
    }
    set.extend([
        ("fwd_delay", "delay", Real(2.5)),
        ("bwd_delay", "delay", Real(2.5)),
    ]);
    set
}

/// The named parameter sets shipped in the archive; only the first is bound in the SSD (SSP
/// applies every binding in order, so a second would override it).
pub fn parameter_sets() -> Vec<(&'static str, Vec<Parameter>)> {
    vec![("paper", paper_case(1e-4)), ("paper_noiseless", paper_case(0.0))]
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn parameter_xml(out: &mut String, indent: &str, name: &str, value: Value) {
    let typed = match value {
        Value::Real(v) => format!("<ssv:Real value=\"{v:?}\"/>"),
        Value::Integer(v) => format!("<ssv:Integer value=\"{v}\"/>"),
    };
    let _ = writeln!(
        out,
        "{indent}<ssv:Parameter name=\"{}\">{typed}</ssv:Parameter>",
        escape(name)
    );
}

const SSV_NS: &str = "xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\"";

/// A stand-alone `.ssv` with system-level names `component.variable` (as FMPy's `read_ssv` expects).
pub fn ssv(name: &str, set: &[Parameter]) -> String {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(out, "<ssv:ParameterSet {SSV_NS} version=\"1.0\" name=\"{name}\">");
    out.push_str("  <ssv:Parameters>\n");
    for (component, variable, value) in set {
        parameter_xml(&mut out, "    ", &format!("{component}.{variable}"), *value);
    }
    out.push_str("  </ssv:Parameters>\n</ssv:ParameterSet>\n");
    out
}

/// `SystemStructure.ssd`. Only connected connectors are declared (FMPy wires an unconnected
/// declared input to a stale source), each with its type (libcosim requires it). The default
/// (first) parameter set is bound twice: at system level to its `.ssv` (the SSP way, names
/// `component.variable`), and per component inline, which is the only binding libcosim reads.
pub fn ssd() -> String {
    let connections = connections();
    let sets = parameter_sets();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str(
        "<ssd:SystemStructureDescription xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" \
         xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" ",
    );
    let _ = writeln!(out, "{SSV_NS} version=\"1.0\" name=\"Teleoperation\">");
    out.push_str("  <ssd:System name=\"Teleoperation\" description=\"Delayed bilateral teleoperation of two 2-DoF arms, Adhikary et al.\">\n");
    out.push_str("    <ssd:ParameterBindings>\n");
    for (name, _) in sets.iter().take(1) {
        let _ = writeln!(
            out,
            "      <ssd:ParameterBinding source=\"resources/{name}.ssv\"/>"
        );
    }
    out.push_str("    </ssd:ParameterBindings>\n    <ssd:Elements>\n");
    for (component, model) in COMPONENTS {
        let _ = writeln!(
            out,
            "      <ssd:Component name=\"{component}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{model}.fmu\">"
        );
        out.push_str("        <ssd:Connectors>\n");
        let mut declared: Vec<(&str, &str)> = Vec::new();
        for (from, output, to, input) in &connections {
            let connector = if from == component {
                Some((output.as_str(), "output"))
            } else if to == component {
                Some((input.as_str(), "input"))
            } else {
                None
            };
            if let Some(c) = connector
                && !declared.contains(&c)
            {
                declared.push(c);
            }
        }
        for (name, kind) in declared {
            let _ = writeln!(
                out,
                "          <ssd:Connector name=\"{}\" kind=\"{kind}\"><ssc:Real/></ssd:Connector>",
                escape(name)
            );
        }
        out.push_str("        </ssd:Connectors>\n        <ssd:ParameterBindings>\n");
        for (set_name, set) in sets.iter().take(1) {
            out.push_str("          <ssd:ParameterBinding>\n            <ssd:ParameterValues>\n");
            let _ = writeln!(
                out,
                "              <ssv:ParameterSet version=\"1.0\" name=\"{set_name}\">"
            );
            out.push_str("                <ssv:Parameters>\n");
            for (_, variable, value) in set.iter().filter(|(c, _, _)| c == component) {
                parameter_xml(&mut out, "                  ", variable, *value);
            }
            out.push_str("                </ssv:Parameters>\n              </ssv:ParameterSet>\n");
            out.push_str("            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n");
        }
        out.push_str("        </ssd:ParameterBindings>\n      </ssd:Component>\n");
    }
    out.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for (from, output, to, input) in &connections {
        let _ = writeln!(
            out,
            "      <ssd:Connection startElement=\"{from}\" startConnector=\"{}\" endElement=\"{to}\" endConnector=\"{}\"/>",
            escape(output),
            escape(input)
        );
    }
    out.push_str("    </ssd:Connections>\n  </ssd:System>\n");
    out.push_str("  <ssd:DefaultExperiment startTime=\"0\" stopTime=\"20\"/>\n");
    out.push_str("</ssd:SystemStructureDescription>\n");
    out
}
