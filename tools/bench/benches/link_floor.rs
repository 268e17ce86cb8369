//! The floor of `--isolate all` on this machine: the paper case's 20 000 steps, each a round
//! trip with every one of seven echo workers in turn over the link an isolated FMU's calls
//! cross (`shm-link`), with a batch of an FMU-step's size and nothing done on the other side:
//! no FMU, no encoding, only the wake-ups. The same with one worker is the floor of
//! `--isolate slave_arm`. Prints JSON: microseconds per round trip.

use std::os::fd::{AsFd, OwnedFd};
use std::os::unix::net::UnixStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use shm_link::{Link, Waited};

/// What marks this program's own copies as echo workers.
const WORKER: &str = "LINK_FLOOR_WORKER";
const STEPS: usize = 20_000;
/// About what an FMU-step's batch holds (a setter, the step, the reads that come back).
const BATCH: usize = 160;
const ROUNDS: usize = 5;

/// Answers each batch with itself until the master sends an empty one, or is gone.
fn echo() {
    let master = std::os::unix::process::parent_id();
    let socket = std::io::stdin().as_fd().try_clone_to_owned();
    let stream = UnixStream::from(socket.expect("a socket on standard input"));
    let mut link = Link::accept(stream).expect("the shared region");
    let mut batch = Vec::new();
    loop {
        match link.wait(Duration::from_millis(100)) {
            Ok(Waited::Arrived) => {}
            Ok(Waited::TimedOut) if std::os::unix::process::parent_id() == master => continue,
            Ok(Waited::TimedOut) => return,
            Err(_) => return,
        }
        if link.take(&mut batch).is_err() || batch.is_empty() {
            return;
        }
        link.publish(&batch).expect("the master's end");
    }
}

fn spawn() -> (Child, Link) {
    let (ours, theirs) = UnixStream::pair().expect("a socket pair");
    let child = Command::new(std::env::current_exe().expect("this program"))
        .env(WORKER, "1")
        .stdin(Stdio::from(OwnedFd::from(theirs)))
        .spawn()
        .expect("an echo worker");
    (child, Link::create(ours).expect("a shared region"))
}

/// Microseconds per round trip, the best of [`ROUNDS`] runs of [`STEPS`] steps with `workers`.
fn per_round_trip(workers: usize) -> f64 {
    let mut ends: Vec<(Child, Link)> = (0..workers).map(|_| spawn()).collect();
    let batch = vec![7u8; BATCH];
    let mut reply = Vec::new();
    let mut best = f64::INFINITY;
    for _ in 0..ROUNDS {
        let start = Instant::now();
        for _ in 0..STEPS {
            for (_, link) in &mut ends {
                link.publish(&batch).expect("a worker");
                while link.wait(Duration::from_secs(10)).expect("a worker") != Waited::Arrived {}
                link.take(&mut reply).expect("a reply");
                assert_eq!(reply.len(), BATCH);
            }
        }
        let seconds = start.elapsed().as_secs_f64();
        best = best.min(seconds / (STEPS * workers) as f64 * 1e6);
    }
    for (mut child, mut link) in ends {
        let _ = link.publish(&[]);
        let _ = child.wait();
    }
    best
}

fn main() {
    if std::env::var_os(WORKER).is_some() {
        return echo();
    }
    let seven = per_round_trip(7);
    let one = per_round_trip(1);
    println!("{{\"seven_workers\": {seven:.3}, \"one_worker\": {one:.3}}}");
}
