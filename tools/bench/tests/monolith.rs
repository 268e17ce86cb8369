//! The monolithic loop is an honest limit: it ends where our master's ordered run of
//! Teleoperation.ssp ends (20 s at 1 ms), to 1e-9 rad.

use std::sync::atomic::AtomicUsize;

use cosim::master::{End, Watch};
use cosim::plan::Column;
use cosim::sink::{Row, Sink};

/// Keeps the last row's slave `q` and `qd`.
#[derive(Default)]
struct Last {
    slots: Vec<usize>,
    values: Vec<f64>,
}

impl Sink for Last {
    fn start(&mut self, columns: &[Column]) -> cosim::error::Result<()> {
        for name in [
            "slave_arm.q[1]",
            "slave_arm.q[2]",
            "slave_arm.qd[1]",
            "slave_arm.qd[2]",
        ] {
            let column = columns
                .iter()
                .find(|c| c.name == name)
                .expect("the slave's outputs");
            self.slots.push(column.slot);
        }
        Ok(())
    }
    fn row(&mut self, row: &Row<'_>) -> cosim::error::Result<()> {
        self.values = self.slots.iter().map(|&s| row.real[s]).collect();
        Ok(())
    }
    fn finish(&mut self) -> cosim::error::Result<()> {
        Ok(())
    }
}

#[test]
fn the_monolithic_loop_ends_where_the_master_ends() {
    let ssp = bench::paper::root().join("target/fmu/Teleoperation.ssp");
    if !ssp.exists() {
        assert!(
            std::env::var_os("CI").is_none(),
            "run `cargo xtask package` first"
        );
        eprintln!(
            "skipped: {} is missing (cargo xtask package writes it)",
            ssp.display()
        );
        return;
    }
    let mut master = bench::paper::Paper::open().master();
    let mut last = Last::default();
    let interrupt = AtomicUsize::new(0);
    let outcome = master.run(
        &mut last,
        &mut Watch {
            interrupt: &interrupt,
            progress: &mut |_, _| {},
        },
    );
    assert!(matches!(outcome.end, End::Completed));
    let (q, qd) = bench::monolith::run(20_000, 1e-3);
    let ours = [q[0], q[1], qd[0], qd[1]];
    for (a, b) in ours.iter().zip(&last.values) {
        assert!((a - b).abs() < 1e-9, "monolith {ours:?} master {:?}", last.values);
    }
    assert!(q[0].abs() > 1e-3, "the slave moved");
}

#[test]
fn the_floor_ends_where_the_monolithic_loop_ends() {
    let row = bench::Floor::default().run(20_000, 1e-3);
    // The row: time, the operator's force, then each arm's q, qd, x, tau_ext (master, slave).
    let slave = 1 + 2 + 8;
    let (q, qd) = bench::monolith::run(20_000, 1e-3);
    let floor = &row[slave..slave + 4];
    for (a, b) in [q[0], q[1], qd[0], qd[1]].iter().zip(floor) {
        assert!((a - b).abs() < 1e-9, "monolith {q:?} {qd:?} floor {floor:?}");
    }
    assert_eq!(row.len(), 51, "every output of the row was gathered");
}
