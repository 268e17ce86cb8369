//! The packet channel of docs/INTERFACE.md: a periodic sender, a random fate per packet (loss,
//! independent or in Gilbert-Elliott bursts, and exponential jitter on a constant or traced
//! delay), and a receiver that holds the newest packet that has arrived.
#![forbid(unsafe_code)]

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::trace::Trace;

/// The signals one direction carries.
pub const CHANNELS: usize = 6;

/// Times closer than this are the same instant (masters' grids differ by rounding).
fn eps(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0)
}

/// How packets are sent and what happens to them: the channel's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Link {
    /// `delay`, used when there is no trace.
    pub delay: f64,
    /// `packet_period`; 0 sends at every communication point.
    pub period: f64,
    /// `jitter`: the mean of the exponential extra delay.
    pub jitter: f64,
    /// `loss`: the loss rate.
    pub loss: f64,
    /// `loss_burst`: the mean length of a run of losses.
    pub burst: f64,
    /// `trace`, read at initialization (shared by the instances that read the same file).
    pub trace: Option<Arc<Trace>>,
}

/// A packet on its way.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Packet {
    n: u64,
    sent: f64,
    arrival: f64,
    u: [f64; CHANNELS],
}

/// A packet in flight, ordered by arrival so that the heap's top is the next to arrive (each
/// step pops what has arrived instead of scanning every packet in flight).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct InFlight(Packet);

impl Ord for InFlight {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: the earliest arrival (then the oldest packet) is the greatest.
        other
            .0
            .arrival
            .total_cmp(&self.0.arrival)
            .then(other.0.n.cmp(&self.0.n))
    }
}

impl PartialOrd for InFlight {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for InFlight {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for InFlight {}

/// What the receiver shows after a step.
pub struct Received {
    /// The held packet's inputs, `None` before the first arrival.
    pub y: Option<[f64; CHANNELS]>,
    /// How old they are.
    pub age: f64,
    /// Packets lost so far.
    pub lost: u64,
}

/// The channel's state: the random stream, the sender, packets in flight, the one held.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Packets {
    link: Link,
    start: f64,
    rng: Xoshiro256PlusPlus,
    /// The Gilbert-Elliott chain is in its bad (losing) state.
    bad: bool,
    /// The multiple of the period the next packet waits for.
    next_multiple: i64,
    sent: u64,
    lost: u64,
    in_flight: BinaryHeap<InFlight>,
    held: Option<Packet>,
}

impl Packets {
    /// The channel at `start`, its stream seeded with `seed`.
    pub fn new(link: Link, seed: i32, start: f64) -> Packets {
        let next_multiple = if link.period > 0.0 {
            ((start - eps(start)) / link.period).ceil() as i64
        } else {
            0
        };
        Packets {
            link,
            start,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed as u32 as u64),
            bad: false,
            next_multiple,
            sent: 0,
            lost: 0,
            in_flight: BinaryHeap::new(),
            held: None,
        }
    }

    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Whether the packet that drew `a` is lost (and the chain's next state).
    fn is_lost(&mut self, a: f64) -> bool {
        let Link { loss, burst, .. } = self.link;
        if loss >= 1.0 {
            return true;
        }
        if burst == 1.0 {
            return a < loss;
        }
        let r = 1.0 / burst;
        let p = loss * r / (1.0 - loss);
        self.bad = if self.bad { a >= r } else { a < p };
        self.bad
    }

    /// Whether a packet leaves at communication point `t`.
    fn sends_at(&mut self, t: f64) -> bool {
        let period = self.link.period;
        if period <= 0.0 {
            return true;
        }
        if t < self.next_multiple as f64 * period - eps(t) {
            return false;
        }
        self.next_multiple = ((t + eps(t)) / period).floor() as i64 + 1;
        true
    }

    /// One step from `t` by `h` with the inputs `u`: send, then receive at `t + h`.
    pub fn step(&mut self, t: f64, h: f64, u: [f64; CHANNELS]) -> Received {
        if self.sends_at(t) {
            let (a, b) = (self.uniform(), self.uniform());
            let n = self.sent;
            self.sent += 1;
            if self.is_lost(a) {
                self.lost += 1;
            } else {
                let Link { delay, jitter, .. } = self.link;
                let base = self.link.trace.as_ref().map_or(delay, |trace| trace.delay_at(t));
                let extra = if jitter > 0.0 {
                    -jitter * (1.0 - b).ln()
                } else {
                    0.0
                };
                self.in_flight.push(InFlight(Packet {
                    n,
                    sent: t,
                    arrival: t + (base + extra),
                    u,
                }));
            }
        }
        let end = t + h;
        let horizon = end + eps(end);
        // Every packet that has arrived by now leaves the heap; the receiver holds the newest
        // (a packet older than the one held is dropped as it arrives: it can never be shown).
        while let Some(&InFlight(packet)) = self.in_flight.peek()
            && packet.arrival <= horizon
        {
            self.in_flight.pop();
            if self.held.is_none_or(|held| packet.n > held.n) {
                self.held = Some(packet);
            }
        }
        Received {
            y: self.held.map(|p| p.u),
            age: end - self.held.map_or(self.start, |p| p.sent),
            lost: self.lost,
        }
    }

    /// Packets in flight now (memory is bounded by the longest delay over the period).
    pub fn in_flight(&self) -> usize {
        self.in_flight.len()
    }

    /// Whether a restored state is one this channel could have reached.
    pub fn is_valid(&self, built: &Packets) -> bool {
        let finite =
            |p: &Packet| p.sent.is_finite() && p.arrival.is_finite() && p.u.iter().all(|x| x.is_finite());
        let mut numbers: Vec<u64> = self.in_flight.iter().map(|p| p.0.n).collect();
        numbers.sort_unstable();
        self.link == built.link
            && self.start == built.start
            && self.lost <= self.sent
            && self.in_flight.iter().map(|p| &p.0).chain(&self.held).all(finite)
            && numbers.windows(2).all(|w| w[0] < w[1])
            && numbers.iter().all(|&n| n < self.sent)
    }
}
