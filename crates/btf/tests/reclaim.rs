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
    // A few more pins and evictions let the last epochs pass.
    for i in 0..64u32 {
        c.get(i % nl, (i / nl) % nv).unwrap();
    }
    let live = alive.iter().filter(|w| w.strong_count() > 0).count();
    let st = c.stats();
    assert!(st.evictions > 1000, "{st}");
    assert!(
        live <= 9 + 4 * 9 * 64,
        "{live} of {} looked-up slices are still alive after {} evictions",
        alive.len(),
        st.evictions
    );
}
