//! The paper's case, 20 s at 1 ms: our master on Teleoperation.ssp, and the floor (the same
//! loop, model code called directly). `cargo xtask bench` times libcosim and FMPy beside it.

use std::path::Path;
use std::time::Duration;

use bench::Floor;
use cosim::master::{Master, Options};
use cosim::ssp::System;
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

const STEPS: usize = 20_000;
const H: f64 = 1e-3;

fn teleoperation(c: &mut Criterion) {
    let ssp = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu/Teleoperation.ssp");
    let system = System::load(&ssp).expect("run `cargo xtask package` first");
    let options = Options {
        step: H,
        start: 0.0,
        stop: STEPS as f64 * H,
        jacobi: false,
        parameters: Vec::new(),
        import: fmi_import::Options::default(),
        no_feedthrough: Vec::new(),
    };
    let mut group = c.benchmark_group("paper case 20 s at 1 ms");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    group.bench_function("cosim master", |b| {
        b.iter_batched(
            || Master::new(&system, options.clone()).expect("the system loads"),
            |mut master| {
                let run = master.run(|_, _| {});
                assert!(run.stopped_by.is_none() && run.rows.len() == STEPS);
                run
            },
            BatchSize::PerIteration,
        )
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
