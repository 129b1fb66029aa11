//! A statistics counter that every render thread bumps without sharing a cache line: one
//! atomic per stripe, each of the first threads owning one (later threads share one more),
//! summed when read.
//!
//! A single shared atomic bumped once per lookup or evaluation makes the cores of a render trade
//! that line back and forth on every call; reads happen once per render, so they can pay. The
//! slice cache counts its lookups with it, and the tracer its BTF evaluations.

use std::cell::Cell;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// Stripes owned by one thread each; one more is shared by every later thread.
const OWNED: usize = 16;

#[derive(Default)]
#[repr(align(128))]
struct Stripe(AtomicU64);

/// A sum spread over per-thread stripes.
#[derive(Default)]
pub struct StripedCounter {
    stripes: [Stripe; OWNED + 1],
}

/// The calling thread's stripe: its own for the first [`OWNED`] threads of the process that
/// count (numbered once, for every counter), the shared last one for later threads.
#[inline]
fn stripe_index() -> usize {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    thread_local! {
        // A const initialiser: read without the lazy-initialisation call of a plain one.
        static STRIPE: Cell<usize> = const { Cell::new(usize::MAX) };
    }
    STRIPE.with(|s| {
        let mut i = s.get();
        if i == usize::MAX {
            i = NEXT.fetch_add(1, Ordering::Relaxed).min(OWNED);
            s.set(i);
        }
        i
    })
}

impl StripedCounter {
    /// Adds `n` on the calling thread's stripe; returns that stripe's previous value (a per-thread
    /// count, for "one in k calls" decisions that need no global order).
    ///
    /// On a stripe the thread owns, a plain load and store: no other thread writes it (but
    /// [`Self::reset`]), so no atomic read-modify-write is needed, and a `lock`-prefixed one is
    /// a full barrier that keeps the evaluation's loads from overlapping the ones before it.
    #[inline]
    pub fn add(&self, n: u64) -> u64 {
        let i = stripe_index();
        let s = &self.stripes[i].0;
        if i < OWNED {
            let v = s.load(Ordering::Relaxed);
            s.store(v.wrapping_add(n), Ordering::Relaxed);
            v
        } else {
            s.fetch_add(n, Ordering::Relaxed)
        }
    }

    /// The total over all stripes.
    pub fn sum(&self) -> u64 {
        self.stripes
            .iter()
            .map(|s| s.0.load(Ordering::Relaxed))
            .sum()
    }

    /// Sets every stripe to zero (while no thread adds: an owner's add racing it may keep its
    /// old count).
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
