//! `cargo xtask bench`: the paper's case in our master (criterion), the floor, libcosim and
//! FMPy, in one run on one machine, reported as ratios; the ratios the speed targets bound
//! come from paired rounds (`tools/bench/benches/paired.rs`), robust to a shared machine's swings.

use std::fs;
use std::process::Command;

use crate::{cargo, package, python, root, run};

/// Criterion's mean estimate of a benchmark, in seconds.
fn criterion_mean(id: &str) -> Result<f64, String> {
    let path = root()
        .join("target/bench-build/criterion/paper case 20 s at 1 ms")
        .join(id)
        .join("new/estimates.json");
    let text = fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    // The file is criterion's own: {"mean":{"confidence_interval":{...},"point_estimate":N,...
    let mean = text.split("\"mean\"").nth(1).ok_or("no mean in the estimates")?;
    let point = mean
        .split("\"point_estimate\":")
        .nth(1)
        .ok_or("no point estimate")?;
    let number: String = point
        .chars()
        .take_while(|c| c.is_ascii_digit() || ".eE+-".contains(*c))
        .collect();
    number
        .parse::<f64>()
        .map(|ns| ns * 1e-9)
        .map_err(|e| format!("bad estimate in {}: {e}", path.display()))
}

/// The number after `"key":` in the flat JSON a benchmark script or bench prints.
fn json_number(json: &str, key: &str) -> Result<f64, String> {
    let after = json
        .split(&format!("\"{key}\":"))
        .nth(1)
        .ok_or_else(|| format!("no {key} in {json}"))?;
    let number: String = after
        .trim()
        .chars()
        .take_while(|c| c.is_ascii_digit() || ".eE+-".contains(*c))
        .collect();
    number.parse().map_err(|e| format!("bad {key}: {e}"))
}

/// The best of `runs` whole `cosim run`s of the paper case writing its CSV, with `extra`
/// options, in seconds.
fn whole_process(runs: usize, extra: &[&str]) -> Result<f64, String> {
    whole_process_of("target/fmu/Teleoperation.ssp", runs, extra)
}

/// [`whole_process`] of the system `ssp`.
fn whole_process_of(ssp: &str, runs: usize, extra: &[&str]) -> Result<f64, String> {
    let mut best = f64::INFINITY;
    for _ in 0..runs {
        best = best.min(timed(
            Command::new(root().join("target/release/cosim"))
                .args(["run", ssp, "--quiet", "--out", "target/bench-build/whole"])
                .args(extra),
        )?);
    }
    Ok(best)
}

/// A system of `delays` TransportDelays chained `y[1] -> u[1]`, each with the String
/// `parameters` (name, value), written as `path`.
fn delay_system(path: &std::path::Path, delays: usize, parameters: &[(&str, &str)]) -> Result<(), String> {
    let bindings: String = parameters
        .iter()
        .map(|(name, value)| {
            format!(r#"<ssv:Parameter name="{name}"><ssv:String value="{value}"/></ssv:Parameter>"#)
        })
        .collect();
    let component = |i: usize| {
        format!(
            r#"<ssd:Component name="d{i}" type="application/x-fmu-sharedlibrary" source="resources/TransportDelay.fmu"><ssd:Connectors><ssd:Connector name="u[1]" kind="input"><ssc:Real/></ssd:Connector><ssd:Connector name="y[1]" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors><ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{bindings}</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component>"#
        )
    };
    let elements: String = (0..delays).map(component).collect();
    let connections: String = (1..delays)
        .map(|i| {
            format!(
                r#"<ssd:Connection startElement="d{}" startConnector="y[1]" endElement="d{i}" endConnector="u[1]"/>"#,
                i - 1
            )
        })
        .collect();
    let fmu = crate::package::read(&root().join("target/fmu/TransportDelay.fmu"))?;
    write_ssp(path, "Chain", &elements, &connections, ("TransportDelay", fmu))
}

/// An SSP at `path` of one system `name` of `elements` and `connections`, with the FMU
/// `(name, bytes)` its components use as `resources/<name>.fmu`.
fn write_ssp(
    path: &std::path::Path,
    name: &str,
    elements: &str,
    connections: &str,
    (fmu, bytes): (&str, Vec<u8>),
) -> Result<(), String> {
    let ssd = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">
  <ssd:System name="{name}"><ssd:Elements>{elements}</ssd:Elements><ssd:Connections>{connections}</ssd:Connections></ssd:System>
</ssd:SystemStructureDescription>"#
    );
    crate::package::write_zip(
        path,
        &[
            ("SystemStructure.ssd".to_string(), ssd.into_bytes()),
            (format!("resources/{fmu}.fmu"), bytes),
        ],
    )
}

/// The iterations of the burner fixture's map that take about 100 us a step here.
const BURNER_ITERATIONS: u32 = 50_000;

/// `tests/fixtures/burner` built into an FMU and four of them in a ring (each reads the next
/// one's output of the previous step, so all four step at once), as an SSP in `folder`.
fn burner_system(folder: &std::path::Path) -> Result<std::path::PathBuf, String> {
    fs::create_dir_all(folder).map_err(|e| format!("cannot create {}: {e}", folder.display()))?;
    let fixture = root().join("tests/fixtures/burner");
    let library = folder.join("burner.so");
    run(Command::new("cc")
        .args(["-shared", "-fPIC", "-O1", "-fvisibility=hidden", "-o"])
        .arg(&library)
        .arg(fixture.join("burner.c"))
        .arg("-lm"))?;
    let fmu = folder.join("burner.fmu");
    crate::package::write_zip(
        &fmu,
        &[
            (
                "modelDescription.xml".to_string(),
                crate::package::read(&fixture.join("burner.xml"))?,
            ),
            (
                "binaries/linux64/burner.so".to_string(),
                crate::package::read(&library)?,
            ),
        ],
    )?;
    let component = |i: usize| {
        format!(
            r#"<ssd:Component name="b{i}" type="application/x-fmu-sharedlibrary" source="resources/burner.fmu"><ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors><ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters><ssv:Parameter name="iterations"><ssv:Integer value="{BURNER_ITERATIONS}"/></ssv:Parameter><ssv:Parameter name="seed"><ssv:Real value="0.{}"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component>"#,
            i + 2
        )
    };
    let elements: String = (0..4).map(component).collect();
    let connections: String = (0..4)
        .map(|i| {
            format!(
                r#"<ssd:Connection startElement="b{i}" startConnector="y" endElement="b{}" endConnector="u"/>"#,
                (i + 1) % 4
            )
        })
        .collect();
    let ssp = folder.join("Burners.ssp");
    write_ssp(
        &ssp,
        "Burners",
        &elements,
        &connections,
        ("burner", crate::package::read(&fmu)?),
    )?;
    Ok(ssp)
}

/// The four burners, 5 s at 1 ms, on one thread and on the default (`auto`), in `rounds` pairs
/// (which goes first alternating): the best time of each and the median of one thread's time
/// over the default's within each pair.
fn parallel_stepping(rounds: usize) -> Result<(f64, f64, f64), String> {
    let ssp = burner_system(&root().join("target/bench-build/parallel"))?;
    let ssp = ssp.to_string_lossy().to_string();
    let once =
        |threads: &str| whole_process_of(&ssp, 1, &["--stop", "5", "--step", "0.001", "--threads", threads]);
    alternated(rounds, || once("1"), || once("auto"))
}

/// The paper case's whole process with the default threads and with `--threads 1`, in
/// `rounds` pairs (which goes first alternating): the best time of each, and the median of the
/// default's time over one thread's within each pair.
fn default_threads(rounds: usize) -> Result<(f64, f64, f64), String> {
    alternated(
        rounds,
        || whole_process(1, &[]),
        || whole_process(1, &["--threads", "1"]),
    )
}

/// The set-up of large systems, each the best of 3 `cosim run`s of one step, in seconds:
/// 8 000 chained delays, and 10 delays reading one 1 000 000-row trace.
fn set_up() -> Result<(f64, f64), String> {
    let folder = root().join("target/bench-build/set-up");
    fs::create_dir_all(&folder).map_err(|e| format!("cannot create {}: {e}", folder.display()))?;
    let chain = folder.join("chain.ssp");
    delay_system(&chain, 8000, &[])?;
    let trace: String = std::iter::once("time, delay\n".to_string())
        .chain((0..1_000_000).map(|k| format!("{},0.1\n", k as f64 * 1e-3)))
        .collect();
    let trace_file = folder.join("trace.csv");
    fs::write(&trace_file, trace).map_err(|e| format!("cannot write {}: {e}", trace_file.display()))?;
    let traced = folder.join("traced.ssp");
    delay_system(&traced, 10, &[("trace", &trace_file.to_string_lossy())])?;
    let best = |ssp: &std::path::Path| -> Result<f64, String> {
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            best = best.min(timed(
                Command::new(root().join("target/release/cosim"))
                    .arg("run")
                    .arg(ssp)
                    .args(["--stop", "0.001", "--quiet", "--out"])
                    .arg(folder.join("out")),
            )?);
        }
        Ok(best)
    };
    Ok((best(&chain)?, best(&traced)?))
}

/// How long `command` takes, in seconds.
fn timed(command: &mut Command) -> Result<f64, String> {
    let start = std::time::Instant::now();
    run(command.stdout(std::process::Stdio::null()))?;
    Ok(start.elapsed().as_secs_f64())
}

/// One `cosim sweep` of 100 delays (0 to 4.95 s, 20 s each) on `threads` threads (`None`: one
/// per core), in seconds.
fn delay_sweep(threads: Option<usize>) -> Result<f64, String> {
    let mut command = Command::new(root().join("target/release/cosim"));
    command.args([
        "sweep",
        "target/fmu/Teleoperation.ssp",
        "--stop",
        "20",
        "--vary",
        "fwd_delay.delay,bwd_delay.delay=0:4.95:0.05",
        "--quiet",
        "--out",
        "target/bench-build/sweep",
    ]);
    if let Some(n) = threads {
        command.env("RAYON_NUM_THREADS", n.to_string());
    }
    timed(&mut command)
}

/// Sweeps on one core and on all, in `rounds` pairs (which goes first alternating): the best
/// time of each, and the median over the pairs of one core's time over all cores'.
fn delay_sweeps(rounds: usize) -> Result<(f64, f64, f64), String> {
    alternated(rounds, || delay_sweep(Some(1)), || delay_sweep(None))
}

/// `first` and `second` in `rounds` pairs, which goes first alternating: the best time of each,
/// and the median over the pairs of the first's time over the second's.
fn alternated(
    rounds: usize,
    first: impl FnMut() -> Result<f64, String>,
    second: impl FnMut() -> Result<f64, String>,
) -> Result<(f64, f64, f64), String> {
    let pairs = pairs(rounds, first, second)?;
    Ok((pairs.first, pairs.second, pairs.ratio))
}

/// What [`pairs`] measures.
struct Pairs {
    /// The best time of each.
    first: f64,
    second: f64,
    /// The median over the pairs of the first's time over the second's, and of their difference.
    ratio: f64,
    difference: f64,
}

/// `first` and `second` in `rounds` pairs, which goes first alternating, so that each
/// comparison is of runs a moment apart on a machine whose speed drifts.
fn pairs(
    rounds: usize,
    mut first: impl FnMut() -> Result<f64, String>,
    mut second: impl FnMut() -> Result<f64, String>,
) -> Result<Pairs, String> {
    let (mut best_first, mut best_second) = (f64::INFINITY, f64::INFINITY);
    let (mut ratios, mut differences) = (Vec::new(), Vec::new());
    for round in 0..rounds {
        let (f, s) = if round % 2 == 0 {
            let f = first()?;
            (f, second()?)
        } else {
            let s = second()?;
            (first()?, s)
        };
        (best_first, best_second) = (best_first.min(f), best_second.min(s));
        ratios.push(f / s);
        differences.push(f - s);
    }
    let median = |mut values: Vec<f64>| {
        values.sort_by(f64::total_cmp);
        values[values.len() / 2]
    };
    Ok(Pairs {
        first: best_first,
        second: best_second,
        ratio: median(ratios),
        difference: median(differences),
    })
}

/// A whole `cosim run` of the paper case with `extra` arguments against one without, in
/// `rounds` alternated pairs.
fn beside_in_process(rounds: usize, extra: &[&str]) -> Result<Pairs, String> {
    pairs(rounds, || whole_process(1, extra), || whole_process(1, &[]))
}

/// The paired rounds of `tools/bench/benches/paired.rs`: each round runs the master, the
/// monolithic loop and the floor (and, in rounds of its own, a whole `cosim run` and the
/// master) one after the other, so that a ratio compares runs milliseconds apart.
struct Paired {
    rounds: f64,
    master_over_monolith: f64,
    floor_over_monolith: f64,
    whole_rounds: f64,
    whole: f64,
    whole_over_stepping: f64,
    /// Rounds of each peer beside our master's stepping (each beside the median of
    /// `master_runs` steppings), and the medians of their ratios.
    peer_rounds: f64,
    master_runs: f64,
    libcosim_over_master: f64,
    fmpy_over_master: f64,
}

/// What `command` (run in the workspace's root) prints, or its error output if it fails.
fn stdout_of(command: &mut Command, what: &str) -> Result<String, String> {
    let output = command
        .current_dir(root())
        .output()
        .map_err(|e| format!("cannot run {what}: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "{what} failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    Ok(String::from_utf8_lossy(&output.stdout).to_string())
}

/// `cargo bench` of one of `tools/bench`'s benchmarks, built in `target/bench-build`.
fn cargo_bench(name: &str) -> Command {
    let mut command = cargo();
    command
        .args([
            "bench",
            "--quiet",
            "--manifest-path",
            "tools/bench/Cargo.toml",
            "--bench",
            name,
        ])
        .env("CARGO_TARGET_DIR", root().join("target/bench-build"));
    command
}

fn paired(python: &std::path::Path) -> Result<Paired, String> {
    let json = stdout_of(
        cargo_bench("paired").env("PEERS_PYTHON", python),
        "the paired rounds",
    )?;
    Ok(Paired {
        rounds: json_number(&json, "rounds")?,
        master_over_monolith: json_number(&json, "master_over_monolith")?,
        floor_over_monolith: json_number(&json, "floor_over_monolith")?,
        whole_rounds: json_number(&json, "whole_rounds")?,
        whole: json_number(&json, "whole")?,
        whole_over_stepping: json_number(&json, "whole_over_stepping")?,
        peer_rounds: json_number(&json, "peer_rounds")?,
        master_runs: json_number(&json, "master_runs")?,
        libcosim_over_master: json_number(&json, "libcosim_over_master")?,
        fmpy_over_master: json_number(&json, "fmpy_over_master")?,
    })
}

/// A speed target and whether this run meets it.
fn target(met: bool, what: &str) -> String {
    format!("| {what} | {} |\n", if met { "met" } else { "not met" })
}

/// Alternated pairs of the paper case with the default threads and with one.
const DEFAULT_PAIRS: usize = 15;
/// Alternated pairs of the burners on one thread and with the default.
const BURNER_PAIRS: usize = 5;

/// Runs everything and prints (and writes) the table.
pub fn bench() -> Result<(), String> {
    package::package_all()?;
    run(cargo().args(["build", "--release", "-p", "cosim-cli"]))?;
    run(&mut cargo_bench("teleoperation"))?;
    let python = python::venv()?;
    python::install_teleop_fmi(&python)?;
    let pairs = paired(&python)?;
    let whole = whole_process(5, &[])?;
    // More pairs where a pair is cheap: a whole run of 45 ms swings by 10 % on this machine.
    let (whole_default, whole_one_thread, default_over_one) = default_threads(DEFAULT_PAIRS)?;
    let (burners_one, burners_auto, burners_ratio) = parallel_stepping(BURNER_PAIRS)?;
    let one_isolated = beside_in_process(5, &["--isolate", "slave_arm"])?;
    let all_isolated = beside_in_process(3, &["--isolate", "all"])?;
    let grouped = beside_in_process(5, &["--isolate-group", "all"])?;
    let link_floor = stdout_of(&mut cargo_bench("link_floor"), "the link's floor")?;
    let (floor_seven, floor_one) = (
        json_number(&link_floor, "seven_workers")?,
        json_number(&link_floor, "one_worker")?,
    );
    // Both channels in packet mode: a packet every step, each with its own exponential jitter.
    let packets = beside_in_process(
        7,
        &[
            "--param",
            "fwd_delay.packet_period=0.001",
            "--param",
            "bwd_delay.packet_period=0.001",
            "--param",
            "fwd_delay.jitter=0.05",
            "--param",
            "bwd_delay.jitter=0.05",
        ],
    )?;
    // The same system of FMI 3.0 FMUs, run through Event Mode at every communication point.
    let fmi3 = whole_process_of("target/fmu/Teleoperation3.ssp", 5, &[])?;
    let (sweep_one, sweep_all, sweep_ratio) = delay_sweeps(5)?;
    let (chain_set_up, trace_set_up) = set_up()?;
    let peers = stdout_of(
        Command::new(python).args(["tools/scripts/peers_bench.py", "target/fmu/Teleoperation.ssp"]),
        "timing the peers",
    )?;
    let ours = criterion_mean("cosim master")?;
    let floor = criterion_mean("floor (model code, no FMI)")?;
    let monolith = criterion_mean("monolithic loop (the arithmetic alone)")?;
    let (libcosim, fmpy) = (json_number(&peers, "libcosim")?, json_number(&peers, "fmpy")?);
    let fmpy_csv = json_number(&peers, "fmpy_csv")?;
    let from_python = json_number(&peers, "python")?;
    let sweep_one_core = json_number(&peers, "sweep_one_core")?;
    let (sweep_local, sweep_dask) = (
        json_number(&peers, "sweep_local")?,
        json_number(&peers, "sweep_dask")?,
    );
    let per_step = |s: f64| s / 20_000.0 * 1e6;
    let (one_cost, all_cost) = (
        per_step(one_isolated.difference),
        per_step(all_isolated.difference),
    );
    let (group_cost, packet_ratio) = (per_step(grouped.difference), packets.ratio);
    let python_sweep_ratio = json_number(&peers, "sweep_ratio")?;
    let report = format!(
        "paper case, 20 s at 1 ms (20000 steps, 7 FMUs), this machine, one run:\n\n\
         | runner | time | per step | ratio to our master |\n|---|---|---|---|\n\
         | monolithic loop: the arithmetic alone | {monolith:.4} s | {:.2} us | {:.2} |\n\
         | floor: model code called directly | {floor:.4} s | {:.2} us | {:.2} |\n\
         | cosim (ours) | {ours:.4} s | {:.2} us | 1 |\n\
         | libcosim 0.0.6 | {libcosim:.3} s | {:.1} us | {:.0} |\n\
         | FMPy 0.3.32 simulate_ssp | {fmpy:.3} s | {:.1} us | {:.0} |\n\n\
         ours is {:.0}x faster than libcosim and {:.0}x faster than FMPy, {:.2}x the floor and \
         {:.2}x the monolithic loop (the model code alone is {:.2}x it).\n\n\
         whole process, the paper case with its CSV written: `cosim run` {whole:.3} s (best of 5; \
         {:.1}x criterion's stepping), FMPy simulate_ssp + write_csv {fmpy_csv:.2} s ({:.0}x ours).\n\n\
         in paired rounds (each runs the runners one after the other, milliseconds apart; the median \
         over the rounds of the ratio within each): our master {:.2}x the monolithic loop and the \
         floor {:.2}x it ({:.0} rounds), a whole `cosim run` {:.3} s, {:.2}x the master's stepping \
         ({:.0} rounds); libcosim's stepping {:.0}x and FMPy's {:.0}x our master's beside it ({:.0} \
         rounds each, our figure the median of {:.0} runs next to theirs).\n\n\
         isolation mode (whole process, each beside an in-process run in alternated pairs: the best \
         time, and the median of the differences; calls cross in shared memory): `--isolate slave_arm` \
         {:.2} s (+{one_cost:.1} us per step for the one isolated FMU), `--isolate all` \
         {:.2} s (+{all_cost:.0} us per step, {:.1} us per FMU-step, seven worker processes), \
         `--isolate-group all` {:.2} s (+{group_cost:.1} us per step, the seven FMUs in one worker). \
         The link's own floor (`link_floor`: a round trip per worker and step with echo workers, no \
         FMU, no encoding, only the wake-ups): {floor_seven:.1} us per round trip with seven \
         workers, {floor_one:.1} us with one.\n\n\
         parallel stepping (whole process, four fixture FMUs of about 100 us a step each, 5 s at \
         1 ms): {burners_one:.2} s on one thread, {burners_auto:.2} s with the default `--threads \
         auto` ({burners_ratio:.2}x, the median of {BURNER_PAIRS} pairs); the paper case with the \
         default {whole_default:.3} s against {whole_one_thread:.3} s with `--threads 1` (best of \
         {DEFAULT_PAIRS} each; {default_over_one:.2}x, the median of the {DEFAULT_PAIRS} pairs).\n\n\
         the packet channel (whole process, both directions a packet every 1 ms with 0.05 s of \
         jitter): {:.3} s, {packet_ratio:.2}x the constant delay's run (the median of 7 alternated \
         pairs).\n\n\
         the same system of FMI 3.0 FMUs (`Teleoperation3.ssp`, Event Mode at every communication \
         point, the same rows): {fmi3:.3} s, {:.2}x the FMI 2.0 run.\n\n\
         from Python, in one process: `teleop_fmi.simulate_ssp` {from_python:.3} s against FMPy's \
         simulate_ssp {fmpy:.2} s ({:.0}x); a 100-case delay sweep (20 s each) {:.1} cases/s on the \
         local cores ({python_sweep_ratio:.2}x one core's {:.1}, the median of 3 alternated pairs), {:.1} \
         cases/s on a 2-worker Dask LocalCluster.\n",
        per_step(monolith),
        monolith / ours,
        per_step(floor),
        floor / ours,
        per_step(ours),
        per_step(libcosim),
        libcosim / ours,
        per_step(fmpy),
        fmpy / ours,
        libcosim / ours,
        fmpy / ours,
        ours / floor,
        ours / monolith,
        floor / monolith,
        whole / ours,
        fmpy_csv / whole,
        pairs.master_over_monolith,
        pairs.floor_over_monolith,
        pairs.rounds,
        pairs.whole,
        pairs.whole_over_stepping,
        pairs.whole_rounds,
        pairs.libcosim_over_master,
        pairs.fmpy_over_master,
        pairs.peer_rounds,
        pairs.master_runs,
        one_isolated.first,
        all_isolated.first,
        all_cost / 7.0,
        grouped.first,
        packets.first,
        fmi3 / whole,
        fmpy / from_python,
        100.0 / sweep_local,
        100.0 / sweep_one_core,
        100.0 / sweep_dask
    );
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (over_monolith, floor_over) = (pairs.master_over_monolith, pairs.floor_over_monolith);
    let targets = [
        target(
            over_monolith <= 2.0,
            &format!("our master within 2.0x of the monolithic loop: {over_monolith:.2}x"),
        ),
        target(
            floor_over <= 1.3,
            &format!("the model code within 1.3x of it: {floor_over:.2}x"),
        ),
        target(
            pairs.libcosim_over_master >= 50.0,
            &format!("at least 50x libcosim: {:.0}x", pairs.libcosim_over_master),
        ),
        target(
            pairs.fmpy_over_master >= 150.0,
            &format!("at least 150x FMPy: {:.0}x", pairs.fmpy_over_master),
        ),
        target(
            pairs.whole_over_stepping <= 3.0,
            &format!(
                "the whole `cosim run` with its CSV within 3x of its stepping: {:.2}x",
                pairs.whole_over_stepping
            ),
        ),
        target(
            packet_ratio <= 1.3,
            &format!(
                "the packet channel within 1.3x of the constant delay (whole process): {packet_ratio:.2}x"
            ),
        ),
        target(
            one_cost <= 5.0,
            &format!("`--isolate slave_arm` at most +5 us a step: +{one_cost:.1} us"),
        ),
        target(
            all_cost / 7.0 <= 8.0,
            &format!(
                "`--isolate all` at most 8 us per FMU-step: {:.1} us (the link's floor with seven \
                 echo workers: {floor_seven:.1} us)",
                all_cost / 7.0
            ),
        ),
        target(
            group_cost <= 10.0,
            &format!("`--isolate-group all` at most 10 us a step: {group_cost:.1} us"),
        ),
        target(
            burners_ratio >= 1.8,
            &format!(
                "four 100 us FMUs stepped in parallel on {cores} cores at least 1.8x one thread: {burners_ratio:.2}x"
            ),
        ),
        target(
            default_over_one <= 1.05,
            &format!(
                "the paper case with the default threads no slower than on one (5% for noise): {default_over_one:.2}x"
            ),
        ),
        target(
            python_sweep_ratio >= 1.8,
            &format!(
                "`teleop_fmi.sweep` of 100 cases on {cores} cores at least 1.8x one core: {python_sweep_ratio:.2}x"
            ),
        ),
        target(
            sweep_ratio >= 1.8,
            &format!("a 100-case delay sweep on {cores} cores at least 1.8x one core: {sweep_ratio:.2}x"),
        ),
    ];
    let report = format!(
        "{report}\nset-up (a whole `cosim run` of one step, best of 3): 8 000 chained delays {chain_set_up:.2} s, \
         10 delays reading one 1 000 000-row trace {trace_set_up:.2} s.\n\
         \n`cosim sweep`, 100 delays of 20 s: {sweep_all:.2} s on {cores} cores ({:.0} cases/s), {sweep_one:.2} s \
         on one (best of 5 each; {sweep_ratio:.2}x, the median of the 5 pairs).\n\n\
         | target (the stepping and whole-process ratios from the paired rounds) | this run |\n|---|---|\n{}",
        100.0 / sweep_all,
        targets.concat()
    );
    print!("{report}");
    let path = root().join("target/bench-build/report.md");
    fs::write(&path, &report).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("(written to {})", path.display());
    Ok(())
}
