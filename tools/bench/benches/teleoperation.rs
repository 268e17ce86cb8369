//! The paper's case, 20 s at 1 ms: our master on Teleoperation.ssp, and the floor (the same
//! loop, model code called directly). `cargo xtask bench` times libcosim and FMPy beside it.

use std::path::Path;
use std::time::Duration;

use bench::Floor;
use cosim::grid::Grid;
use cosim::isolate::Isolation;
use cosim::master::{End, Master, Watch};
use cosim::plan::{Column, Plan};
use cosim::setup::open_fmus;
use cosim::sink::{Row, Sink};
use cosim::ssp::System;
use cosim::stepping::Stepping;
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

const STEPS: usize = 20_000;
const H: f64 = 1e-3;

/// Counts the rows and keeps one value, so that stepping is all that is timed.
#[derive(Default)]
struct Count {
    rows: usize,
    last: f64,
}

impl Sink for Count {
    fn start(&mut self, _: &[Column]) -> cosim::error::Result<()> {
        Ok(())
    }
    fn row(&mut self, row: &Row<'_>) -> cosim::error::Result<()> {
        self.rows += 1;
        self.last = row.real[0];
        Ok(())
    }
}

fn teleoperation(c: &mut Criterion) {
    let ssp = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu/Teleoperation.ssp");
    let system = System::load(&ssp).expect("run `cargo xtask package` first");
    let in_process = Isolation::default();
    let fmus = open_fmus(&system, &fmi_import::Options::default(), &in_process).expect("the FMUs open");
    let plan = Plan::new(&system, &fmus, &[], &[]).expect("the system is valid");
    let grid = Grid::new(0.0, H, STEPS as f64 * H).expect("a valid grid");
    let interrupt = std::sync::atomic::AtomicUsize::new(0);
    let mut group = c.benchmark_group("paper case 20 s at 1 ms");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    group.bench_function("cosim master", |b| {
        b.iter_batched(
            || {
                Master::new(&plan, grid.clone(), Stepping::Ordered, false, &in_process)
                    .expect("the system loads")
            },
            |mut master| {
                let mut count = Count::default();
                let outcome = master.run(
                    &mut count,
                    &mut Watch {
                        interrupt: &interrupt,
                        progress: &mut |_, _| {},
                    },
                );
                assert!(matches!(outcome.end, End::Completed) && count.rows == STEPS + 1);
                count
            },
            BatchSize::PerIteration,
        )
    });
    group.bench_function("monolithic loop (the arithmetic alone)", |b| {
        b.iter(|| bench::monolith::run(STEPS, H))
    });
    group.bench_function("floor (model code, no FMI)", |b| {
        b.iter_batched(
            Floor::default,
            |floor| floor.run(STEPS, H),
            BatchSize::PerIteration,
        )
    });
    group.finish();
}

criterion_group!(benches, teleoperation);
criterion_main!(benches);
