//! Reclamation of evicted slices, in a test binary of its own: epoch-based reclamation is
//! process-wide, and a thread of another test pinned through a slow decode would hold every epoch
//! (and so every free) back meanwhile.

mod mem;
use btf::{Slice, SliceCache, SliceSource};
use mem::Mem;
use rayon::prelude::*;
use std::sync::Arc;

/// Evicted slices are freed soon after, not kept by the reclamation scheme: at the minimum budget
/// with a miss on nearly every lookup, few of thousands of evicted slices are still alive.
#[test]
fn evicted_slices_are_freed_not_hoarded() {
    let m = Arc::new(Mem::new(0));
    let sb = m.slice_bytes();
    let c = SliceCache::new(m.clone(), 9 * sb).unwrap();
    let (nl, nv) = (m.lights.len() as u32, m.views.len() as u32);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    // As a render does: one pin per evaluation, nine lookups (nine evictions) under it.
    let alive: Vec<std::sync::Weak<Slice>> = pool.install(|| {
        (0..2000u32)
            .into_par_iter()
            .flat_map_iter(|i| {
                let _evaluation = btf::pin();
                (0..9u32)
                    .map(|j| {
                        let k = (i * 9 + j).wrapping_mul(2654435761) >> 7;
                        Arc::downgrade(&c.get(k % nl, (k / nl) % nv).unwrap())
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    });
    // During the run a worker preempted while pinned holds every free back (the machine's load
    // decides how many), so this bound is loose: a cache that hoarded would keep all of them.
    let live_during = distinct_alive(&alive);
    let st = c.stats();
    assert!(st.evictions > 1000, "{st}");
    assert!(
        live_during < alive.len() / 2,
        "{live_during} of {} looked-up slices are still alive right after {} evictions",
        alive.len(),
        st.evictions
    );
    // Nothing is pinned now, so every flush may advance the epoch. Each collection frees a bounded
    // number of queued bags (crossbeam-epoch: eight), and evictions flush one bag each, so
    // draining takes many rounds; flushing every worker first hands over their local bags. Then
    // only the cache's own nine slices may stay, however the threads were scheduled.
    pool.broadcast(|_| btf::pin().flush());
    for _ in 0..50_000 {
        btf::pin().flush();
        if distinct_alive(&alive) <= 9 {
            break;
        }
    }
    let live = distinct_alive(&alive);
    assert!(
        live <= 9,
        "{live} of {} looked-up slices are still alive after every thread flushed ({} evictions)",
        alive.len(),
        st.evictions
    );
}

/// Slices still allocated, each counted once (a resident slice looked up twice has two entries).
fn distinct_alive(alive: &[std::sync::Weak<Slice>]) -> usize {
    alive
        .iter()
        .filter(|w| w.strong_count() > 0)
        .map(|w| w.as_ptr() as usize)
        .collect::<std::collections::HashSet<_>>()
        .len()
}
