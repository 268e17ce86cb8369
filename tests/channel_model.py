"""An independent model of TransportDelay's packet channel, written from docs/INTERFACE.md (not
from the Rust code): the sender, the random stream, the loss chain, jitter, traces and the
receiver. The tests compare the FMU's y, age and lost with it exactly."""

import math

MASK = (1 << 64) - 1


def eps(t):
    return 1e-9 * max(abs(t), 1.0)


class SplitMix64:
    def __init__(self, seed):
        self.state = seed & MASK

    def next(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)


def rotl(x, k):
    return ((x << k) | (x >> (64 - k))) & MASK


class Xoshiro256PlusPlus:
    """xoshiro256++ seeded from a u64 through SplitMix64, as rand_xoshiro does."""

    def __init__(self, seed):
        mix = SplitMix64(seed)
        self.s = [mix.next() for _ in range(4)]

    def next_u64(self):
        s = self.s
        result = (rotl((s[0] + s[3]) & MASK, 23) + s[0]) & MASK
        t = (s[1] << 17) & MASK
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
        return result

    def uniform(self):
        return (self.next_u64() >> 11) * (1.0 / (1 << 53))


def interpolate(trace, s):
    times, delays = trace
    if s <= times[0]:
        return delays[0]
    if s >= times[-1]:
        return delays[-1]
    i = next(k for k in range(1, len(times)) if times[k] > s)
    t0, t1, d0, d1 = times[i - 1], times[i], delays[i - 1], delays[i]
    return d0 + (s - t0) / (t1 - t0) * (d1 - d0)


class Channel:
    """The packet channel; `step(t, h, u)` returns (y, age, lost) after the step."""

    def __init__(self, delay=2.5, packet_period=0.0, jitter=0.0, loss=0.0, loss_burst=1.0, trace=None,
                 seed=1, start=0.0, initial=None):
        self.delay, self.period, self.jitter, self.loss, self.burst = delay, packet_period, jitter, loss, loss_burst
        self.trace, self.start = trace, start
        self.rng = Xoshiro256PlusPlus(seed & 0xFFFFFFFF)
        self.bad = False
        self.n = 0
        self.m = math.ceil((start - eps(start)) / packet_period) if packet_period > 0 else 0
        self.in_flight = []  # (n, sent, arrival, u)
        self.held = None  # (n, sent, u)
        self.y = list(initial) if initial is not None else None
        self.lost = 0

    def lost_now(self, a):
        if self.loss >= 1.0:
            return True
        if self.burst == 1.0:
            return a < self.loss
        r = 1.0 / self.burst
        p = self.loss * r / (1.0 - self.loss)
        self.bad = (a >= r) if self.bad else (a < p)
        return self.bad

    def step(self, t, h, u):
        if self.y is None:
            self.y = list(u)
        sends = True
        if self.period > 0:
            sends = t >= self.m * self.period - eps(t)
        if sends:
            if self.period > 0:
                self.m = math.floor((t + eps(t)) / self.period) + 1
            a, b = self.rng.uniform(), self.rng.uniform()
            n, self.n = self.n, self.n + 1
            if self.lost_now(a):
                self.lost += 1
            else:
                base = interpolate(self.trace, t) if self.trace else self.delay
                x = -self.jitter * math.log(1.0 - b) if self.jitter > 0 else 0.0
                self.in_flight.append((n, t, t + (base + x), list(u)))
        end = t + h
        arrived = [p for p in self.in_flight if p[2] <= end + eps(end)]
        self.in_flight = [p for p in self.in_flight if p[2] > end + eps(end)]
        for n, sent, _, values in arrived:
            if self.held is None or n > self.held[0]:
                self.held = (n, sent, values)
        if self.held is not None:
            # In-flight packets older than the held one can never be shown.
            self.in_flight = [p for p in self.in_flight if p[0] > self.held[0]]
            return list(self.held[2]), end - self.held[1], self.lost
        return list(self.y), end - self.start, self.lost
