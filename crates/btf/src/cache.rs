//! The memory-bounded slice cache (paper §3.2, DESIGN.md §6).
//!
//! Slices are kept as `Arc<Slice>` in N shards, each an `lru::LruCache` (unbounded, with eviction driven
//! by a byte counter) behind its own `Mutex`, so hits on different shards never contend and no global
//! lock exists on the hit path. One global atomic counts resident bytes, *including* decodes in flight:
//! a miss first reserves the slice's bytes (evicting least-recently-used slices until the reservation
//! fits), then decodes outside any lock. Resident bytes therefore never exceed the budget; the high-water
//! mark is tracked to prove it. Eviction is exact LRU within a shard; across shards the victim shard
//! rotates (with one shard the whole cache is exact LRU).
//!
//! Single flight: the first thread to miss a slice registers an in-flight entry; other threads that miss
//! the same slice wait on its condition variable and share the result, so each miss decodes once.
//!
//! "Resident" counts slices owned by the cache. A slice evicted while a caller still holds its `Arc` lives
//! on until the caller drops it: at most the slices of the evaluations in progress (9 per thread).

use crate::BtfError;
use crate::dataset::SliceSource;
use crate::slice::Slice;
use lru::LruCache;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Counters of a [`SliceCache`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// Calls to `get`.
    pub lookups: u64,
    /// Lookups answered from the cache.
    pub hits: u64,
    /// Lookups that decoded the slice.
    pub misses: u64,
    /// Lookups that waited for another thread's decode of the same slice.
    pub waits: u64,
    /// Slices evicted to make room.
    pub evictions: u64,
    /// Decoded bytes in total.
    pub bytes_decoded: u64,
    /// Time spent decoding, summed over threads.
    pub decode_time: Duration,
    /// Bytes currently owned by the cache (including decodes in flight).
    pub resident_bytes: usize,
    /// The largest `resident_bytes` ever reached.
    pub peak_resident_bytes: usize,
    /// The byte budget.
    pub budget_bytes: usize,
}

impl CacheStats {
    /// hits / lookups (waits count as hits: they did not decode).
    pub fn hit_rate(&self) -> f64 {
        if self.lookups == 0 {
            0.0
        } else {
            (self.hits + self.waits) as f64 / self.lookups as f64
        }
    }
}

impl std::fmt::Display for CacheStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "BTF cache: {} lookups, {:.1}% hits, {} misses, {} waits, {} evictions, {:.1} MiB decoded in {:.2} s, \
             peak {:.1} of {:.1} MiB",
            self.lookups,
            100.0 * self.hit_rate(),
            self.misses,
            self.waits,
            self.evictions,
            self.bytes_decoded as f64 / 1048576.0,
            self.decode_time.as_secs_f64(),
            self.peak_resident_bytes as f64 / 1048576.0,
            self.budget_bytes as f64 / 1048576.0
        )
    }
}

/// A decode in progress; waiters block on `cv` until `done` is set.
struct Flight {
    done: Mutex<Option<Result<Arc<Slice>, BtfError>>>,
    cv: Condvar,
}

struct Shard {
    lru: LruCache<u32, Arc<Slice>>,
    inflight: HashMap<u32, Arc<Flight>>,
    lookups: u64,
    hits: u64,
    waits: u64,
}

/// A shard on its own cache lines, so that two threads locking neighbouring shards do not false-share.
#[repr(align(128))]
struct Padded(Mutex<Shard>);

/// The default number of shards (well above the thread count of the target machines).
pub const DEFAULT_SHARDS: usize = 64;

/// A thread-safe, byte-bounded LRU cache of decoded slices.
pub struct SliceCache {
    source: Arc<dyn SliceSource>,
    shards: Box<[Padded]>,
    views: u32,
    lights: u32,
    slice_bytes: usize,
    budget: usize,
    resident: AtomicUsize,
    peak: AtomicUsize,
    cursor: AtomicUsize,
    misses: AtomicU64,
    evictions: AtomicU64,
    bytes_decoded: AtomicU64,
    decode_nanos: AtomicU64,
}

fn lock(m: &Mutex<Shard>) -> MutexGuard<'_, Shard> {
    // A panic while holding a shard lock leaves the shard consistent (no invariant spans the lock).
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl SliceCache {
    /// A cache over `source` holding at most `budget_bytes` of decoded slices.
    ///
    /// Errors when the budget cannot hold the 9 slices of one evaluation.
    pub fn new(source: Arc<dyn SliceSource>, budget_bytes: usize) -> Result<SliceCache, BtfError> {
        Self::with_shards(source, budget_bytes, DEFAULT_SHARDS)
    }

    /// [`SliceCache::new`] with a chosen number of shards (1 = exact global LRU).
    pub fn with_shards(
        source: Arc<dyn SliceSource>,
        budget_bytes: usize,
        shards: usize,
    ) -> Result<SliceCache, BtfError> {
        let slice_bytes = source.slice_bytes();
        let minimum = 9 * slice_bytes;
        if budget_bytes < minimum {
            return Err(BtfError::BudgetTooSmall {
                budget: budget_bytes,
                minimum,
                slice_bytes,
            });
        }
        let shards = shards.max(1);
        let shards = (0..shards)
            .map(|_| {
                Padded(Mutex::new(Shard {
                    lru: LruCache::unbounded(),
                    inflight: HashMap::new(),
                    lookups: 0,
                    hits: 0,
                    waits: 0,
                }))
            })
            .collect();
        Ok(SliceCache {
            views: source.views().len() as u32,
            lights: source.lights().len() as u32,
            source,
            shards,
            slice_bytes,
            budget: budget_bytes,
            resident: AtomicUsize::new(0),
            peak: AtomicUsize::new(0),
            cursor: AtomicUsize::new(0),
            misses: AtomicU64::new(0),
            evictions: AtomicU64::new(0),
            bytes_decoded: AtomicU64::new(0),
            decode_nanos: AtomicU64::new(0),
        })
    }

    /// The dataset behind the cache.
    pub fn source(&self) -> &Arc<dyn SliceSource> {
        &self.source
    }

    /// The byte budget.
    pub fn budget(&self) -> usize {
        self.budget
    }

    #[inline]
    fn shard(&self, key: u32) -> &Mutex<Shard> {
        // Fibonacci hashing spreads consecutive slice indices over shards.
        let h = (key.wrapping_mul(0x9E37_79B1) as u64 * self.shards.len() as u64) >> 32;
        &self.shards[h as usize].0
    }

    /// Slice (light, view), from the cache or decoded (once, however many threads ask at the same time).
    #[inline]
    pub fn get(&self, light: u32, view: u32) -> Result<Arc<Slice>, BtfError> {
        if light >= self.lights || view >= self.views {
            return Err(BtfError::SliceIndex {
                light,
                view,
                lights: self.lights,
                views: self.views,
            });
        }
        let key = light * self.views + view;
        let shard = self.shard(key);
        let flight = {
            let mut g = lock(shard);
            g.lookups += 1;
            if let Some(s) = g.lru.get(&key) {
                let s = s.clone();
                g.hits += 1;
                return Ok(s);
            }
            if let Some(f) = g.inflight.get(&key) {
                let f = f.clone();
                g.waits += 1;
                drop(g);
                return Self::wait(&f);
            }
            let f = Arc::new(Flight {
                done: Mutex::new(None),
                cv: Condvar::new(),
            });
            g.inflight.insert(key, f.clone());
            f
        };
        self.misses.fetch_add(1, Ordering::Relaxed);
        self.reserve();
        let t = Instant::now();
        let r = self.source.decode(light, view).and_then(|s| {
            if s.bytes() == self.slice_bytes {
                Ok(Arc::new(s))
            } else {
                Err(BtfError::SliceMismatch {
                    path: self.source.slice_path(light, view).unwrap_or_default(),
                    expected: format!("{} bytes decoded", self.slice_bytes),
                    got: format!("{} bytes", s.bytes()),
                })
            }
        });
        self.decode_nanos
            .fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
        {
            let mut g = lock(shard);
            g.inflight.remove(&key);
            match &r {
                Ok(s) => {
                    self.bytes_decoded
                        .fetch_add(self.slice_bytes as u64, Ordering::Relaxed);
                    g.lru.put(key, s.clone());
                }
                Err(_) => {
                    self.resident.fetch_sub(self.slice_bytes, Ordering::AcqRel);
                }
            }
        }
        *flight.done.lock().unwrap_or_else(|p| p.into_inner()) = Some(r.clone());
        flight.cv.notify_all();
        r
    }

    fn wait(f: &Flight) -> Result<Arc<Slice>, BtfError> {
        let mut g = f.done.lock().unwrap_or_else(|p| p.into_inner());
        loop {
            if let Some(r) = g.as_ref() {
                return r.clone();
            }
            g = f.cv.wait(g).unwrap_or_else(|p| p.into_inner());
        }
    }

    /// Reserves one slice's bytes, evicting until it fits.
    fn reserve(&self) {
        let need = self.slice_bytes;
        loop {
            let cur = self.resident.load(Ordering::Acquire);
            if cur + need <= self.budget {
                if self
                    .resident
                    .compare_exchange_weak(cur, cur + need, Ordering::AcqRel, Ordering::Acquire)
                    .is_ok()
                {
                    self.peak.fetch_max(cur + need, Ordering::AcqRel);
                    return;
                }
                continue;
            }
            if !self.evict_one() {
                // Everything resident is a decode in flight: it becomes evictable when it lands.
                std::thread::yield_now();
            }
        }
    }

    /// Evicts the least recently used slice of the next non-empty shard.
    fn evict_one(&self) -> bool {
        let n = self.shards.len();
        let start = self.cursor.fetch_add(1, Ordering::Relaxed) % n;
        for i in 0..n {
            let mut g = lock(&self.shards[(start + i) % n].0);
            if g.lru.pop_lru().is_some() {
                drop(g);
                self.resident.fetch_sub(self.slice_bytes, Ordering::AcqRel);
                self.evictions.fetch_add(1, Ordering::Relaxed);
                return true;
            }
        }
        false
    }

    /// Whether slice (light, view) is resident (does not promote it).
    pub fn contains(&self, light: u32, view: u32) -> bool {
        let key = light * self.views + view;
        lock(self.shard(key)).lru.contains(&key)
    }

    /// Drops every resident slice (statistics are kept).
    pub fn clear(&self) {
        for s in self.shards.iter() {
            let mut g = lock(&s.0);
            let n = g.lru.len();
            g.lru.clear();
            self.resident
                .fetch_sub(n * self.slice_bytes, Ordering::AcqRel);
        }
    }

    /// Resets the counters (not the contents); the peak restarts from the current residency.
    pub fn reset_stats(&self) {
        for s in self.shards.iter() {
            let mut g = lock(&s.0);
            g.lookups = 0;
            g.hits = 0;
            g.waits = 0;
        }
        for a in [
            &self.misses,
            &self.evictions,
            &self.bytes_decoded,
            &self.decode_nanos,
        ] {
            a.store(0, Ordering::Relaxed);
        }
        self.peak
            .store(self.resident.load(Ordering::Acquire), Ordering::Release);
    }

    /// A snapshot of the counters.
    pub fn stats(&self) -> CacheStats {
        let mut s = CacheStats::default();
        for sh in self.shards.iter() {
            let g = lock(&sh.0);
            s.lookups += g.lookups;
            s.hits += g.hits;
            s.waits += g.waits;
        }
        s.misses = self.misses.load(Ordering::Relaxed);
        s.evictions = self.evictions.load(Ordering::Relaxed);
        s.bytes_decoded = self.bytes_decoded.load(Ordering::Relaxed);
        s.decode_time = Duration::from_nanos(self.decode_nanos.load(Ordering::Relaxed));
        s.resident_bytes = self.resident.load(Ordering::Acquire);
        s.peak_resident_bytes = self.peak.load(Ordering::Acquire);
        s.budget_bytes = self.budget;
        s
    }
}
