//! Slice cache: budget, LRU order, single-flight decoding, agreement with direct decodes under rayon.

use btf::{BtfError, SliceCache, SliceSource};
use rayon::prelude::*;
use std::sync::Arc;
use std::sync::atomic::Ordering;

mod mem;
use mem::{Mem, raw};

#[test]
fn budget_below_nine_slices_is_an_error_naming_the_minimum() {
    let m: Arc<dyn SliceSource> = Arc::new(Mem::new(0));
    let sb = m.slice_bytes();
    assert_eq!(sb, 8 * 8 * 3);
    let e = SliceCache::new(m.clone(), 9 * sb - 1)
        .err()
        .expect("too small accepted");
    let msg = e.to_string();
    assert!(matches!(e, BtfError::BudgetTooSmall { minimum, .. } if minimum == 9 * sb));
    assert!(msg.contains(&(9 * sb).to_string()), "{msg}");
    assert!(SliceCache::new(m, 9 * sb).is_ok());
}

#[test]
fn eviction_is_least_recently_used() {
    let m = Arc::new(Mem::new(0));
    let sb = m.slice_bytes();
    let c = SliceCache::new(m.clone(), 9 * sb).unwrap();
    for k in 0..9 {
        c.get(k, 0).unwrap();
    }
    c.get(0, 0).unwrap(); // 1 is now the least recently used
    c.get(9, 0).unwrap();
    assert!(!c.contains(1, 0) && c.contains(0, 0) && c.contains(9, 0));
    c.get(10, 0).unwrap();
    assert!(!c.contains(2, 0) && c.contains(3, 0));
    let s = c.stats();
    assert_eq!((s.lookups, s.hits, s.misses, s.evictions), (12, 1, 11, 2));
    assert_eq!(s.resident_bytes, 9 * sb);
    assert_eq!(m.decodes[0].load(Ordering::SeqCst), 1);
}

#[test]
fn resident_bytes_never_exceed_budget_and_values_match_direct_decodes() {
    let m = Arc::new(Mem::new(0));
    let sb = m.slice_bytes();
    for threads in [1, 4, 8] {
        let budget = 12 * sb + sb / 2;
        let c = SliceCache::new(m.clone(), budget).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (nl, nv) = (m.lights.len() as u32, m.views.len() as u32);
        pool.install(|| {
            (0..20_000u32).into_par_iter().for_each(|i| {
                let h = i.wrapping_mul(2654435761);
                let (l, v) = ((h >> 8) % nl, (h >> 20) % nv);
                // Half the lookups borrow under a guard (the hot path), half take a handle.
                if i % 2 == 0 {
                    let g = btf::pin();
                    let s = c.get_in(l, v, &g).unwrap();
                    assert_eq!(raw(s), &m.expected(l, v)[..]);
                } else {
                    let s = c.get(l, v).unwrap();
                    assert_eq!(raw(&s), &m.expected(l, v)[..]);
                }
                assert!(c.stats().resident_bytes <= budget);
            })
        });
        let st = c.stats();
        assert!(
            st.peak_resident_bytes <= budget,
            "peak {} > budget {budget}",
            st.peak_resident_bytes
        );
        assert!(
            st.peak_resident_bytes >= 12 * sb,
            "the cache should fill up"
        );
        assert!(st.evictions > 0 && st.hits + st.waits + st.misses == st.lookups);
        assert_eq!(st.bytes_decoded, st.misses * sb as u64);
    }
}

#[test]
fn each_distinct_miss_decodes_once() {
    let m = Arc::new(Mem::new(3));
    let sb = m.slice_bytes();
    let n = m.lights.len() * m.views.len();
    let c = SliceCache::new(m.clone(), n * sb).unwrap();
    let nv = m.views.len() as u32;
    // Many threads ask for the same few slices at once (each decode sleeps, so they overlap).
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(8)
        .build()
        .unwrap();
    pool.install(|| {
        (0..400u32).into_par_iter().for_each(|i| {
            let k = i % 20;
            let s = c.get(k / nv, k % nv).unwrap();
            assert_eq!(raw(&s), &m.expected(k / nv, k % nv)[..]);
        })
    });
    for k in 0..20 {
        assert_eq!(
            m.decodes[k].load(Ordering::SeqCst),
            1,
            "slice {k} decoded more than once"
        );
    }
    let st = c.stats();
    assert_eq!(st.misses, 20);
    assert_eq!(st.evictions, 0);
    assert!(st.waits > 0, "no concurrent miss was exercised");
}

#[test]
fn out_of_range_slice_is_an_error() {
    let m = Arc::new(Mem::new(0));
    let c = SliceCache::new(m.clone(), 100 * m.slice_bytes()).unwrap();
    assert!(matches!(c.get(19, 0), Err(BtfError::SliceIndex { .. })));
}
