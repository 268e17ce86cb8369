//! The master's stepping on in-process fake slaves (no FMU binary, no subprocess): which row
//! each value lands in under either strategy and either output timing, and how terminate
//! requests, failures and interrupts end a run.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use cosim::grid::Grid;
use cosim::isolate::Isolation;
use cosim::master::{End, Master, Threads, Watch};
use cosim::plan::{Column, Kind, Overrides, Plan};
use cosim::sink::{Row, Sink};
use cosim::slave::{CustomFactory, CustomSlave};
use cosim::ssp::System;
use cosim::stepping::Stepping;
use fmi_import::{Error, ErrorKind, Fmu, PythonPreload, Result, Status};

const H: f64 = 0.125;
const STOP: f64 = 1.0;
const N: usize = 8;

/// `s = offset + t`, the time its last step reached (tests/fixtures/clock/ramp.c).
struct Ramp {
    time: f64,
}

impl CustomSlave for Ramp {
    fn setup_experiment(&mut self, start: f64, _: Option<f64>) -> Result<()> {
        self.time = start;
        Ok(())
    }
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        for (vr, value) in vrs.iter().zip(out) {
            *value = match vr {
                0 => 1.0 + self.time,
                _ => return Err(refused(*vr)),
            };
        }
        Ok(())
    }
    fn set_real(&mut self, vrs: &[u32], _: &[f64]) -> Result<()> {
        vrs.first().map_or(Ok(()), |vr| Err(refused(*vr)))
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        self.time = t + h;
        Ok(())
    }
}

/// `x' = u` held over the step; `z = x`, `y = x + u` (tests/fixtures/clock/integrator.c),
/// failing its step at `fail_at`, setting `interrupt` at `interrupt_at`, counting its
/// `fmi2SetReal` calls in `sets`.
#[derive(Default)]
struct Integrator {
    x: f64,
    u: f64,
    fail_at: Option<f64>,
    interrupt: Option<(f64, Arc<AtomicUsize>)>,
    sets: Option<Arc<AtomicUsize>>,
}

impl CustomSlave for Integrator {
    fn setup_experiment(&mut self, _: f64, _: Option<f64>) -> Result<()> {
        Ok(())
    }
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        for (vr, value) in vrs.iter().zip(out) {
            *value = match vr {
                0 => self.u,
                1 => self.x,
                2 => self.x + self.u,
                _ => return Err(refused(*vr)),
            };
        }
        Ok(())
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        if let Some(sets) = &self.sets {
            sets.fetch_add(1, Ordering::Relaxed);
        }
        for (vr, value) in vrs.iter().zip(values) {
            match vr {
                0 => self.u = *value,
                _ => return Err(refused(*vr)),
            }
        }
        Ok(())
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        if self.fail_at.is_some_and(|at| t >= at) {
            return Err(Error::new(
                ErrorKind::Call(Status::Error),
                "fmi2DoStep: the integrator failed",
            ));
        }
        if let Some((at, flag)) = &self.interrupt
            && t >= *at
        {
            flag.store(15, Ordering::Relaxed);
        }
        self.x += h * self.u;
        Ok(())
    }
}

/// `y = t` until `stop_at` = 0.3 (off the grid), where its step returns Discard with
/// fmi2Terminated true and fmi2LastSuccessfulTime = 0.3 (tests/fixtures/stopper/stopper.c).
struct Stopper {
    time: f64,
    terminated: bool,
}

impl CustomSlave for Stopper {
    fn setup_experiment(&mut self, start: f64, _: Option<f64>) -> Result<()> {
        self.time = start;
        Ok(())
    }
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        for (vr, value) in vrs.iter().zip(out) {
            *value = match vr {
                0 => self.time,
                1 => 0.3,
                2 => 1e300,
                _ => return Err(refused(*vr)),
            };
        }
        Ok(())
    }
    fn set_real(&mut self, vrs: &[u32], _: &[f64]) -> Result<()> {
        vrs.first().map_or(Ok(()), |vr| Err(refused(*vr)))
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        if t + h > 0.3 + 1e-12 {
            self.time = 0.3;
            self.terminated = true;
            return Err(Error::new(
                ErrorKind::Call(Status::Discard),
                "fmi2DoStep: stop_at reached",
            ));
        }
        self.time = t + h;
        Ok(())
    }
    fn get_real_status(&mut self, kind: i32) -> Result<f64> {
        match kind {
            2 => Ok(self.time),
            _ => Err(Error::new(ErrorKind::Call(Status::Discard), "no such status")),
        }
    }
    fn get_boolean_status(&mut self, kind: i32) -> Result<bool> {
        match kind {
            3 => Ok(self.terminated),
            _ => Err(Error::new(ErrorKind::Call(Status::Discard), "no such status")),
        }
    }
}

fn refused(vr: u32) -> Error {
    Error::new(
        ErrorKind::Call(Status::Error),
        format!("no variable has value reference {vr}"),
    )
}

/// Every row, by column name.
#[derive(Default)]
struct Rows {
    columns: Vec<Column>,
    time: Vec<f64>,
    real: Vec<Vec<f64>>,
    last: Vec<bool>,
}

impl Rows {
    fn column(&self, name: &str) -> Vec<f64> {
        let column = self
            .columns
            .iter()
            .find(|c| c.name == name)
            .expect("a column of the run");
        assert_eq!(column.kind, Kind::Real);
        self.real.iter().map(|row| row[column.slot]).collect()
    }
}

impl Sink for Rows {
    fn start(&mut self, columns: &[Column]) -> cosim::error::Result<()> {
        self.columns = columns.to_vec();
        Ok(())
    }
    fn row(&mut self, row: &Row<'_>) -> cosim::error::Result<()> {
        self.time.push(row.time());
        self.real.push(row.real.to_vec());
        self.last.push(row.last);
        Ok(())
    }
}

/// A folder holding `SystemStructure.ssd` and one model description per FMU (no binary).
struct Case {
    dir: tempfile::TempDir,
}

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures");

impl Case {
    /// Components `(name, fixture xml)` and connections `(from, output, to, input)`.
    fn new(components: &[(&str, &str)], connections: &[(&str, &str, &str, &str)]) -> Case {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let mut elements = String::new();
        for (name, xml) in components {
            let fmu = dir.path().join("resources").join(format!("{name}.fmu"));
            std::fs::create_dir_all(&fmu).expect("the FMU folder");
            std::fs::copy(Path::new(FIXTURES).join(xml), fmu.join("modelDescription.xml"))
                .expect("the fixture's model description");
            let connectors: String = connections
                .iter()
                .flat_map(|&(a, b, c, d)| [(a, b, "output"), (c, d, "input")])
                .filter(|(component, _, _)| component == name)
                .map(|(_, connector, kind)| format!(r#"<ssd:Connector name="{connector}" kind="{kind}"/>"#))
                .collect();
            elements.push_str(&format!(
                r#"<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="resources/{name}.fmu"><ssd:Connectors>{connectors}</ssd:Connectors></ssd:Component>"#
            ));
        }
        let links: String = connections
            .iter()
            .map(|(a, b, c, d)| {
                format!(r#"<ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>"#)
            })
            .collect();
        let ssd = format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="Case">
  <ssd:System name="Case"><ssd:Elements>{elements}</ssd:Elements><ssd:Connections>{links}</ssd:Connections></ssd:System>
</ssd:SystemStructureDescription>"#
        );
        std::fs::write(dir.path().join("SystemStructure.ssd"), ssd).expect("the SSD");
        Case { dir }
    }

    /// The plan, every component made by `make`.
    fn plan(&self, overrides: &Overrides, make: &[(&str, CustomFactory)]) -> Plan {
        let system = System::load(self.dir.path()).expect("the SSD loads");
        let options = cosim::options::import_options(PythonPreload::Never, false);
        let fmus: Vec<Arc<Fmu>> = system
            .components
            .iter()
            .map(|c| {
                let fmu = Fmu::described_as(fmi_import::Source::Path(&c.source), &c.name, &options);
                Arc::new(fmu.expect("the description loads"))
            })
            .collect();
        let mut plan = Plan::new(&system, &fmus, &[], overrides).expect("a valid plan");
        for (name, factory) in make {
            plan.use_custom(name, factory.clone()).expect("a component");
        }
        plan
    }
}

fn factory(make: impl Fn() -> Box<dyn CustomSlave> + Send + Sync + 'static) -> CustomFactory {
    Arc::new(move |_: &str| make())
}

/// The ramp driving a standard integrator made by `integrator` (the case and its plan).
fn chain(integrator: CustomFactory) -> (Case, Plan) {
    let case = Case::new(
        &[("ramp", "clock/ramp.xml"), ("integrator", "clock/integrator.xml")],
        &[("ramp", "s", "integrator", "u")],
    );
    let plan = case.plan(
        &Overrides::default(),
        &[("ramp", ramp()), ("integrator", integrator)],
    );
    (case, plan)
}

fn ramp() -> CustomFactory {
    factory(|| Box::new(Ramp { time: 0.0 }))
}

fn integrator() -> CustomFactory {
    factory(|| Box::new(Integrator::default()))
}

/// Runs `plan` to the stop time; returns the rows and how it ended.
fn run(plan: &Plan, stepping: Stepping, interrupt: &AtomicUsize) -> (Rows, End) {
    run_on(plan, stepping, interrupt, Threads::ONE)
}

/// [`run`] on `threads`.
fn run_on(plan: &Plan, stepping: Stepping, interrupt: &AtomicUsize, threads: Threads) -> (Rows, End) {
    let grid = Grid::new(0.0, H, STOP).expect("a grid");
    let mut master =
        Master::new(plan, grid, stepping, false, &Isolation::default(), threads).expect("a master");
    let mut rows = Rows::default();
    let outcome = master.run(
        &mut rows,
        &mut Watch {
            interrupt,
            progress: &mut |_, _| {},
        },
    );
    assert_eq!(outcome.rows, rows.time.len() as u64);
    (rows, outcome.end)
}

fn completed(plan: &Plan, stepping: Stepping) -> Rows {
    let (rows, end) = run(plan, stepping, &AtomicUsize::new(0));
    assert!(matches!(end, End::Completed), "{end:?}");
    rows
}

/// `x_0 .. x_N` for the inputs `u_0 .. u_(N-1)` held over each step.
fn integrate(u: &[f64]) -> Vec<f64> {
    let mut x = vec![0.0];
    for &u in u {
        x.push(x.last().copied().unwrap_or(0.0) + H * u);
    }
    x
}

/// What the integrator reports on the standard's clock: `z = x(t_k)` and `y = x(t_k) + u` with
/// `u` held over the step that ended at `t_k` (at `t_0`, `u0`, what it was initialized with).
fn reported(u: &[f64], u0: f64) -> (Vec<f64>, Vec<f64>) {
    let x = integrate(u);
    let held: Vec<f64> = std::iter::once(u0).chain(u.iter().copied()).collect();
    let y = x.iter().zip(&held).map(|(x, u)| x + u).collect();
    (x, y)
}

fn times() -> Vec<f64> {
    (0..=N).map(|k| k as f64 * H).collect()
}

fn ramp_values() -> Vec<f64> {
    times().iter().map(|t| 1.0 + t).collect()
}

#[test]
fn ordered_rows_hold_what_each_fmu_reported_for_that_instant() {
    let (_case, plan) = chain(integrator());
    let rows = completed(&plan, Stepping::Ordered);
    assert_eq!(rows.time, times());
    assert_eq!(rows.last.iter().filter(|&&l| l).count(), 1);
    assert!(rows.last[N]);
    let s = ramp_values();
    assert_eq!(rows.column("ramp.s"), s);
    // Initial values pass in Initialization Mode; the step from t_k takes the ramp's s(t_k).
    let (z, y) = reported(&s[..N], s[0]);
    assert_eq!(rows.column("integrator.z"), z);
    assert_eq!(rows.column("integrator.y"), y);
}

#[test]
fn jacobi_starts_its_connectors_at_zero_and_labels_on_the_same_clock() {
    let (_case, plan) = chain(integrator());
    let rows = completed(&plan, Stepping::Jacobi);
    assert_eq!(rows.time, times());
    let s = ramp_values();
    let u: Vec<f64> = std::iter::once(0.0).chain(s[1..N].iter().copied()).collect();
    let (z, y) = reported(&u, 0.0);
    assert_eq!(rows.column("integrator.z"), z);
    assert_eq!(rows.column("integrator.y"), y);
}

#[test]
fn a_feedthrough_connection_orders_the_step_and_jacobi_lags_it() {
    let case = Case::new(
        &[
            ("second", "clock/integrator.xml"),
            ("ramp", "clock/ramp.xml"),
            ("integrator", "clock/integrator.xml"),
        ],
        &[
            ("ramp", "s", "integrator", "u"),
            ("integrator", "y", "second", "u"),
        ],
    );
    let make = [
        ("ramp", ramp()),
        ("integrator", integrator()),
        ("second", integrator()),
    ];
    let plan = case.plan(&Overrides::default(), &make);
    // `second` comes first in the SSD but steps after `integrator`, whose y it reads.
    let ordered = completed(&plan, Stepping::Ordered);
    let first_y = ordered.column("integrator.y");
    let (z, y) = reported(&first_y[1..], first_y[0]);
    assert_eq!(ordered.column("second.z"), z);
    assert_eq!(ordered.column("second.y"), y);
    let jacobi = completed(&plan, Stepping::Jacobi);
    let first_y = jacobi.column("integrator.y");
    let u: Vec<f64> = std::iter::once(0.0)
        .chain(first_y[1..N].iter().copied())
        .collect();
    let (z, y) = reported(&u, 0.0);
    assert_eq!(jacobi.column("second.z"), z);
    assert_eq!(jacobi.column("second.y"), y);
}

/// The rows bit for bit, and how the run ended, as text.
fn fingerprint((rows, end): (Rows, End)) -> (Vec<u64>, Vec<Vec<u64>>, String) {
    let bits = |row: &[f64]| row.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    let real = rows.real.iter().map(|row| bits(row)).collect();
    (bits(&rows.time), real, format!("{end:?}"))
}

#[test]
fn any_number_of_threads_gives_the_same_rows_and_the_same_ending() {
    // Two segments under the ordered stepping (`second` reads integrator's y of the same step),
    // one under Jacobi; a stopper that ends the run at 0.3 in the first segment, or a
    // failing integrator at 0.5 (whichever comes first in step order wins).
    for (stopper, fail_at) in [
        (false, None),
        (true, None),
        (false, Some(0.5)),
        (true, Some(0.25)),
    ] {
        let mut components = vec![
            ("second", "clock/integrator.xml"),
            ("ramp", "clock/ramp.xml"),
            ("integrator", "clock/integrator.xml"),
        ];
        if stopper {
            components.push(("stopper", "stopper/stopper.xml"));
        }
        let case = Case::new(
            &components,
            &[
                ("ramp", "s", "integrator", "u"),
                ("integrator", "y", "second", "u"),
            ],
        );
        let failing = factory(move || {
            Box::new(Integrator {
                fail_at,
                ..Integrator::default()
            })
        });
        let stops = factory(|| {
            Box::new(Stopper {
                time: 0.0,
                terminated: false,
            })
        });
        let make = [
            ("ramp", ramp()),
            ("integrator", failing),
            ("second", integrator()),
            ("stopper", stops),
        ];
        let make = &make[..if stopper { 4 } else { 3 }];
        let plan = case.plan(&Overrides::default(), make);
        for stepping in [Stepping::Ordered, Stepping::Jacobi] {
            let one = fingerprint(run(&plan, stepping, &AtomicUsize::new(0)));
            assert!(one.1.len() >= 2, "{one:?}");
            for n in [2, 3, 8] {
                let threads = Threads::Fixed(n.try_into().unwrap());
                let many = fingerprint(run_on(&plan, stepping, &AtomicUsize::new(0), threads));
                assert_eq!(
                    one, many,
                    "{stepping:?} on {n} threads, stopper {stopper}, fail at {fail_at:?}"
                );
            }
            let auto = fingerprint(run_on(&plan, stepping, &AtomicUsize::new(0), Threads::Auto));
            assert_eq!(one, auto);
        }
    }
}

#[test]
fn the_sampled_convention_applies_exactly_where_declared_or_asked_for() {
    let make = [("ramp", ramp()), ("integrator", integrator())];
    let links = [("ramp", "s", "integrator", "u")];
    let declared = Case::new(
        &[
            ("ramp", "clock/ramp.xml"),
            ("integrator", "clock/integrator_sampled.xml"),
        ],
        &links,
    );
    let standard = Case::new(
        &[("ramp", "clock/ramp.xml"), ("integrator", "clock/integrator.xml")],
        &links,
    );
    let s = ramp_values();
    let (z, y) = reported(&s[..N], s[0]);
    // y read after the step from t_k goes in the row of t_k; the stop row repeats the last.
    let sampled_y: Vec<f64> = y[1..].iter().copied().chain(std::iter::once(y[N])).collect();
    let rows = completed(&declared.plan(&Overrides::default(), &make), Stepping::Ordered);
    assert_eq!(rows.column("integrator.z"), z);
    assert_eq!(rows.column("integrator.y"), sampled_y);
    let asked = Overrides {
        sampled_outputs: vec!["integrator".into()],
        ..Overrides::default()
    };
    let rows = completed(&standard.plan(&asked, &make), Stepping::Ordered);
    assert_eq!(rows.column("integrator.y"), sampled_y);
    let refused = Overrides {
        standard_outputs: vec!["integrator".into()],
        ..Overrides::default()
    };
    let rows = completed(&declared.plan(&refused, &make), Stepping::Ordered);
    assert_eq!(rows.column("integrator.y"), y);
}

#[test]
fn a_terminate_request_ends_the_run_with_a_row_at_the_last_successful_time() {
    for stepping in [Stepping::Ordered, Stepping::Jacobi] {
        let case = Case::new(&[("stopper", "stopper/stopper.xml")], &[]);
        let stopper = factory(|| {
            Box::new(Stopper {
                time: 0.0,
                terminated: false,
            })
        });
        let plan = case.plan(&Overrides::default(), &[("stopper", stopper)]);
        let (rows, end) = run(&plan, stepping, &AtomicUsize::new(0));
        let End::Terminated { component, time } = end else {
            panic!("{end:?}");
        };
        assert_eq!((component.as_str(), time.as_str()), ("stopper", "0.3"));
        // The grid's rows up to the step it ended in, then the time it reached.
        assert_eq!(rows.time, [0.0, 0.125, 0.25, 0.3]);
        assert_eq!(rows.column("stopper.y"), [0.0, 0.125, 0.25, 0.3]);
        assert_eq!(rows.last, [false, false, false, true]);
    }
}

#[test]
fn a_failed_step_ends_the_run_naming_the_time_with_the_rows_before_it() {
    for stepping in [Stepping::Ordered, Stepping::Jacobi] {
        let failing = factory(|| {
            Box::new(Integrator {
                fail_at: Some(0.5),
                ..Integrator::default()
            })
        });
        let (_case, plan) = chain(failing);
        let (rows, end) = run(&plan, stepping, &AtomicUsize::new(0));
        let End::Failed(error) = end else {
            panic!("{end:?}");
        };
        let message = error.to_string();
        assert!(
            message.contains("the integrator failed") && message.contains("at t = 0.5"),
            "{message}"
        );
        assert_eq!(rows.time, [0.0, 0.125, 0.25, 0.375]);
    }
}

#[test]
fn an_interrupt_stops_the_run_at_the_next_communication_point() {
    for stepping in [Stepping::Ordered, Stepping::Jacobi] {
        let flag = Arc::new(AtomicUsize::new(0));
        let set = flag.clone();
        let interrupting = factory(move || {
            Box::new(Integrator {
                interrupt: Some((0.25, set.clone())),
                ..Integrator::default()
            })
        });
        let (_case, plan) = chain(interrupting);
        let (rows, end) = run(&plan, stepping, &flag);
        let End::Interrupted { signal, time } = end else {
            panic!("{end:?}");
        };
        // The time of the last row written.
        assert_eq!((signal, time.as_str()), (15, "0.25"));
        assert_eq!(rows.time, [0.0, 0.125, 0.25]);
    }
}

#[test]
fn initialization_settles_a_chain_in_a_sweep_whatever_its_order_in_the_ssd() {
    // A chain of integrators whose initial y depends on u, listed last one first.
    const LENGTH: usize = 40;
    let names: Vec<String> = (0..LENGTH).map(|i| format!("i{i}")).collect();
    let components: Vec<(&str, &str)> = names
        .iter()
        .rev()
        .map(|n| (n.as_str(), "clock/integrator.xml"))
        .collect();
    let mut links: Vec<(&str, &str, &str, &str)> = vec![("ramp", "s", names[0].as_str(), "u")];
    links.extend((1..LENGTH).map(|i| (names[i - 1].as_str(), "y", names[i].as_str(), "u")));
    let mut all = components.clone();
    all.push(("ramp", "clock/ramp.xml"));
    let case = Case::new(&all, &links);
    let sets = Arc::new(AtomicUsize::new(0));
    let counted = sets.clone();
    let counting = factory(move || {
        Box::new(Integrator {
            sets: Some(counted.clone()),
            ..Integrator::default()
        })
    });
    let mut make: Vec<(&str, CustomFactory)> = vec![("ramp", ramp())];
    make.extend(names.iter().map(|n| (n.as_str(), counting.clone())));
    let plan = case.plan(&Overrides::default(), &make);
    let rows = completed(&plan, Stepping::Ordered);
    // Every y starts at the ramp's initial 1 plus nothing integrated yet: y_k(0) = 1 for all.
    assert!(names.iter().all(|n| rows.column(&format!("{n}.y"))[0] == 1.0));
    // Two sweeps (one to settle, one to see nothing changes) and a set per step, not one
    // sweep per component.
    let calls = sets.load(Ordering::Relaxed);
    assert!(calls <= LENGTH * (2 + N), "{calls} fmi2SetReal calls");
}
