//! Slice cache: budget, LRU order, single-flight decoding, agreement with direct decodes under rayon.

use btf::{
    AzimuthConvention, BtfError, DirectionSet, Encoding, SampleKind, Slice, SliceCache, SliceData,
    SliceSource,
};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};

/// An in-memory dataset whose slices are a function of (light, view); counts decodes per slice.
struct Mem {
    lights: DirectionSet,
    views: DirectionSet,
    size: u32,
    decodes: Vec<AtomicU32>,
    delay: std::time::Duration,
    root: PathBuf,
}

impl Mem {
    fn new(delay_ms: u64) -> Mem {
        let lights = DirectionSet::rings(&[(0, 1), (30, 6), (60, 12)]);
        let views = DirectionSet::rings(&[(0, 1), (45, 4)]);
        let n = lights.len() * views.len();
        Mem {
            lights,
            views,
            size: 8,
            decodes: (0..n).map(|_| AtomicU32::new(0)).collect(),
            delay: std::time::Duration::from_millis(delay_ms),
            root: PathBuf::from("mem"),
        }
    }
    fn expected(&self, light: u32, view: u32) -> Vec<u8> {
        (0..self.size * self.size * 3)
            .map(|i| (i * 7 + light * 31 + view * 101) as u8)
            .collect()
    }
}

impl SliceSource for Mem {
    fn lights(&self) -> &DirectionSet {
        &self.lights
    }
    fn views(&self) -> &DirectionSet {
        &self.views
    }
    fn width(&self) -> u32 {
        self.size
    }
    fn height(&self) -> u32 {
        self.size
    }
    fn encoding(&self) -> Encoding {
        Encoding::Linear
    }
    fn convention(&self) -> AzimuthConvention {
        AzimuthConvention::BONN
    }
    fn sample_kind(&self) -> SampleKind {
        SampleKind::U8
    }
    fn decode(&self, light: u32, view: u32) -> Result<Slice, BtfError> {
        self.decodes[(light as usize) * self.views.len() + view as usize]
            .fetch_add(1, Ordering::SeqCst);
        if !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
        Slice::new(
            self.size,
            self.size,
            SliceData::U8(self.expected(light, view)),
            Encoding::Linear,
        )
    }
    fn format_name(&self) -> String {
        "memory".into()
    }
    fn root(&self) -> &Path {
        &self.root
    }
    fn size_on_disk(&self) -> u64 {
        0
    }
}

fn raw(s: &Slice) -> &[u8] {
    match s.data() {
        SliceData::U8(v) => v,
        _ => panic!("u8 expected"),
    }
}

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
