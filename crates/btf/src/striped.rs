//! A statistics counter that every render thread bumps without sharing a cache line: one
//! atomic per stripe, stripes assigned to threads round robin, summed when read.
//!
//! A single shared atomic bumped once per lookup or evaluation makes the cores of a render trade
//! that line back and forth on every call; reads happen once per render, so they can pay. The
//! slice cache counts its lookups with it, and the tracer its BTF evaluations.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

const STRIPES: usize = 16;

#[derive(Default)]
#[repr(align(128))]
struct Stripe(AtomicU64);

/// A sum spread over per-thread stripes.
#[derive(Default)]
pub struct StripedCounter {
    stripes: [Stripe; STRIPES],
}

fn stripe_index() -> usize {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    thread_local! {
        static STRIPE: usize = NEXT.fetch_add(1, Ordering::Relaxed) % STRIPES;
    }
    STRIPE.with(|s| *s)
}

impl StripedCounter {
    /// Adds `n` on the calling thread's stripe; returns that stripe's previous value (a per-thread
    /// count, for "one in k calls" decisions that need no global order).
    #[inline]
    pub fn add(&self, n: u64) -> u64 {
        self.stripes[stripe_index()]
            .0
            .fetch_add(n, Ordering::Relaxed)
    }

    /// The total over all stripes.
    pub fn sum(&self) -> u64 {
        self.stripes
            .iter()
            .map(|s| s.0.load(Ordering::Relaxed))
            .sum()
    }

    /// Sets every stripe to zero.
    pub fn reset(&self) {
        for s in &self.stripes {
            s.0.store(0, Ordering::Relaxed);
        }
    }
}

impl std::fmt::Debug for StripedCounter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "StripedCounter({})", self.sum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_what_every_thread_adds() {
        let c = StripedCounter::default();
        std::thread::scope(|s| {
            for t in 0..20u64 {
                let c = &c;
                s.spawn(move || {
                    for _ in 0..1000 {
                        c.add(t);
                    }
                });
            }
        });
        assert_eq!(c.sum(), 1000 * (0..20).sum::<u64>());
        c.reset();
        assert_eq!(c.sum(), 0);
    }
}
