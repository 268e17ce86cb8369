//! The paper's case, 20 s at 1 ms: our master on Teleoperation.ssp, and the floor (the same
//! loop, model code called directly). `cargo xtask bench` times libcosim and FMPy beside it.

use std::time::Duration;

use bench::Floor;
use bench::paper::{H, Paper, STEPS};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

fn teleoperation(c: &mut Criterion) {
    let paper = Paper::open();
    let mut group = c.benchmark_group("paper case 20 s at 1 ms");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    group.bench_function("cosim master", |b| {
        b.iter_batched(|| paper.master(), bench::paper::run, BatchSize::PerIteration)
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
