//! Ratios measured in pairs. This machine is shared, and its speed moves by tens of percent
//! over seconds, so runs of one benchmark after another (criterion's) can catch the runners in
//! different states. Here every round runs each runner once, in turn (the order rotating from
//! round to round), a ratio is taken within the round, and the report is the median over the
//! rounds. `cargo xtask bench` runs this after criterion and reports both; prints JSON.

use std::process::Command;
use std::time::Instant;

use bench::Floor;
use bench::paper::{H, Paper, STEPS, root};

/// Rounds of the three stepping runners (each round about 25 ms).
const ROUNDS: usize = 100;
/// Rounds of a whole `cosim run` against our master's stepping (each about 45 ms).
const WHOLE_ROUNDS: usize = 20;
/// Rounds of each peer (libcosim about 1.5 s, FMPy about 5 s) against our master's stepping.
const PEER_ROUNDS: usize = 3;
/// Our master's runs beside each peer run: their median is the round's figure.
const MASTER_RUNS: usize = 5;

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// How long `f` takes, after `setup` (not timed) made what it needs; what it returns is dropped
/// after the clock stops.
fn timed<S, R>(setup: impl FnOnce() -> S, f: impl FnOnce(S) -> R) -> f64 {
    let input = setup();
    let start = Instant::now();
    let output = std::hint::black_box(f(input));
    let elapsed = start.elapsed();
    drop(output);
    elapsed.as_secs_f64()
}

/// The paper's case stepped by our master.
fn master(paper: &Paper) -> f64 {
    timed(|| paper.master(), bench::paper::run)
}

fn monolith() -> f64 {
    timed(|| (), |()| bench::monolith::run(STEPS, H))
}

fn floor() -> f64 {
    timed(Floor::default, |floor| floor.run(STEPS, H))
}

/// A whole `cosim run` of the paper's case writing its CSV, as a user runs it.
fn whole() -> f64 {
    let root = root();
    let mut command = Command::new(root.join("target/release/cosim"));
    command.current_dir(&root).args([
        "run",
        "target/fmu/Teleoperation.ssp",
        "--quiet",
        "--out",
        "target/bench-build/paired-whole",
    ]);
    let start = Instant::now();
    let status = command
        .status()
        .expect("run `cargo build --release -p cosim-cli` first");
    let elapsed = start.elapsed();
    assert!(status.success(), "cosim run failed");
    elapsed.as_secs_f64()
}

/// One stepping of the paper case by `peer` (`libcosim` or `fmpy`), timed inside
/// `tools/scripts/peers_bench.py` by the Python at `python`.
fn peer(python: &str, peer: &str) -> f64 {
    let root = root();
    let output = Command::new(python)
        .current_dir(&root)
        .args([
            "tools/scripts/peers_bench.py",
            "--only",
            peer,
            "target/fmu/Teleoperation.ssp",
        ])
        .output()
        .expect("the peers' Python runs");
    assert!(
        output.status.success(),
        "{peer} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    // It prints {"seconds": N} last (libcosim logs to standard output before it).
    let text = String::from_utf8_lossy(&output.stdout);
    let number = text
        .rsplit("\"seconds\":")
        .next()
        .map(|n| n.trim().trim_end_matches('}').trim());
    number
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{peer} printed {text}"))
}

/// The median of [`MASTER_RUNS`] steppings by our master.
fn masters(paper: &Paper) -> f64 {
    median((0..MASTER_RUNS).map(|_| master(paper)).collect())
}

/// Per peer, the median over [`PEER_ROUNDS`] of its time over our master's beside it (before
/// it in even rounds, after it in odd ones).
fn peers(paper: &Paper, python: &str) -> [f64; 2] {
    ["libcosim", "fmpy"].map(|name| {
        let ratios = (0..PEER_ROUNDS)
            .map(|round| {
                if round % 2 == 0 {
                    let ours = masters(paper);
                    peer(python, name) / ours
                } else {
                    let theirs = peer(python, name);
                    theirs / masters(paper)
                }
            })
            .collect();
        median(ratios)
    })
}

fn main() {
    let paper = Paper::open();
    // Warm-up: caches, the page cache, the CPU's clock.
    for _ in 0..3 {
        master(&paper);
        monolith();
        floor();
        whole();
    }
    let (mut times, mut over_monolith, mut floor_over) = ([vec![], vec![], vec![]], vec![], vec![]);
    for round in 0..ROUNDS {
        let mut t = [0.0; 3];
        for i in 0..3 {
            let which = (round + i) % 3;
            t[which] = match which {
                0 => master(&paper),
                1 => monolith(),
                _ => floor(),
            };
        }
        for (all, &time) in times.iter_mut().zip(&t) {
            all.push(time);
        }
        over_monolith.push(t[0] / t[1]);
        floor_over.push(t[2] / t[1]);
    }
    let (mut wholes, mut whole_over) = (vec![], vec![]);
    for round in 0..WHOLE_ROUNDS {
        let (w, s) = if round % 2 == 0 {
            let w = whole();
            (w, master(&paper))
        } else {
            let s = master(&paper);
            (whole(), s)
        };
        wholes.push(w);
        whole_over.push(w / s);
    }
    // The peers, when `cargo xtask bench` names the Python that has them.
    let [libcosim, fmpy] = match std::env::var("PEERS_PYTHON") {
        Ok(python) => peers(&paper, &python),
        Err(_) => [f64::NAN; 2],
    };
    let [master_times, monoliths, floors] = times;
    println!(
        "{{\"rounds\": {ROUNDS}, \"master\": {:e}, \"monolith\": {:e}, \"floor\": {:e}, \"master_over_monolith\": {:.4}, \"floor_over_monolith\": {:.4}, \"whole_rounds\": {WHOLE_ROUNDS}, \"whole\": {:e}, \"whole_over_stepping\": {:.4}, \"peer_rounds\": {PEER_ROUNDS}, \"master_runs\": {MASTER_RUNS}, \"libcosim_over_master\": {libcosim:.2}, \"fmpy_over_master\": {fmpy:.2}}}",
        median(master_times),
        median(monoliths),
        median(floors),
        median(over_monolith),
        median(floor_over),
        median(wholes),
        median(whole_over)
    );
}
