//! Stepping independent components on several threads. The step order is cut into segments:
//! runs of consecutive components none of which reads another's output of the same step. The
//! members of a segment step at once, each reading only values that are already final (the
//! previous step's, or this step's from an earlier segment), and each staging its outputs; the
//! staged outputs are then written in step order, up to the first member that failed or asked
//! to terminate. Every FMU therefore sees the same calls with the same values as on one
//! thread, and the rows are bit-identical for any number of threads.
//!
//! Each instance is called from one thread at a time, never concurrently, which is all the FMI
//! standard lets a master assume of an FMU.

use std::num::NonZeroUsize;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// How many threads step a run's independent components.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Threads {
    /// One thread per core, if the first [`TRIAL_STEPS`] steps show at least two components of
    /// one segment, in different processes, each taking longer than [`WORTH_A_THREAD`] a step
    /// (their median step); otherwise one thread.
    #[default]
    Auto,
    /// Exactly this many (capped at the largest segment; 1 steps everything on the run's thread).
    Fixed(NonZeroUsize),
}

impl Threads {
    /// One thread: what a sweep's cases take, since the sweep already fills the cores.
    pub const ONE: Threads = Threads::Fixed(NonZeroUsize::MIN);

    /// `Auto` becomes one thread; a fixed count stays (a sweep's cases run on the cores already).
    pub fn within_a_sweep(self) -> Threads {
        match self {
            Threads::Auto => Threads::ONE,
            fixed => fixed,
        }
    }
}

/// The steps `Threads::Auto` times before it decides (the first one, with its start-up, is not
/// counted).
pub const TRIAL_STEPS: u64 = 50;

/// The median step time above which a component is worth a thread: several times what handing
/// a segment to the pool and waiting for it costs (about 10 us on a virtual machine).
pub const WORTH_A_THREAD: Duration = Duration::from_micros(40);

/// The segments of a step order: `fresh_sources[p]` holds the positions of the members whose
/// output of the same step member `p` reads.
pub(super) fn segments(fresh_sources: &[Vec<usize>]) -> Vec<Range<usize>> {
    let mut segments: Vec<Range<usize>> = Vec::new();
    for (p, sources) in fresh_sources.iter().enumerate() {
        match segments.last_mut() {
            Some(segment) if !sources.iter().any(|s| segment.contains(s)) => segment.end = p + 1,
            _ => segments.push(p..p + 1),
        }
    }
    segments
}

/// How long the run's thread spins for the other threads' shares of a segment before it
/// sleeps until they are done.
const SPIN_FOR_SHARES: Duration = Duration::from_micros(200);

/// The threads a segment's members step on: the run's own thread and `threads - 1` others.
pub(super) struct Pool {
    pool: rayon::ThreadPool,
    threads: usize,
}

impl Pool {
    /// A pool of `threads` in all (the caller's included); `None` when one is enough.
    pub(super) fn new(threads: usize) -> Option<Pool> {
        if threads < 2 {
            return None;
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads - 1)
            .thread_name(|i| format!("cosim-step-{i}"))
            .build()
            .ok()?;
        Some(Pool { pool, threads })
    }

    /// The threads in all.
    pub(super) fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `work` on every item, the items split into one contiguous share per thread, the
    /// first share on this thread; returns when all are done. This thread spins for the other
    /// shares a while if `spin` (not while they wait on other processes, which need the core).
    pub(super) fn each<T: Send>(&self, items: &mut [T], spin: bool, work: impl Fn(&mut T) + Sync) {
        let share = items.len().div_ceil(self.threads).max(1);
        let mut shares = items.chunks_mut(share);
        let mine = shares.next();
        let work = &work;
        let pending = AtomicUsize::new(shares.len());
        let pending = &pending;
        self.pool.in_place_scope(|scope| {
            for others in shares {
                scope.spawn(move |_| {
                    others.iter_mut().for_each(work);
                    pending.fetch_sub(1, Ordering::Release);
                });
            }
            if let Some(mine) = mine {
                mine.iter_mut().for_each(work);
            }
            // The scope's own wait puts this thread to sleep, and waking it takes longer than
            // most shares take to finish: spin for them instead, a while.
            let start = Instant::now();
            while spin && pending.load(Ordering::Acquire) != 0 && start.elapsed() < SPIN_FOR_SHARES {
                std::hint::spin_loop();
            }
        });
    }
}

/// What `Threads::Auto` measures during its trial: each member's time stepping, step by step.
pub(super) struct Trial {
    spent: Vec<Vec<Duration>>,
    steps: u64,
}

impl Trial {
    pub(super) fn new(members: usize) -> Trial {
        Trial {
            spent: vec![Vec::with_capacity(TRIAL_STEPS as usize); members],
            steps: 0,
        }
    }

    /// Times `work` as member `m`'s share of a step.
    #[inline]
    pub(super) fn time<R>(&mut self, m: usize, work: impl FnOnce() -> R) -> R {
        let start = Instant::now();
        let result = work();
        self.spent[m].push(start.elapsed());
        result
    }

    /// A step was timed.
    pub(super) fn count(&mut self) {
        self.steps += 1;
    }

    /// Member `m`'s median step: a step the machine preempted does not make a cheap component
    /// look costly.
    fn typical(&self, m: usize) -> Duration {
        let mut samples = self.spent[m].clone();
        samples.sort_unstable();
        samples.get(samples.len() / 2).copied().unwrap_or_default()
    }

    /// Whether the trial has seen enough steps.
    pub(super) fn done(&self) -> bool {
        self.steps >= TRIAL_STEPS
    }

    /// The threads worth having: the cores, capped at the most members of one segment worth a
    /// thread, if that is at least two. Members that share a worker process (`workers[m]`,
    /// `None` in this process) count once: their calls take turns in it anyway. A member in
    /// another process keeps two cores busy, its worker's and the thread that waits for it
    /// (spinning, while the answers come quickly), so such members get a thread per two cores.
    pub(super) fn threads(
        &self,
        segments: &[Range<usize>],
        workers: &[Option<usize>],
        cores: usize,
    ) -> usize {
        segments
            .iter()
            .map(|s| {
                let (mut here, mut seen) = (0, Vec::new());
                for m in s.clone().filter(|&m| self.typical(m) > WORTH_A_THREAD) {
                    match workers.get(m).copied().flatten() {
                        None => here += 1,
                        Some(w) if !seen.contains(&w) => seen.push(w),
                        Some(_) => {}
                    }
                }
                let worth = here + seen.len();
                // The cores these members keep busy: one each here, two each isolated.
                let busy = here + 2 * seen.len();
                if worth < 2 {
                    1
                } else {
                    worth.min(cores * worth / busy).max(1)
                }
            })
            .max()
            .unwrap_or(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_ends_where_a_member_reads_one_of_its_own() {
        // 0 and 1 independent; 2 reads 1; 3 reads 0 (an earlier segment); 4 reads 3.
        let sources = [vec![], vec![], vec![1], vec![0], vec![3]];
        assert_eq!(segments(&sources), [0..2, 2..4, 4..5]);
        let whole = std::iter::once(0..3).collect::<Vec<_>>();
        assert_eq!(segments(&[vec![], vec![], vec![]]), whole);
        assert!(segments(&[]).is_empty());
    }

    #[test]
    fn the_trial_asks_for_threads_only_for_two_costly_members_of_one_segment() {
        let mut trial = Trial::new(4);
        // Member 2 is cheap but for one preempted step.
        trial.spent = [[100, 90, 100], [100, 100, 100], [1, 5000, 1], [100, 100, 120]]
            .map(|m| m.map(Duration::from_micros).to_vec())
            .to_vec();
        trial.steps = 3;
        let here = [None; 4];
        assert_eq!(trial.threads(&[0..2, 2..4], &here, 8), 2);
        assert_eq!(trial.threads(&[0..1, 1..3, 3..4], &here, 8), 1);
        let one_segment = std::iter::once(0..4).collect::<Vec<_>>();
        assert_eq!(trial.threads(&one_segment, &here, 2), 2);
        assert_eq!(trial.threads(&one_segment, &here, 8), 3);
        // 0 and 1 in one worker, 3 in another: two threads, not three.
        let workers = [Some(7), Some(7), None, Some(9)];
        assert_eq!(trial.threads(&one_segment, &workers, 8), 2);
        assert_eq!(trial.threads(&[0..2, 2..4], &workers, 8), 1);
        // Isolated members need a core for their worker besides the thread that waits.
        let all_isolated = [Some(1), Some(2), Some(3), Some(4)];
        assert_eq!(trial.threads(&one_segment, &all_isolated, 2), 1);
        assert_eq!(trial.threads(&one_segment, &all_isolated, 4), 2);
        assert_eq!(trial.threads(&one_segment, &all_isolated, 8), 3);
        let one_isolated = [None, None, None, Some(4)];
        assert_eq!(trial.threads(&one_segment, &one_isolated, 2), 1);
        assert_eq!(trial.threads(&one_segment, &one_isolated, 4), 3);
    }

    #[test]
    fn the_pool_visits_every_item_once() {
        let pool = Pool::new(3).expect("a pool");
        let mut items = vec![0u32; 10];
        pool.each(&mut items, true, |x| *x += 1);
        pool.each(&mut items, false, |x| *x += 1);
        assert!(items.iter().all(|&x| x == 2));
        assert!(Pool::new(1).is_none());
    }
}
