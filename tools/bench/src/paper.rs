//! The paper's case as the benchmarks run it in our master: Teleoperation.ssp, 20 s at 1 ms,
//! every row handed to a sink that only counts it, so that stepping is all that is timed.

use std::path::{Path, PathBuf};

use cosim::grid::Grid;
use cosim::isolate::Isolation;
use cosim::master::{End, Master, Watch};
use cosim::plan::{Column, Plan};
use cosim::setup::open_fmus;
use cosim::sink::{Row, Sink};
use cosim::ssp::System;
use cosim::stepping::Stepping;

/// Steps of the paper's case.
pub const STEPS: usize = 20_000;
/// Its communication step, s.
pub const H: f64 = 1e-3;

/// The workspace's root (the benches run from `tools/bench`).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Counts the rows and keeps one value.
#[derive(Default)]
pub struct Count {
    /// Rows handed over.
    pub rows: usize,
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

/// Teleoperation.ssp opened and planned (the plan holds its FMUs), ready to instantiate as
/// often as needed.
pub struct Paper {
    plan: Plan,
    grid: Grid,
    in_process: Isolation,
}

impl Paper {
    /// Opens `target/fmu/Teleoperation.ssp` (written by `cargo xtask package`).
    pub fn open() -> Paper {
        let ssp = root().join("target/fmu/Teleoperation.ssp");
        let system = System::load(&ssp).expect("run `cargo xtask package` first");
        let in_process = Isolation::default();
        let fmus = open_fmus(
            &system,
            &fmi_import::Options::default(),
            &in_process,
            &Default::default(),
        )
        .expect("the FMUs open");
        let plan = Plan::new(&system, &fmus, &[], &Default::default()).expect("the system is valid");
        let grid = Grid::new(0.0, H, STEPS as f64 * H).expect("a valid grid");
        Paper {
            plan,
            grid,
            in_process,
        }
    }

    /// A master instantiated and initialized for one run, ordered.
    pub fn master(&self) -> Master {
        Master::new(
            &self.plan,
            self.grid.clone(),
            Stepping::Ordered,
            false,
            &self.in_process,
            cosim::master::Threads::ONE,
        )
        .expect("the system loads")
    }
}

/// Runs `master` to the stop time into a counting sink; checks that every row came. The master
/// comes back, to be dropped (its instances freed) outside what is timed.
pub fn run(mut master: Master) -> (Count, Master) {
    let interrupt = std::sync::atomic::AtomicUsize::new(0);
    let mut count = Count::default();
    let outcome = master.run(
        &mut count,
        &mut Watch {
            interrupt: &interrupt,
            progress: &mut |_, _| {},
        },
    );
    assert!(matches!(outcome.end, End::Completed) && count.rows == STEPS + 1);
    (count, master)
}
