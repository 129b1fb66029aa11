//! [`Btf`]: a dataset with its direction interpolators and slice cache, evaluated at a source texel and
//! two directions (DESIGN.md §5): 3 light × 3 view slices, weight w_light·w_view, bilinear in space.
//!
//! Two representations sit behind it: decoded slices through the memory-bounded [`SliceCache`]
//! (folders), and resident factors evaluated without expanding a slice ([`Factors`], Bonn
//! `.btf` files). Callers ask [`Btf::eval_taps`] and do not care which.

use crate::BtfError;
use crate::cache::{CacheStats, Guard, SliceCache, pin};
use crate::convention::DatasetMap;
use crate::dataset::{self, SliceSource};
use crate::directions::{DirectionInterpolator, DirectionSet, Interpolation, Weights3, combine};
use crate::factored::Factors;
use crate::slice::{Encoding, Slice};
use crate::ubo2014::Ubo2014File;
use glam::Vec3;
use rayon::prelude::*;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock, Weak};

/// How to open a [`Btf`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BtfOptions {
    /// Slice cache budget in bytes of decoded slices.
    pub cache_budget: usize,
    /// Direction interpolation rule.
    pub interpolation: Interpolation,
    /// Overrides the dataset's channel encoding of integer images.
    pub encoding_override: Option<Encoding>,
}

impl Default for BtfOptions {
    fn default() -> Self {
        BtfOptions {
            cache_budget: 512 << 20,
            interpolation: Interpolation::Delaunay,
            encoding_override: None,
        }
    }
}

/// `v` made unit length, skipping the square root for the (nearly) unit vectors callers pass: the
/// interpolation weights are homogeneous in the query, only the lookup grid needs |v| ≈ 1.
#[inline]
fn unit(v: Vec3) -> Vec3 {
    if (v.length_squared() - 1.0).abs() < 1e-3 {
        v
    } else {
        v.normalize_or_zero()
    }
}

/// Flat channel indices (3 × texel index) of four integer texels in a `w` × `h` slice; coordinates
/// wrap, with an integer division only for the rare ones outside the slice.
#[inline]
fn flat_indices(texels: &[(u32, u32); 4], w: u32, h: u32) -> [usize; 4] {
    texels.map(|(x, y)| {
        let x = if x < w { x } else { x % w };
        let y = if y < h { y } else { y % h };
        (y as usize * w as usize + x as usize) * 3
    })
}

/// The four integer texels around continuous source coordinates (texel i's centre at i + 0.5)
/// and their bilinear weights, wrapped into a `w` × `h` slice: the taps [`SliceSet::bilinear`]
/// reads.
pub fn bilinear_taps(x: f32, y: f32, w: u32, h: u32) -> ([(u32, u32); 4], [f32; 4]) {
    let (fx, fy) = (x - 0.5, y - 0.5);
    let (x0f, y0f) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - x0f, fy - y0f);
    let x0 = (x0f as i64).rem_euclid(w as i64) as u32;
    let y0 = (y0f as i64).rem_euclid(h as i64) as u32;
    let x1 = if x0 + 1 == w { 0 } else { x0 + 1 };
    let y1 = if y0 + 1 == h { 0 } else { y0 + 1 };
    (
        [(x0, y0), (x1, y0), (x0, y1), (x1, y1)],
        [
            (1.0 - tx) * (1.0 - ty),
            tx * (1.0 - ty),
            (1.0 - tx) * ty,
            tx * ty,
        ],
    )
}

/// The interpolator of `set` in `mode`, one per distinct set and mode among the datasets alive:
/// a dataset whose lights and views are the same directions (Bonn's and the demo's are), and
/// datasets measured on the same directions, share one. Building one (its two lookup grids)
/// takes ~20 ms of CPU, which the demo paid four times at start-up, `--smooth` included; the
/// weights are the same (the same interpolator of equal directions).
fn interpolator(set: &DirectionSet, mode: Interpolation) -> Arc<DirectionInterpolator> {
    type Registry = Vec<(DirectionSet, Interpolation, Weak<DirectionInterpolator>)>;
    static ALIVE: Mutex<Registry> = Mutex::new(Vec::new());
    let mut alive = ALIVE.lock().unwrap_or_else(|e| e.into_inner());
    alive.retain(|(_, _, w)| w.strong_count() > 0);
    if let Some(it) = alive
        .iter()
        .find(|(s, m, _)| *m == mode && s == set)
        .and_then(|(_, _, w)| w.upgrade())
    {
        return it;
    }
    let it = Arc::new(DirectionInterpolator::new(set, mode));
    alive.push((set.clone(), mode, Arc::downgrade(&it)));
    it
}

/// Up to nine (light, view, weight) triples; the count says how many are in use.
pub type SliceWeights9 = [(u32, u32, f32); 9];

/// Where evaluations read the data from.
// One per dataset, so the cache's size inline costs nothing; a box would add a load per lookup.
#[allow(clippy::large_enum_variant)]
enum Store {
    /// Decoded slices, through the cache.
    Slices(SliceCache),
    /// Resident factors.
    Factors(Arc<Factors>),
}

/// A measured BTF material.
pub struct Btf {
    source: Arc<dyn SliceSource>,
    store: Store,
    /// Shared with `view` and with other datasets of the same directions ([`interpolator`]).
    light: Arc<DirectionInterpolator>,
    view: Arc<DirectionInterpolator>,
    map: DatasetMap,
    width: u32,
    height: u32,
    mean: OnceLock<Vec3>,
    table: OnceLock<Vec<Vec3>>,
}

/// Up to 9 weighted slices for one (ω_i, ω_o), borrowed from the cache while a [`Guard`] is pinned:
/// evaluate texels with [`SliceSet::texel`] or [`SliceSet::bilinear`].
#[derive(Clone, Copy)]
pub struct SliceSet<'a> {
    slices: [Option<&'a Slice>; 9],
    weights: [f32; 9],
    pairs: [(u32, u32); 9],
    n: usize,
    width: u32,
    height: u32,
}

impl SliceSet<'_> {
    /// The (light, view, weight) triples in use.
    pub fn pairs(&self) -> impl Iterator<Item = (u32, u32, f32)> + '_ {
        (0..self.n).map(|i| (self.pairs[i].0, self.pairs[i].1, self.weights[i]))
    }

    /// Weighted value at integer source texel (sx, sy); coordinates wrap.
    #[inline]
    pub fn texel(&self, sx: i64, sy: i64) -> Vec3 {
        let x = sx.rem_euclid(self.width as i64) as usize;
        let y = sy.rem_euclid(self.height as i64) as usize;
        let i = (y * self.width as usize + x) * 3;
        let mut acc = [0.0f32; 3];
        for k in 0..self.n {
            if let Some(s) = &self.slices[k] {
                let t = s.texel_at(i);
                let w = self.weights[k];
                acc[0] += w * t[0];
                acc[1] += w * t[1];
                acc[2] += w * t[2];
            }
        }
        Vec3::from(acc)
    }

    /// Σ_j w[j] · texel(x_j, y_j) for four integer source texels (coordinates wrap): any filter
    /// whose four taps the caller chose, e.g. bilinear taps that went through a tile map. One storage
    /// dispatch per slice for all four taps.
    #[inline]
    pub fn taps(&self, texels: &[(u32, u32); 4], w: &[f32; 4]) -> Vec3 {
        let idx = flat_indices(texels, self.width, self.height);
        let mut acc = [0.0f32; 3];
        for k in 0..self.n {
            if let Some(s) = self.slices[k] {
                let t = s.taps4(&idx, w);
                let wk = self.weights[k];
                acc[0] += wk * t[0];
                acc[1] += wk * t[1];
                acc[2] += wk * t[2];
            }
        }
        Vec3::from(acc)
    }

    /// Bilinear value at continuous source texel coordinates (texel i's centre at i + 0.5); wraps.
    #[inline]
    pub fn bilinear(&self, x: f32, y: f32) -> Vec3 {
        let (w, h) = (self.width as i64, self.height as i64);
        let fx = x - 0.5;
        let fy = y - 0.5;
        let x0f = fx.floor();
        let y0f = fy.floor();
        let (tx, ty) = (fx - x0f, fy - y0f);
        // Integer division only for coordinates outside the slice (a path tracer's are inside).
        let wrap = |v: i64, n: i64| {
            (if (0..n).contains(&v) {
                v
            } else {
                v.rem_euclid(n)
            }) as usize
        };
        let x0 = wrap(x0f as i64, w);
        let y0 = wrap(y0f as i64, h);
        let x1 = if x0 + 1 == w as usize { 0 } else { x0 + 1 };
        let y1 = if y0 + 1 == h as usize { 0 } else { y0 + 1 };
        let row = self.width as usize;
        let idx = [
            (y0 * row + x0) * 3,
            (y0 * row + x1) * 3,
            (y1 * row + x0) * 3,
            (y1 * row + x1) * 3,
        ];
        let bw = [
            (1.0 - tx) * (1.0 - ty),
            tx * (1.0 - ty),
            (1.0 - tx) * ty,
            tx * ty,
        ];
        let mut acc = [0.0f32; 3];
        for k in 0..self.n {
            if let Some(s) = &self.slices[k] {
                let t = s.taps4(&idx, &bw);
                let wk = self.weights[k];
                acc[0] += wk * t[0];
                acc[1] += wk * t[1];
                acc[2] += wk * t[2];
            }
        }
        Vec3::from(acc)
    }
}

impl Btf {
    /// Opens the dataset at `dir` (see [`dataset::open`]).
    /// A file is read as a Bonn `.btf` ([`Ubo2014File`]): its factors stay resident and
    /// `cache_budget` does not apply.
    pub fn open(dir: &Path, opts: BtfOptions) -> Result<Btf, BtfError> {
        if std::fs::metadata(dir).is_ok_and(|m| !m.is_dir()) {
            return Ok(Btf::from_factored(Arc::new(Ubo2014File::open(dir)?), opts));
        }
        let src = dataset::open_with(dir, opts.encoding_override)?;
        Btf::from_source(Arc::from(src), opts)
    }

    /// A BTF over a factored file: evaluated from its factors, no slice cache.
    pub fn from_factored(file: Arc<Ubo2014File>, opts: BtfOptions) -> Btf {
        let factors = file.factors().clone();
        Btf::with_store(file, Store::Factors(factors), opts)
    }

    /// A BTF over any slice source, through a slice cache of `opts.cache_budget` bytes.
    pub fn from_source(source: Arc<dyn SliceSource>, opts: BtfOptions) -> Result<Btf, BtfError> {
        let cache = SliceCache::new(source.clone(), opts.cache_budget)?;
        Ok(Btf::with_store(source, Store::Slices(cache), opts))
    }

    fn with_store(source: Arc<dyn SliceSource>, store: Store, opts: BtfOptions) -> Btf {
        Btf {
            light: interpolator(source.lights(), opts.interpolation),
            view: interpolator(source.views(), opts.interpolation),
            map: source.convention().matrix(),
            width: source.width(),
            height: source.height(),
            source,
            store,
            mean: OnceLock::new(),
            table: OnceLock::new(),
        }
    }

    /// Slice width in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Slice height in texels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The dataset.
    pub fn source(&self) -> &Arc<dyn SliceSource> {
        &self.source
    }

    /// The slice cache (`None` for factored data, which need none).
    pub fn cache(&self) -> Option<&SliceCache> {
        match &self.store {
            Store::Slices(c) => Some(c),
            Store::Factors(_) => None,
        }
    }

    /// The resident factors of a factored dataset.
    pub fn factors(&self) -> Option<&Arc<Factors>> {
        match &self.store {
            Store::Factors(f) => Some(f),
            Store::Slices(_) => None,
        }
    }

    /// Cache statistics (all zero for factored data).
    pub fn stats(&self) -> CacheStats {
        self.cache().map(SliceCache::stats).unwrap_or_default()
    }

    /// The slice cache, or an error saying the data are factored.
    fn slice_cache(&self) -> Result<&SliceCache, BtfError> {
        self.cache().ok_or_else(|| {
            BtfError::Options(format!(
                "{}: factored data have no slices to borrow; evaluate with Btf::eval_taps",
                self.source.root().display()
            ))
        })
    }

    /// The (light, view, weight) triples for local directions (texture frame, pointing away from the
    /// surface); `None` below the horizon. No slice is loaded.
    #[inline]
    pub fn weights(&self, wi_local: Vec3, wo_local: Vec3) -> Option<(SliceWeights9, usize)> {
        let wl = self.light_weights(wi_local)?;
        let wv = self.view_weights(wo_local)?;
        Some(combine(&wl, &wv))
    }

    /// Interpolation weights of the measured light directions for local ω_i; `None` below the horizon.
    #[inline]
    pub fn light_weights(&self, wi_local: Vec3) -> Option<Weights3> {
        (wi_local.z > 0.0).then(|| self.light.weights(unit(self.map.apply(wi_local))))
    }

    /// [`Btf::light_weights`] of a local ω_i the caller knows to be above the horizon (z > 0):
    /// the weights themselves, written where the caller keeps them (no `Option` to unwrap, whose
    /// copy of the 24 bytes stalled on the lookup's narrower stores).
    #[inline]
    pub fn light_weights_above(&self, wi_local: Vec3) -> Weights3 {
        debug_assert!(wi_local.z > 0.0);
        self.light.weights(unit(self.map.apply(wi_local)))
    }

    /// Interpolation weights of the measured view directions for local ω_o; `None` below the horizon.
    /// A caller evaluating many ω_i for one ω_o computes these once and combines them with
    /// [`Btf::light_weights`] through [`crate::directions::combine`].
    #[inline]
    pub fn view_weights(&self, wo_local: Vec3) -> Option<Weights3> {
        (wo_local.z > 0.0).then(|| self.view.weights(unit(self.map.apply(wo_local))))
    }

    /// Loads the weighted slices for (ω_i, ω_o) in the texture frame, borrowed while `guard` is pinned;
    /// `None` below the horizon.
    #[inline]
    pub fn prepare<'a>(
        &'a self,
        guard: &'a Guard,
        wi_local: Vec3,
        wo_local: Vec3,
    ) -> Result<Option<SliceSet<'a>>, BtfError> {
        let Some((pairs, n)) = self.weights(wi_local, wo_local) else {
            return Ok(None);
        };
        self.slices(guard, &pairs[..n]).map(Some)
    }

    /// The slices of given (light, view, weight) triples (at most 9), borrowed while `guard` is pinned.
    #[inline]
    pub fn slices<'a>(
        &'a self,
        guard: &'a Guard,
        pairs: &[(u32, u32, f32)],
    ) -> Result<SliceSet<'a>, BtfError> {
        let cache = self.slice_cache()?;
        let n = pairs.len().min(9);
        let mut set = SliceSet {
            slices: [None; 9],
            weights: [0.0; 9],
            pairs: [(0, 0); 9],
            n,
            width: self.width,
            height: self.height,
        };
        cache.count(n as u64);
        for (k, &(l, v, w)) in pairs[..n].iter().enumerate() {
            set.slices[k] = Some(cache.fetch(l, v, guard)?);
            set.weights[k] = w;
            set.pairs[k] = (l, v);
        }
        Ok(set)
    }

    /// Starts loading what [`SliceSet::taps`] over these pairs and texels will read (slice headers
    /// and texel lines of resident slices) without waiting for it and without pinning: call it
    /// well before the evaluation, e.g. before tracing the ray whose result the evaluation waits
    /// for, so that the memory latency of 9 scattered slices overlaps that work. Values are
    /// unaffected; slices not resident are left alone.
    #[inline]
    pub fn prefetch(&self, pairs: &[(u32, u32, f32)], texels: &[(u32, u32); 4]) {
        // Resident factors are small and hot: nothing to hide.
        let Store::Slices(cache) = &self.store else {
            return;
        };
        let idx = flat_indices(texels, self.width, self.height);
        for &(l, v, _) in pairs {
            cache.prefetch(l, v, &idx);
        }
    }

    /// Starts loading the spatial rows a factored dataset's evaluation at these four source
    /// texels will read ([`Factors::prefetch_spatial`]); nothing for decoded slices. Never
    /// changes a value.
    #[inline]
    pub fn prefetch_texels(&self, texels: &[(u32, u32); 4]) {
        if let Store::Factors(f) = &self.store {
            f.prefetch_spatial(texels);
        }
    }

    /// Σ_pairs w · Σ_j b[j] · B(pair, texel j): the BTF for weighted (light, view) pairs (from
    /// [`Btf::weights`] or a subset of them) at four integer source texels with weights `b`
    /// (bilinear taps, possibly through a tile map; coordinates wrap). Reads slices through the
    /// cache or blends the factors, whichever the dataset is.
    #[inline]
    pub fn eval_taps(
        &self,
        pairs: &[(u32, u32, f32)],
        texels: &[(u32, u32); 4],
        b: &[f32; 4],
    ) -> Result<Vec3, BtfError> {
        match &self.store {
            Store::Slices(_) => {
                let guard = pin();
                Ok(self.slices(&guard, pairs)?.taps(texels, b))
            }
            Store::Factors(f) => Ok(f.eval(&pairs[..pairs.len().min(9)], texels, b)),
        }
    }

    /// [`Btf::eval_taps`] for the pairs [`combine`] makes of light and view weights: the same
    /// value to the bit, and for factored data without making the pairs.
    #[inline]
    pub fn eval_weights(
        &self,
        lights: &Weights3,
        views: &Weights3,
        texels: &[(u32, u32); 4],
        b: &[f32; 4],
    ) -> Result<Vec3, BtfError> {
        match &self.store {
            Store::Slices(_) => {
                let (pairs, n) = combine(lights, views);
                self.eval_taps(&pairs[..n], texels, b)
            }
            Store::Factors(f) => Ok(f.eval_weights(lights, views, texels, b)),
        }
    }

    /// B(x, ω_i, ω_o) at continuous source texel coordinates (x, y): [`pin`], [`Btf::prepare`], bilinear. Zero below
    /// the horizon. The value includes cos θ_i (DESIGN.md §3).
    #[inline]
    pub fn eval(&self, x: f32, y: f32, wi_local: Vec3, wo_local: Vec3) -> Result<Vec3, BtfError> {
        if let Store::Factors(f) = &self.store {
            let Some((pairs, n)) = self.weights(wi_local, wo_local) else {
                return Ok(Vec3::ZERO);
            };
            let (texels, b) = bilinear_taps(x, y, self.width, self.height);
            return Ok(f.eval(&pairs[..n], &texels, &b));
        }
        let guard = pin();
        Ok(match self.prepare(&guard, wi_local, wo_local)? {
            Some(s) => s.bilinear(x, y),
            None => Vec3::ZERO,
        })
    }

    /// Indices of the slice nearest to frontal light and frontal view.
    pub fn frontal(&self) -> (u32, u32) {
        (
            self.source.lights().most_frontal() as u32,
            self.source.views().most_frontal() as u32,
        )
    }

    /// The slice nearest to frontal light and view, for `--smooth` (through the cache).
    pub fn smooth_slice(&self) -> Result<Arc<Slice>, BtfError> {
        let (l, v) = self.frontal();
        match &self.store {
            Store::Slices(cache) => cache.get(l, v),
            Store::Factors(_) => self.source.decode(l, v).map(Arc::new),
        }
    }

    /// The mean linear RGB of the frontal slice (for `--preview`).
    ///
    /// Taken from the manifest when it records it (no decoding); otherwise the frontal slice is decoded
    /// once, outside the cache, and its mean remembered.
    pub fn mean_color(&self) -> Result<Vec3, BtfError> {
        if let Some(m) = self.mean.get() {
            return Ok(*m);
        }
        let m = match self.source.mean_color_hint() {
            Some(m) => m,
            None => {
                let (l, v) = self.frontal();
                self.source.decode(l, v)?.mean()
            }
        };
        Ok(*self.mean.get_or_init(|| m))
    }

    /// Mean linear RGB of every slice, indexed light · views + view, for importance sampling of lights
    /// and directions.
    ///
    /// From the manifest when recorded (datasets from the virtual gonioreflectometer record it); otherwise computed on the first
    /// call by decoding every slice once in parallel (bypassing the cache, so it does not disturb it):
    /// about as long as reading the dataset once (seconds for 6561 Bonn JPEGs on two cores).
    pub fn mean_reflectance_table(&self) -> Result<&[Vec3], BtfError> {
        if let Some(t) = self.table.get() {
            return Ok(t);
        }
        let t = match self.source.mean_table_hint() {
            Some(t) => t,
            None => {
                let nv = self.source.views().len() as u32;
                let n = self.source.slice_count() as u32;
                (0..n)
                    .into_par_iter()
                    .map(|i| self.source.decode(i / nv, i % nv).map(|s| s.mean()))
                    .collect::<Result<Vec<_>, _>>()?
            }
        };
        Ok(self.table.get_or_init(|| t))
    }

    /// The mean linear RGB of each slice, looked up by (light, view): the
    /// [`Btf::mean_reflectance_table`] without its layout.
    pub fn slice_means(&self) -> Result<SliceMeans<'_>, BtfError> {
        Ok(SliceMeans {
            table: self.mean_reflectance_table()?,
            views: self.source.views().len(),
        })
    }
}

/// Per-slice mean linear RGB of a dataset ([`Btf::slice_means`]).
#[derive(Clone, Copy, Debug)]
pub struct SliceMeans<'a> {
    table: &'a [Vec3],
    views: usize,
}

impl SliceMeans<'_> {
    /// The mean of slice (`light`, `view`), both indices into the dataset's direction sets.
    #[inline]
    pub fn get(&self, light: u32, view: u32) -> Vec3 {
        self.table[light as usize * self.views + view as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Equal direction sets in the same mode share one interpolator while one is alive; another
    /// mode or set gets its own, and one no dataset holds any more is not kept.
    #[test]
    fn equal_direction_sets_share_one_interpolator() {
        let bonn = DirectionSet::bonn();
        let a = interpolator(&bonn, Interpolation::Delaunay);
        let b = interpolator(&DirectionSet::bonn(), Interpolation::Delaunay);
        assert!(Arc::ptr_eq(&a, &b));
        let near = interpolator(&bonn, Interpolation::Nearest3);
        assert!(!Arc::ptr_eq(&a, &near));
        let other = interpolator(
            &DirectionSet::rings(&[(0, 1), (30, 6), (60, 12)]),
            Interpolation::Delaunay,
        );
        assert!(!Arc::ptr_eq(&a, &other));
        let weak = Arc::downgrade(&near);
        drop(near);
        assert!(
            weak.upgrade().is_none(),
            "the registry keeps no interpolator alive"
        );
        // The shared one gives the weights a fresh one gives, to the bit.
        let fresh = DirectionInterpolator::new(&bonn, Interpolation::Delaunay);
        for d in bonn
            .directions()
            .iter()
            .chain(&[Vec3::new(0.3, -0.2, 0.93).normalize()])
        {
            let bits = |w: Weights3| w.map(|(i, x)| (i, x.to_bits()));
            assert_eq!(bits(a.weights(*d)), bits(fresh.weights(*d)));
        }
    }
}
