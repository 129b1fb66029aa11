//! Regularity of a sample: the lattices it repeats on at every scale (the fine weave, the
//! motif), and whether it is **regular**, **near-regular** or **stochastic**.
//!
//! Everything is read off the normalised 2D autocorrelation of the centred features,
//! `A(τ) = Σ_p ⟨G(p), G(p + τ)⟩ / Σ_p ‖G(p)‖²` (G = F − mean F, summed over every channel),
//! computed by FFT: on the torus (circular lags) when the sample wraps seamlessly, otherwise
//! zero-padded, each lag normalised by its overlap (`A(0) = 1` either way).
//!
//! * **Peaks**: local maxima of A (8-neighbourhood) of height ≥ [`PEAK_MIN`] that rise at least
//!   [`PEAK_DIP`] above the lowest value on the straight segment from the origin (so the
//!   shoulder of the central peak does not count), within half the sample on each axis (a
//!   lattice needs two whole cells in the sample to be seen).
//! * **Lattice** of a set of peaks: the shortest peak a and the shortest peak not collinear with
//!   it, b, Gauss-reduced. Its **regularity** is the smallest autocorrelation at a, b and a + b
//!   (the three shortest lattice vectors; 1 = the sample equals itself shifted by every one of
//!   them, as an exactly periodic pattern does); for a one-dimensional lattice (stripes) the
//!   smaller of A(a) and A(2a).
//! * **Candidates**: for each peak-height level, the lattice of the peaks at least that high.
//! * **Fine lattice**: the candidate of smallest cell with regularity ≥ [`PEAK_MIN`] (the
//!   shortest repeat: a weave). **Strongest lattice**: the candidate of highest regularity.
//! * **Motif lattice**: the candidate of smallest cell with regularity ≥ [`REGULAR_MIN`]. On a sample that wraps seamlessly the sample itself is also a lattice
//!   cell (its autocorrelation at (W, 0) and (0, H) is 1 by construction); it is the motif when
//!   no finer regular lattice explains the sample's **large structure**: the share Λ of the
//!   variance at wavelengths of the sample and half of it (frequencies 0 < max(|kx|, |ky|) ≤ 2
//!   cycles per sample), not counting frequencies of a finer motif lattice. A stationary
//!   stochastic texture whose structure is finer than half the sample has Λ near 0; shapes and
//!   letters as big as the sample have a large Λ. Λ ≥ [`LARGE_STRUCTURE_MIN`] makes the whole
//!   sample the motif (no tile smaller than the sample can hold such structure uncut).
//! * **Class**: regular when a motif lattice exists; near-regular when the strongest lattice has
//!   regularity ≥ [`NEAR_REGULAR_MIN`] (a lattice with stochastic variation: jittered motifs,
//!   threads of varying colour); stochastic otherwise.
//!
//! The thresholds were set from the measurements in DESIGN.md §7 on the test samples.

use std::sync::Arc;

use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};

use crate::FeatureImage;

/// Smallest autocorrelation peak that counts as a repeat.
pub const PEAK_MIN: f32 = 0.3;
/// A peak must rise this much above the lowest autocorrelation between it and the origin.
pub const PEAK_DIP: f32 = 0.1;
/// Regularity (and peak height) from which a lattice is the motif lattice of a regular sample.
pub const REGULAR_MIN: f32 = 0.9;
/// Regularity from which a lattice makes the sample near-regular.
pub const NEAR_REGULAR_MIN: f32 = 0.5;
/// Share of variance at the sample's own scale from which a seamless sample is one motif.
pub const LARGE_STRUCTURE_MIN: f64 = 0.1;

/// How regular a sample is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Regularity {
    /// No lattice worth keeping: the Roller's stochastic enlargement.
    #[default]
    Stochastic,
    /// A lattice with stochastic variation: sources aligned to it, cross seams hide the
    /// variation.
    NearRegular,
    /// The sample repeats (nearly) exactly on its motif lattice: whole motifs are kept.
    Regular,
}

impl Regularity {
    /// Lower-case name, as `btf-trace roll` prints it.
    pub fn name(self) -> &'static str {
        match self {
            Regularity::Stochastic => "stochastic",
            Regularity::NearRegular => "near-regular",
            Regularity::Regular => "regular",
        }
    }
}

/// A lattice of repeats, in texels: basis vectors a and b (b absent for a one-dimensional
/// repeat such as stripes), with the autocorrelation at each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lattice {
    /// First (shortest) basis vector (dx, dy).
    pub a: [i32; 2],
    /// Second basis vector, not collinear with a; `None` for a one-dimensional lattice.
    pub b: Option<[i32; 2]>,
    /// Autocorrelation at a and at b (0 when b is absent).
    pub heights: [f32; 2],
    /// Smallest autocorrelation at a, b and a + b: 1 = exact repeats.
    pub regularity: f32,
    /// Whether this is the sample itself repeating on the torus (a = (W, 0), b = (0, H)).
    pub whole_sample: bool,
}

impl Lattice {
    /// The smallest positive shifts along x and along y that belong to the lattice, if any
    /// (`sample`: the torus the lattice lives on, whose size vectors always belong to it).
    pub fn axis_periods(&self, sample: Option<(usize, usize)>) -> [Option<usize>; 2] {
        let Some(b) = self.b else {
            // One-dimensional: only an axis-aligned a repeats along its axis.
            let [ax, ay] = self.a;
            let px = (ay == 0).then_some(ax.unsigned_abs() as usize);
            let py = (ax == 0).then_some(ay.unsigned_abs() as usize);
            return match sample {
                Some((w, h)) => [
                    Some(px.map_or(w, |p| gcd(p, w))),
                    Some(py.map_or(h, |p| gcd(p, h))),
                ],
                None => [px, py],
            };
        };
        let [ax, ay] = self.a.map(|v| v as i64);
        let [bx, by] = b.map(|v| v as i64);
        let det = (ax * by - ay * bx).abs();
        if det == 0 {
            return [None, None];
        }
        // (p, 0) = m·a + n·b with m = p·by/det, n = −p·ay/det integers.
        let g = |d: i64, v: i64| (d / gcd_i(d, v.abs())) as usize;
        let px = lcm(g(det, by), g(det, ay));
        let py = lcm(g(det, bx), g(det, ax));
        match sample {
            Some((w, h)) => [Some(gcd(px, w)), Some(gcd(py, h))],
            None => [Some(px), Some(py)],
        }
    }

    /// Area of a lattice cell in texels² (`None` for a one-dimensional lattice).
    pub fn cell_area(&self) -> Option<u64> {
        let b = self.b?;
        Some((self.a[0] as i64 * b[1] as i64 - self.a[1] as i64 * b[0] as i64).unsigned_abs())
    }

    /// Whether frequency (kx, ky), in cycles per `w × h` sample, is a frequency of this lattice
    /// (a plane wave that the lattice's shifts leave unchanged).
    fn passes(&self, kx: i64, ky: i64, w: usize, h: usize) -> bool {
        let on = |v: [i32; 2]| {
            // kx·vx/w + ky·vy/h must be an integer.
            let num = kx * v[0] as i64 * h as i64 + ky * v[1] as i64 * w as i64;
            num.rem_euclid((w * h) as i64) == 0
        };
        on(self.a) && self.b.is_none_or(on)
    }
}

fn vector(v: [i32; 2]) -> String {
    format!("({}, {})", v[0], v[1])
}

impl std::fmt::Display for Lattice {
    /// Basis and regularity, e.g. `a = (48, 0), b = (24, 48) texels, regularity 0.98`.
    fn fmt(&self, out: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.whole_sample {
            return write!(
                out,
                "the whole sample ({} × {} texels, repeating on its torus)",
                self.a[0],
                self.b.map_or(0, |b| b[1])
            );
        }
        match self.b {
            Some(b) => write!(
                out,
                "a = {}, b = {} texels, regularity {:.2}",
                vector(self.a),
                vector(b),
                self.regularity
            ),
            None => write!(
                out,
                "a = {} texels (one-dimensional), regularity {:.2}",
                vector(self.a),
                self.regularity
            ),
        }
    }
}

/// Everything the regularity analysis found (stored in the report, printed by `roll`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LatticeReport {
    /// Regular, near-regular or stochastic.
    pub class: Regularity,
    /// The shortest lattice of autocorrelation peaks (the fine weave), if any.
    pub fine: Option<Lattice>,
    /// The most regular lattice (the one a near-regular sample is near to), if any.
    pub strongest: Option<Lattice>,
    /// The motif lattice (regular samples only).
    pub motif: Option<Lattice>,
    /// Share of the variance at the sample's own scale not explained by a finer motif
    /// lattice (see the module docs); computed on seamless samples only, else 0.
    pub large_structure: f64,
    /// Number of autocorrelation peaks found.
    pub peaks: u32,
}

impl LatticeReport {
    /// Why the sample is in its class, with the measure and the threshold.
    pub fn explain(&self) -> String {
        let strongest = self.strongest.as_ref().map_or(0.0, |l| l.regularity);
        match (self.class, &self.motif) {
            (Regularity::Regular, Some(m)) if m.whole_sample => format!(
                "the sample wraps seamlessly and {:.0} % of its variance is structure as large as the sample \
                 (≥ {:.0} %, not explained by a finer regular lattice): it is one motif",
                100.0 * self.large_structure,
                100.0 * LARGE_STRUCTURE_MIN
            ),
            (Regularity::Regular, Some(m)) => format!(
                "it equals itself shifted by its motif lattice vectors: regularity {:.2} ≥ {REGULAR_MIN}",
                m.regularity
            ),
            (Regularity::NearRegular, _) => format!(
                "its strongest lattice has regularity {strongest:.2}, in {NEAR_REGULAR_MIN}..{REGULAR_MIN}: \
                 a lattice with stochastic variation"
            ),
            _ => format!(
                "no lattice with regularity ≥ {NEAR_REGULAR_MIN} (strongest {strongest:.2}) and no seamless \
                 sample-sized structure (Λ = {:.2})",
                self.large_structure
            ),
        }
    }
}

/// Normalised 2D autocorrelation of a feature image on a lag grid.
#[derive(Clone, Debug)]
pub struct Autocorrelation2 {
    /// Sample columns.
    pub width: usize,
    /// Sample rows.
    pub height: usize,
    /// Circular lags (the sample read on the torus) or linear ones.
    pub toroidal: bool,
    nx: usize,
    ny: usize,
    values: Vec<f32>,
    /// Power spectrum (unnormalised), `nx × ny`, only on the torus.
    power: Vec<f64>,
}

type Plan = Arc<dyn Fft<f64>>;

fn fft2(buf: &mut [Complex<f64>], nx: usize, ny: usize, row: &Plan, col: &Plan) {
    row.process(buf);
    let mut t = vec![Complex::new(0.0, 0.0); nx * ny];
    for y in 0..ny {
        for x in 0..nx {
            t[x * ny + y] = buf[y * nx + x];
        }
    }
    col.process(&mut t);
    for x in 0..nx {
        for y in 0..ny {
            buf[y * nx + x] = t[x * ny + y];
        }
    }
}

impl Autocorrelation2 {
    /// The autocorrelation of `f`, circular when `toroidal`.
    pub fn new(f: &FeatureImage, toroidal: bool) -> Autocorrelation2 {
        let (w, h, c) = (f.width, f.height, f.channels);
        let (nx, ny) = if toroidal {
            (w, h)
        } else {
            ((2 * w).next_power_of_two(), (2 * h).next_power_of_two())
        };
        let mut mean = vec![0.0f64; c];
        for t in f.data.chunks(c) {
            for (m, &v) in mean.iter_mut().zip(t) {
                *m += v as f64;
            }
        }
        mean.iter_mut().for_each(|m| *m /= (w * h) as f64);
        let mut planner = FftPlanner::<f64>::new();
        let (row, col) = (planner.plan_fft_forward(nx), planner.plan_fft_forward(ny));
        let (irow, icol) = (planner.plan_fft_inverse(nx), planner.plan_fft_inverse(ny));
        // Two real channels per complex transform: for z = g₀ + i·g₁,
        // |G₀(k)|² + |G₁(k)|² = (|Z(k)|² + |Z(−k)|²) / 2.
        let pairs: Vec<usize> = (0..c.div_ceil(2)).collect();
        let power = pairs
            .par_iter()
            .map(|&p| {
                let (c0, c1) = (2 * p, 2 * p + 1);
                let mut z = vec![Complex::new(0.0, 0.0); nx * ny];
                for y in 0..h {
                    for x in 0..w {
                        let t = f.texel(x, y);
                        let re = t[c0] as f64 - mean[c0];
                        let im = if c1 < c { t[c1] as f64 - mean[c1] } else { 0.0 };
                        z[y * nx + x] = Complex::new(re, im);
                    }
                }
                fft2(&mut z, nx, ny, &row, &col);
                let mut pw = vec![0.0f64; nx * ny];
                for ky in 0..ny {
                    for kx in 0..nx {
                        let m = ((ny - ky) % ny) * nx + (nx - kx) % nx;
                        pw[ky * nx + kx] = 0.5 * (z[ky * nx + kx].norm_sqr() + z[m].norm_sqr());
                    }
                }
                pw
            })
            .reduce(
                || vec![0.0f64; nx * ny],
                |mut a, b| {
                    a.iter_mut().zip(&b).for_each(|(u, v)| *u += v);
                    a
                },
            );
        let mut r: Vec<Complex<f64>> = power.iter().map(|&p| Complex::new(p, 0.0)).collect();
        fft2(&mut r, nx, ny, &irow, &icol);
        let zero = r[0].re;
        let mut values = vec![0.0f32; nx * ny];
        if zero > 0.0 {
            let n0 = (w * h) as f64;
            for ly in 0..ny {
                for lx in 0..nx {
                    let v = r[ly * nx + lx].re / zero;
                    values[ly * nx + lx] = if toroidal {
                        v as f32
                    } else {
                        // Linear lags: normalise by the overlap of the sample with its shift.
                        let dx = if lx < nx / 2 { lx } else { nx - lx };
                        let dy = if ly < ny / 2 { ly } else { ny - ly };
                        if dx >= w || dy >= h {
                            0.0
                        } else {
                            (v * n0 / ((w - dx) * (h - dy)) as f64) as f32
                        }
                    };
                }
            }
        }
        Autocorrelation2 {
            width: w,
            height: h,
            toroidal,
            nx,
            ny,
            values,
            power: if toroidal { power } else { Vec::new() },
        }
    }

    /// A at lag (dx, dy); 0 outside the lags the sample has (linear case).
    pub fn at(&self, dx: i64, dy: i64) -> f32 {
        let (w, h) = (self.width as i64, self.height as i64);
        if !self.toroidal && (dx.abs() >= w || dy.abs() >= h) {
            return 0.0;
        }
        let x = dx.rem_euclid(self.nx as i64) as usize;
        let y = dy.rem_euclid(self.ny as i64) as usize;
        self.values[y * self.nx + x]
    }

    /// Lags searched for peaks: |dx| ≤ W/2, |dy| ≤ H/2, in the half plane dy > 0 or
    /// (dy = 0, dx > 0).
    fn half_plane(&self) -> impl Iterator<Item = (i64, i64)> + '_ {
        let (hx, hy) = ((self.width / 2) as i64, (self.height / 2) as i64);
        (0..=hy).flat_map(move |dy| {
            (-hx..=hx)
                .filter(move |&dx| dy > 0 || dx > 0)
                .map(move |dx| (dx, dy))
        })
    }

    /// The autocorrelation peaks (see the module docs), as (dx, dy, height).
    pub fn peaks(&self) -> Vec<(i64, i64, f32)> {
        let lags: Vec<(i64, i64)> = self.half_plane().collect();
        lags.par_iter()
            .filter_map(|&(dx, dy)| {
                let v = self.at(dx, dy);
                if v < PEAK_MIN || dx * dx + dy * dy < 4 {
                    return None;
                }
                for oy in -1..=1 {
                    for ox in -1..=1 {
                        if (ox, oy) != (0, 0) && self.at(dx + ox, dy + oy) > v {
                            return None;
                        }
                    }
                }
                // Lowest value on the segment from the origin.
                let steps = dx.abs().max(dy.abs());
                let mut lowest = f32::INFINITY;
                for s in 1..steps {
                    let x = (dx as f64 * s as f64 / steps as f64).round() as i64;
                    let y = (dy as f64 * s as f64 / steps as f64).round() as i64;
                    lowest = lowest.min(self.at(x, y));
                }
                (lowest <= v - PEAK_DIP).then_some((dx, dy, v))
            })
            .collect()
    }

    /// Share of the variance at frequencies 0 < max(|kx|, |ky|) ≤ 2 cycles per sample that
    /// `except` (a finer lattice) does not pass. Torus only; 0 otherwise.
    pub fn large_structure(&self, except: Option<&Lattice>) -> f64 {
        if !self.toroidal || self.power.is_empty() {
            return 0.0;
        }
        let (nx, ny) = (self.nx, self.ny);
        let total: f64 = self.power.iter().skip(1).sum();
        if total <= 0.0 {
            return 0.0;
        }
        let mut low = 0.0;
        for ky in -2i64..=2 {
            for kx in -2i64..=2 {
                if (kx, ky) == (0, 0) || kx.abs() * 2 > nx as i64 || ky.abs() * 2 > ny as i64 {
                    continue;
                }
                if except.is_some_and(|l| l.passes(kx, ky, nx, ny)) {
                    continue;
                }
                let i = ky.rem_euclid(ny as i64) as usize * nx + kx.rem_euclid(nx as i64) as usize;
                low += self.power[i];
            }
        }
        (low / total).min(1.0)
    }

    /// The Gauss-reduced lattice of `peaks` (shortest, then shortest non-collinear).
    pub fn lattice_of(&self, peaks: &[(i64, i64, f32)]) -> Option<Lattice> {
        let len = |v: (i64, i64)| v.0 * v.0 + v.1 * v.1;
        let mut sorted: Vec<(i64, i64, f32)> = peaks.to_vec();
        sorted.sort_by(|p, q| {
            len((p.0, p.1))
                .cmp(&len((q.0, q.1)))
                .then(q.2.total_cmp(&p.2))
                .then((p.1, p.0).cmp(&(q.1, q.0)))
        });
        let &(ax, ay, _) = sorted.first()?;
        let b = sorted
            .iter()
            .find(|p| ax * p.1 - ay * p.0 != 0)
            .map(|p| (p.0, p.1));
        let (mut a, mut b) = ((ax, ay), b);
        if let Some(bv) = b.as_mut() {
            // Lagrange–Gauss reduction: a and b become the two shortest independent vectors.
            loop {
                if len(*bv) < len(a) {
                    std::mem::swap(&mut a, bv);
                }
                let dot = a.0 * bv.0 + a.1 * bv.1;
                // Reduced once |a·b| ≤ |a|²/2 (a tie, as in a brick lattice, must stop too).
                if 2 * dot.abs() <= len(a) {
                    break;
                }
                let m = (dot as f64 / len(a) as f64).round() as i64;
                *bv = (bv.0 - m * a.0, bv.1 - m * a.1);
            }
            // Canonical orientation: upper half plane.
            for v in [&mut a, bv] {
                if v.1 < 0 || (v.1 == 0 && v.0 < 0) {
                    *v = (-v.0, -v.1);
                }
            }
        }
        let ha = self.at(a.0, a.1);
        let (hb, regularity) = match b {
            Some(bv) => {
                let hb = self.at(bv.0, bv.1);
                let sum = (a.0 + bv.0, a.1 + bv.1);
                let diff = (a.0 - bv.0, a.1 - bv.1);
                let third = if len(sum) <= len(diff) { sum } else { diff };
                (hb, ha.min(hb).min(self.at(third.0, third.1)))
            }
            // A one-dimensional repeat must also hold at twice its vector, which a chance
            // peak of a stochastic texture does not.
            None => (0.0, ha.min(self.at(2 * a.0, 2 * a.1))),
        };
        Some(Lattice {
            a: [a.0 as i32, a.1 as i32],
            b: b.map(|v| [v.0 as i32, v.1 as i32]),
            heights: [ha, hb],
            regularity,
            whole_sample: false,
        })
    }
}

/// Analyses the regularity of `f` (read on the torus when `toroidal`).
pub fn analyse_lattices(f: &FeatureImage, toroidal: bool) -> LatticeReport {
    let ac = Autocorrelation2::new(f, toroidal);
    lattices_from(&ac)
}

/// Peak-height levels tried when building candidate lattices.
const MAX_LEVELS: usize = 24;

/// [`analyse_lattices`] on a computed autocorrelation.
pub fn lattices_from(ac: &Autocorrelation2) -> LatticeReport {
    let peaks = ac.peaks();
    // One candidate lattice per peak-height level: the lattice of the peaks at least that
    // high. High levels give the lattice of the strongest repeats (the motif), low levels
    // the shortest repeat (the fine weave), whatever weak peaks a motif's inner structure adds.
    let mut levels: Vec<f32> = peaks
        .iter()
        .map(|p| (p.2 * 100.0).floor() / 100.0)
        .collect();
    levels.sort_by(|a, b| b.total_cmp(a));
    levels.dedup();
    levels.truncate(MAX_LEVELS);
    let mut cands: Vec<Lattice> = Vec::new();
    for &th in &levels {
        let above: Vec<(i64, i64, f32)> = peaks.iter().copied().filter(|p| p.2 >= th).collect();
        if let Some(l) = ac.lattice_of(&above)
            && !cands.iter().any(|c| c.a == l.a && c.b == l.b)
        {
            cands.push(l);
        }
    }
    // Cell size for ordering; a one-dimensional lattice's cell spans the sample.
    let extent = ac.width.max(ac.height) as u64;
    let area = |l: &Lattice| {
        l.cell_area()
            .unwrap_or((l.a[0].unsigned_abs().max(l.a[1].unsigned_abs()) as u64) * extent)
    };
    let fine = cands
        .iter()
        .filter(|l| l.regularity >= PEAK_MIN)
        .min_by_key(|l| area(l))
        .cloned();
    let strongest = cands
        .iter()
        .max_by(|x, y| {
            x.regularity
                .total_cmp(&y.regularity)
                .then(area(y).cmp(&area(x)))
        })
        .cloned();
    let sub_motif = cands
        .iter()
        .filter(|l| l.b.is_some() && l.regularity >= REGULAR_MIN)
        .min_by_key(|l| area(l))
        .cloned();
    let large_structure = ac.large_structure(sub_motif.as_ref());
    let motif = if ac.toroidal && large_structure >= LARGE_STRUCTURE_MIN {
        Some(Lattice {
            a: [ac.width as i32, 0],
            b: Some([0, ac.height as i32]),
            heights: [1.0, 1.0],
            regularity: 1.0,
            whole_sample: true,
        })
    } else {
        sub_motif
    };
    let class = if motif.is_some() {
        Regularity::Regular
    } else if strongest
        .as_ref()
        .is_some_and(|l| l.regularity >= NEAR_REGULAR_MIN)
    {
        Regularity::NearRegular
    } else {
        Regularity::Stochastic
    };
    LatticeReport {
        class,
        fine,
        strongest,
        motif,
        large_structure,
        peaks: peaks.len() as u32,
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

fn gcd_i(a: i64, b: i64) -> i64 {
    if b == 0 { a } else { gcd_i(b, a % b) }
}

fn lcm(a: usize, b: usize) -> usize {
    if a == 0 || b == 0 {
        0
    } else {
        a / gcd(a, b) * b
    }
}
