//! The memory-bounded slice cache (paper §3.2, DESIGN.md §6).
//!
//! A hit must cost a few nanoseconds and write no memory another thread reads: a path tracer asks for
//! nine slices per evaluation, and threads rendering one scene keep asking for the same slices. So the
//! cache is a table with one slot per (light, view): a hit is one atomic pointer load plus a recency
//! stamp that is written only when it changed. No lock, no reference count, no list to relink; the
//! earlier design (sharded `lru::LruCache` behind mutexes, `Arc` clones) spent most of an evaluation on
//! the lock, the LRU relink and the contended reference counts, and did not scale to two threads.
//!
//! Readers are protected by epoch-based reclamation (`crossbeam-epoch`, already in rayon's tree): a
//! caller pins the epoch ([`pin`]) and borrows slices for as long as the guard lives; an evicted slice
//! is freed only once every thread pinned at its eviction has unpinned. Reclamation is
//! process-wide: a thread pinned through a slow decode holds frees back until it unpins, so the memory
//! beyond the budget is at most the slices evicted meanwhile (each eviction hands its free to the
//! global queue at once, so nothing waits in a thread's private bag).
//!
//! Budget: one atomic counts the bytes of slices the cache owns, *including* decodes in flight. A miss
//! first reserves its slice's bytes (evicting until the reservation fits), then decodes outside any
//! lock, so owned bytes never exceed the budget; the high-water mark is tracked to prove it. A slice
//! evicted while an evaluation still reads it lives on until that evaluation's guard is dropped (at most
//! the slices of the evaluations in progress).
//!
//! Eviction is least recently used at the resolution of one miss: a global clock ticks on every miss,
//! a hit stamps its slot with the clock, and the victim is the resident slice with the oldest stamp. So
//! a slice used since the last miss is never evicted before one that was not; among slices used in the
//! same interval between two misses, which goes first is unspecified. Between misses nothing is evicted,
//! so that is the order an LRU list would give wherever it matters less than the lock it costs.
//!
//! Single flight: the first thread to miss a slice registers an in-flight entry; other threads that miss
//! the same slice wait on its condition variable and share the result, so each miss decodes once.

use crate::BtfError;
use crate::dataset::SliceSource;
use crate::slice::Slice;
use crate::striped::StripedCounter;
use crossbeam_epoch as epoch;
use std::collections::HashMap;
use std::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

pub use crossbeam_epoch::Guard;

/// Pins the current thread's epoch: slices borrowed from a cache stay valid while the guard lives.
/// Pinning costs a few nanoseconds; hold a guard per evaluation, not for a whole render (a long-held
/// guard delays freeing evicted slices).
#[inline]
pub fn pin() -> Guard {
    epoch::pin()
}

/// Counters of a [`SliceCache`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// Slice requests.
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

/// One (light, view) pair: the resident slice (from `Arc::into_raw`, the cache's reference) or null,
/// the miss clock at its last use, and where the slice's samples start ([`Slice::prefetch_hint`]).
///
/// The hint sits beside the pointer so that [`SliceCache::prefetch`] learns the texel address from
/// the slot's cache line alone, without a dependent miss on the slice header. It is only ever
/// prefetched, never read through, so a stale hint (the slice was evicted meanwhile) costs a wasted
/// prefetch and nothing else.
struct Slot {
    slice: AtomicPtr<Slice>,
    stamp: AtomicU64,
    hint: AtomicU64,
}

/// A thread-safe, byte-bounded cache of decoded slices with lock-free hits.
pub struct SliceCache {
    source: Arc<dyn SliceSource>,
    slots: Box<[Slot]>,
    views: u32,
    lights: u32,
    slice_bytes: usize,
    budget: usize,
    resident: AtomicUsize,
    peak: AtomicUsize,
    clock: AtomicU64,
    inflight: Mutex<HashMap<u32, Arc<Flight>>>,
    evicting: Mutex<()>,
    /// Striped by thread so that counting writes only the counting thread's cache line. Hits are
    /// lookups minus misses and waits, which the slow path counts.
    lookups: StripedCounter,
    misses: AtomicU64,
    waits: AtomicU64,
    evictions: AtomicU64,
    bytes_decoded: AtomicU64,
    decode_nanos: AtomicU64,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // No invariant spans these locks, so a panic while holding one leaves the data consistent.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl SliceCache {
    /// A cache over `source` holding at most `budget_bytes` of decoded slices.
    ///
    /// Errors when the budget cannot hold the 9 slices of one evaluation.
    pub fn new(source: Arc<dyn SliceSource>, budget_bytes: usize) -> Result<SliceCache, BtfError> {
        let slice_bytes = source.slice_bytes();
        let minimum = 9 * slice_bytes;
        if budget_bytes < minimum {
            return Err(BtfError::BudgetTooSmall {
                budget: budget_bytes,
                minimum,
                slice_bytes,
            });
        }
        let (lights, views) = (source.lights().len() as u32, source.views().len() as u32);
        let slots = (0..lights as usize * views as usize)
            .map(|_| Slot {
                slice: AtomicPtr::new(std::ptr::null_mut()),
                stamp: AtomicU64::new(0),
                hint: AtomicU64::new(0),
            })
            .collect();
        Ok(SliceCache {
            views,
            lights,
            source,
            slots,
            slice_bytes,
            budget: budget_bytes,
            resident: AtomicUsize::new(0),
            peak: AtomicUsize::new(0),
            clock: AtomicU64::new(0),
            inflight: Mutex::new(HashMap::new()),
            evicting: Mutex::new(()),
            lookups: StripedCounter::default(),
            misses: AtomicU64::new(0),
            waits: AtomicU64::new(0),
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

    /// Slice (light, view) as a shared handle, from the cache or decoded (once, however many threads
    /// ask at the same time). Costs a reference-count increment; hot paths use [`SliceCache::get_in`].
    pub fn get(&self, light: u32, view: u32) -> Result<Arc<Slice>, BtfError> {
        let guard = pin();
        let s: *const Slice = self.get_in(light, view, &guard)?;
        // SAFETY: every slice the cache hands out lives in an `Arc` allocation (it came from
        // `Arc::into_raw` or `Arc::as_ptr`) that holds a reference until `guard` is dropped, so the
        // count is positive here and one more reference may be taken.
        unsafe {
            Arc::increment_strong_count(s);
            Ok(Arc::from_raw(s))
        }
    }

    /// Slice (light, view), borrowed for as long as `guard` is pinned: no lock and no reference count on
    /// a hit.
    #[inline]
    pub fn get_in<'a>(
        &'a self,
        light: u32,
        view: u32,
        guard: &'a Guard,
    ) -> Result<&'a Slice, BtfError> {
        let r = self.fetch(light, view, guard);
        self.count(1);
        r
    }

    /// Adds `lookups` requests to the statistics (misses and waits are counted where they happen).
    #[inline]
    pub(crate) fn count(&self, lookups: u64) {
        self.lookups.add(lookups);
    }

    /// Starts loading, into the CPU caches, the header and the given taps' texels of the slice
    /// (light, view) if it is resident; does nothing otherwise (no decode, no statistics). A hint
    /// for a later [`SliceCache::get_in`]: issued well before the reads (before a ray is traced),
    /// it hides their memory latency.
    #[inline]
    pub(crate) fn prefetch(&self, light: u32, view: u32, idx: &[usize; 4]) {
        if light >= self.lights || view >= self.views {
            return;
        }
        let slot = &self.slots[(light * self.views + view) as usize];
        let p = slot.slice.load(Ordering::Relaxed);
        if !p.is_null() {
            crate::slice::prefetch_line(p as usize);
            crate::slice::prefetch_taps(slot.hint.load(Ordering::Relaxed), idx);
        }
    }

    /// [`SliceCache::get_in`] without counting the lookup.
    #[inline]
    pub(crate) fn fetch<'a>(
        &'a self,
        light: u32,
        view: u32,
        guard: &'a Guard,
    ) -> Result<&'a Slice, BtfError> {
        if light >= self.lights || view >= self.views {
            return Err(BtfError::SliceIndex {
                light,
                view,
                lights: self.lights,
                views: self.views,
            });
        }
        let key = light * self.views + view;
        let slot = &self.slots[key as usize];
        let p = slot.slice.load(Ordering::Acquire);
        if !p.is_null() {
            self.touch(slot);
            // SAFETY: a non-null slot holds the cache's reference to a live slice; eviction frees it only
            // through `guard.defer`, after every thread pinned now (this one included) has unpinned.
            return Ok(unsafe { &*p });
        }
        self.fetch_slow(key, light, view, guard)
    }

    #[inline]
    fn touch(&self, slot: &Slot) {
        // Written only when stale, so hot slices' cache lines stay shared between threads.
        let now = self.clock.load(Ordering::Relaxed);
        if slot.stamp.load(Ordering::Relaxed) < now {
            slot.stamp.store(now, Ordering::Relaxed);
        }
    }

    #[cold]
    fn fetch_slow<'a>(
        &'a self,
        key: u32,
        light: u32,
        view: u32,
        guard: &'a Guard,
    ) -> Result<&'a Slice, BtfError> {
        let slot = &self.slots[key as usize];
        let flight = {
            let mut inflight = lock(&self.inflight);
            // Re-check under the lock: an inserter fills the slot before it removes its flight.
            let p = slot.slice.load(Ordering::Acquire);
            if !p.is_null() {
                self.touch(slot);
                // SAFETY: as in `fetch`.
                return Ok(unsafe { &*p });
            }
            if let Some(f) = inflight.get(&key) {
                let f = f.clone();
                drop(inflight);
                self.waits.fetch_add(1, Ordering::Relaxed);
                let arc = Self::wait(&f)?;
                let p = Arc::as_ptr(&arc);
                // Our own reference, dropped when the epoch moves past this guard: the slice stays
                // valid for `'a` even if it is evicted the moment it lands.
                guard.defer(move || drop(arc));
                // SAFETY: `arc` is alive until `guard` unpins.
                return Ok(unsafe { &*p });
            }
            let f = Arc::new(Flight {
                done: Mutex::new(None),
                cv: Condvar::new(),
            });
            inflight.insert(key, f.clone());
            f
        };
        self.misses.fetch_add(1, Ordering::Relaxed);
        let now = self.clock.fetch_add(1, Ordering::Relaxed) + 1;
        self.reserve(guard);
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
        match &r {
            Ok(s) => {
                self.bytes_decoded
                    .fetch_add(self.slice_bytes as u64, Ordering::Relaxed);
                slot.stamp.store(now, Ordering::Relaxed);
                slot.hint.store(s.prefetch_hint(), Ordering::Relaxed);
                slot.slice
                    .store(Arc::into_raw(s.clone()) as *mut Slice, Ordering::Release);
            }
            Err(_) => {
                self.resident.fetch_sub(self.slice_bytes, Ordering::AcqRel);
            }
        }
        lock(&self.inflight).remove(&key);
        *lock(&flight.done) = Some(r.clone());
        flight.cv.notify_all();
        let p = Arc::as_ptr(&r?);
        // SAFETY: `p` is the slot's reference, which eviction frees only after this thread unpins.
        Ok(unsafe { &*p })
    }

    fn wait(f: &Flight) -> Result<Arc<Slice>, BtfError> {
        let mut g = lock(&f.done);
        loop {
            if let Some(r) = g.as_ref() {
                return r.clone();
            }
            g = f.cv.wait(g).unwrap_or_else(|p| p.into_inner());
        }
    }

    /// Reserves one slice's bytes, evicting until it fits.
    fn reserve(&self, guard: &Guard) {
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
            if !self.evict_one(guard) {
                // Everything owned is a decode in flight: it becomes evictable when it lands.
                std::thread::yield_now();
            }
        }
    }

    /// Evicts the resident slice with the oldest stamp. A scan of the slot table: a few microseconds
    /// for Bonn's 6561 pairs, small beside the decode that follows.
    fn evict_one(&self, guard: &Guard) -> bool {
        let _one_evictor = lock(&self.evicting);
        let victim = self
            .slots
            .iter()
            .filter(|s| !s.slice.load(Ordering::Relaxed).is_null())
            .min_by_key(|s| s.stamp.load(Ordering::Relaxed));
        let Some(slot) = victim else {
            return false;
        };
        let released = self.release(slot, guard);
        if released {
            self.evictions.fetch_add(1, Ordering::Relaxed);
        }
        released
    }

    /// Empties `slot` (evictors hold `evicting`, so nobody else empties it meanwhile).
    fn release(&self, slot: &Slot, guard: &Guard) -> bool {
        let p = slot.slice.swap(std::ptr::null_mut(), Ordering::AcqRel);
        if p.is_null() {
            return false;
        }
        // SAFETY: `p` came from `Arc::into_raw` and the slot owned that reference; pinned readers may
        // still hold `&Slice` borrowed from it, so the reference is dropped only after they unpin.
        let arc = unsafe { Arc::from_raw(p) };
        guard.defer(move || drop(arc));
        // Hand the deferred free to the global queue and collect now: left in the thread's bag,
        // evicted slices pile up faster than pinning alone collects them when nearly every
        // evaluation misses (measured: 2 GB resident at a 2 MB budget before this).
        guard.flush();
        self.resident.fetch_sub(self.slice_bytes, Ordering::AcqRel);
        true
    }

    /// Whether slice (light, view) is resident (does not count as a use).
    pub fn contains(&self, light: u32, view: u32) -> bool {
        light < self.lights
            && view < self.views
            && !self.slots[(light * self.views + view) as usize]
                .slice
                .load(Ordering::Acquire)
                .is_null()
    }

    /// Drops every resident slice (statistics are kept; the drops are not counted as evictions).
    pub fn clear(&self) {
        let guard = pin();
        let _one_evictor = lock(&self.evicting);
        for s in self.slots.iter() {
            self.release(s, &guard);
        }
        guard.flush();
    }

    /// Resets the counters (not the contents); the peak restarts from the current residency.
    pub fn reset_stats(&self) {
        self.lookups.reset();
        for a in [
            &self.misses,
            &self.waits,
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
        let misses = self.misses.load(Ordering::Relaxed);
        let waits = self.waits.load(Ordering::Relaxed);
        let counted = self.lookups.sum();
        // A snapshot taken while other threads look up may read a miss before its lookup is counted.
        let lookups = counted.max(misses + waits);
        CacheStats {
            lookups,
            hits: lookups - misses - waits,
            misses,
            waits,
            evictions: self.evictions.load(Ordering::Relaxed),
            bytes_decoded: self.bytes_decoded.load(Ordering::Relaxed),
            decode_time: Duration::from_nanos(self.decode_nanos.load(Ordering::Relaxed)),
            resident_bytes: self.resident.load(Ordering::Acquire),
            peak_resident_bytes: self.peak.load(Ordering::Acquire),
            budget_bytes: self.budget,
        }
    }
}

impl Drop for SliceCache {
    fn drop(&mut self) {
        // `&mut self`: no borrowed slice outlives the cache (they borrow it), so free at once.
        for s in self.slots.iter() {
            let p = s.slice.swap(std::ptr::null_mut(), Ordering::AcqRel);
            if !p.is_null() {
                // SAFETY: the slot's own reference from `Arc::into_raw`.
                drop(unsafe { Arc::from_raw(p) });
            }
        }
    }
}
