//! The dispatched kernels against a plain scalar decode of random factors: every colour model,
//! per-channel and shared sides, K from 1 to 40 (specialised and generic kernels), cosine flag
//! 0 and 1, wrapped texels, 1 to 9 pairs; and the half layout ([`Factors::pack_half`])
//! against the f32 layout of the same values, to the bit.

use super::*;
use proptest::prelude::*;

/// A small deterministic generator for the factor values.
struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

#[derive(Debug, Clone)]
struct Case {
    k: [usize; 3],
    /// 0: both sides per channel (DFMF), 1: angular shared, 2: spatial shared (FMF).
    sharing: u8,
    model: i32,
    cosine_flag: bool,
    lights: usize,
    views: usize,
    width: u32,
    height: u32,
    seed: u64,
    /// Which sides (angular, spatial) hold only values that are exactly halves.
    half: [bool; 2],
    /// A side (0 angular, 1 spatial) given one value that is not a half, at this index into
    /// its used values.
    poison: Option<(usize, usize)>,
}

fn model(code: i32, r: &mut Rng) -> ColorModel {
    let m = [
        [r.f(), r.f(), r.f()],
        [r.f(), r.f(), r.f()],
        [r.f(), r.f(), r.f()],
    ];
    ColorModel::from_code(code, m, [r.f(), r.f(), r.f()]).unwrap()
}

fn build(c: &Case) -> Factors {
    let mut r = Rng(c.seed | 1);
    let k = if c.sharing == 0 { c.k } else { [c.k[0]; 3] };
    let kp = padded(*k.iter().max().unwrap());
    let model = model(c.model, &mut r);
    // Logarithmic models exponentiate the dot products: keep them moderate.
    let scale = if model.is_linear() { 1.0 } else { 0.3 };
    let mut fill = |which: usize, rows: usize, shared: bool| {
        let mut side = Side::zeros(rows, kp, shared);
        let (stride, offset) = (side.stride, side.offset);
        let data = side.data_mut();
        let mut used = Vec::new();
        for row in 0..rows {
            for ch in 0..if shared { 1 } else { 3 } {
                for i in 0..k[ch] {
                    let v = scale * r.f();
                    let at = row * stride + offset[ch] + i;
                    data[at] = if c.half[which] {
                        half::f16::from_f32(v).to_f32()
                    } else {
                        v
                    };
                    used.push(at);
                }
            }
        }
        if let Some((side_index, i)) = c.poison
            && side_index == which
        {
            // Halfway between two halves: not one itself.
            let at = used[i % used.len()];
            let h = half::f16::from_f32(data[at]);
            let next = half::f16::from_bits(h.to_bits() + 1).to_f32();
            data[at] = 0.5 * (h.to_f32() + next);
        }
        side
    };
    let angular = fill(0, c.lights * c.views, c.sharing & 1 == 1);
    let spatial = fill(1, c.width as usize * c.height as usize, c.sharing & 2 == 2);
    let cos_light = (!c.cosine_flag).then(|| (0..c.lights).map(|_| r.f().abs()).collect());
    let mut f = Factors {
        k,
        kp,
        kernels: Kernels::select(kp, &angular, &spatial),
        angular,
        spatial,
        model,
        cos_light,
        lights: c.lights,
        width: c.width,
        height: c.height,
    };
    f.pack_half();
    f
}

/// Σ_pairs Σ_taps w · b · decode(Σ_i a_i s_i), straight from the stored values, in f64 sums,
/// and a bound on the magnitudes involved (for the tolerance).
fn reference(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> ([f64; 3], f64) {
    let f = &f.to_f32_sides();
    let (a, s) = (f.angular.data(), f.spatial.data());
    let mut out = [0f64; 3];
    let mut mag = 0f64;
    for &(l, v, w) in pairs {
        let ar = l as usize + f.lights * v as usize;
        let w = w as f64 * f.cos_light.as_ref().map_or(1.0, |c| c[l as usize] as f64);
        for (&(x, y), &bw) in texels.iter().zip(b) {
            let sr = (x % f.width) as usize + f.width as usize * (y % f.height) as usize;
            let mut c = [0f32; 3];
            let mut abs = 0f64;
            for (ch, out) in c.iter_mut().enumerate() {
                let (ao, so) = (f.angular.offset[ch], f.spatial.offset[ch]);
                let mut d = 0f64;
                for i in 0..f.k[ch] {
                    let p = a[ar * f.angular.stride + ao + i] as f64
                        * s[sr * f.spatial.stride + so + i] as f64;
                    d += p;
                    abs += p.abs();
                }
                *out = d as f32;
            }
            let dec = f.model.decode(c);
            let (off, lin) = (f.model.offset(), f.model.is_linear());
            let size = if lin {
                // |L·c + o| ≤ 3·max|L| Σ|c| + |o|; the matrices' entries are below 2.1.
                6.5 * abs + off.iter().map(|o| o.abs() as f64).sum::<f64>()
            } else {
                // exp(d + δ) ≈ exp(d)(1 + δ), δ ≲ ε Σ|a s|.
                (dec.iter().map(|d| d.abs() as f64).sum::<f64>() + 1e-3) * (1.0 + abs)
            };
            mag += (w * bw as f64).abs() * size;
            for ch in 0..3 {
                out[ch] += w * bw as f64 * dec[ch] as f64;
            }
        }
    }
    (out, mag)
}

fn case() -> impl Strategy<Value = Case> {
    (
        (1usize..=40, 1usize..=40, 1usize..=40, 0u8..3),
        prop::sample::select(vec![0, 1, 3, 4, 9, 10, 11, 12]),
        any::<bool>(),
        (1usize..6, 1usize..6, 1u32..6, 1u32..6),
        (any::<u64>(), any::<[bool; 2]>()),
    )
        .prop_map(
            |(
                (k0, k1, k2, sharing),
                model,
                cosine_flag,
                (lights, views, width, height),
                (seed, half),
            )| {
                Case {
                    k: [k0, k1, k2],
                    sharing,
                    model,
                    cosine_flag,
                    lights,
                    views,
                    width,
                    height,
                    seed,
                    half,
                    poison: None,
                }
            },
        )
}

/// Cases for the half layout: every specialised padded K (8, 16, 24, 32: each channel's K
/// within 7 of it), every sharing (both shared too), each side of half values or not, and now
/// and then one value that is not a half.
fn half_case() -> impl Strategy<Value = Case> {
    (
        (
            prop::sample::select(vec![8usize, 16, 24, 32]),
            [0usize..8, 0usize..8],
            0u8..4,
        ),
        prop::sample::select(vec![0, 1, 3, 4, 9, 10, 11, 12]),
        any::<bool>(),
        (1usize..6, 1usize..6, 1u32..6, 1u32..6),
        (any::<u64>(), any::<[bool; 2]>()),
        prop::option::weighted(0.25, (0usize..2, any::<usize>())),
    )
        .prop_map(
            |(
                (kp, [d1, d2], sharing),
                model,
                cosine_flag,
                (lights, views, width, height),
                (seed, half),
                poison,
            )| {
                // Channel 0 at kp exactly (shared sides use its K), so the padded size is kp.
                Case {
                    k: [kp, kp - d1, kp - d2],
                    sharing,
                    model,
                    cosine_flag,
                    lights,
                    views,
                    width,
                    height,
                    seed,
                    half,
                    poison,
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn kernels_equal_a_scalar_decode(
        c in case(),
        picks in prop::collection::vec((0u32..100, 0u32..100, 0f32..1.0), 1..=9),
        taps in prop::array::uniform4((0u32..20, 0u32..20, 0f32..1.0)),
    ) {
        let f = build(&c);
        let pairs: Vec<_> = picks
            .iter()
            .map(|&(l, v, w)| (l % c.lights as u32, v % c.views as u32, w))
            .collect();
        let texels = taps.map(|(x, y, _)| (x, y));
        let b = taps.map(|(_, _, w)| w);
        let (want, mag) = reference(&f, &pairs, &texels, &b);
        let tol = 1e-5 * mag + 1e-30;
        for (name, got) in [
            (f.kernel_name(), f.eval(&pairs, &texels, &b)),
            ("portable", f.eval_portable(&pairs, &texels, &b)),
        ] {
            for ch in 0..3 {
                let err = (got[ch] as f64 - want[ch]).abs();
                prop_assert!(
                    err <= tol,
                    "{name}: channel {ch}: {} vs {} (tolerance {tol:e}) for {c:?}",
                    got[ch],
                    want[ch]
                );
            }
        }
    }
}

/// The fast kernels are the ones in use on a CPU that has them, for every specialised size and
/// sharing, and the generic one beyond K = 32.
#[test]
fn avx2_kernels_chosen_where_available() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        for kp in [8, 16, 24, 32] {
            for (a, s) in [(false, false), (true, false), (false, true)] {
                let (sa, ss) = (Side::zeros(2, kp, a), Side::zeros(2, kp, s));
                assert_eq!(Kernels::select(kp, &sa, &ss).name, "avx2+fma", "kp {kp}");
                if std::arch::is_x86_feature_detected!("f16c") {
                    assert!(Kernels::half_supported(kp));
                    let (ha, hs) = (sa.to_half().unwrap(), ss.to_half().unwrap());
                    for (x, y) in [(&ha, &ss), (&sa, &hs), (&ha, &hs)] {
                        assert_eq!(Kernels::select(kp, x, y).name, "avx2+fma+f16c", "kp {kp}");
                    }
                }
            }
        }
        assert!(!Kernels::half_supported(40));
        let s40 = Side::zeros(2, 40, false);
        assert_eq!(Kernels::select(40, &s40, &s40).name, "avx2+fma (generic K)");
        return;
    }
    assert!(!Kernels::half_supported(16));
    let s16 = Side::zeros(2, 16, false);
    assert_eq!(Kernels::select(16, &s16, &s16).name, "portable");
}

/// Rows start on cache lines, whatever K.
#[test]
fn rows_are_line_aligned() {
    for kp in [8, 16, 24, 32, 40] {
        for shared in [false, true] {
            let side = Side::zeros(5, kp, shared);
            assert_eq!(side.stride % LINE, 0);
            assert!(side.stride >= if shared { kp } else { 3 * kp });
            for r in 0..5 {
                assert_eq!(side.row(r).as_ptr() as usize % 64, 0);
            }
            // Half rows are whole 32-byte steps from a line-aligned start.
            if let Some(h) = side.to_half() {
                assert_eq!(h.stride % HALF_STEP, 0);
                assert_eq!(h.halves().as_ptr() as usize % 64, 0);
                assert!(h.stride >= if shared { kp } else { 3 * kp });
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(60))]
    /// With every component kept, feature distances are the distances over all slices of the
    /// factored data (per channel, before the colour model's decode).
    #[test]
    fn spatial_features_keep_distances_over_all_slices(c in case(), t1 in 0u32..25, t2 in 0u32..25) {
        let f = build(&c);
        let g = f.to_f32_sides();
        let kmin = *f.k.iter().min().unwrap();
        let (channels, feats) = f.spatial_features(kmin).unwrap();
        prop_assert_eq!(channels, 3 * kmin);
        let texels = (f.width * f.height) as usize;
        prop_assert_eq!(feats.len(), texels * channels);
        // Only channels whose K equals the smallest are complete.
        let (i, j) = (t1 as usize % texels, t2 as usize % texels);
        for ch in (0..3).filter(|&ch| f.k[ch] == kmin) {
            let fi = &feats[i * channels + ch * kmin..i * channels + (ch + 1) * kmin];
            let fj = &feats[j * channels + ch * kmin..j * channels + (ch + 1) * kmin];
            let got: f64 = fi.iter().zip(fj).map(|(a, b)| (*a as f64 - *b as f64).powi(2)).sum();
            let (ao, so) = (f.angular.offset[ch], f.spatial.offset[ch]);
            let (si, sj) = (g.spatial.row(i), g.spatial.row(j));
            let mut want = 0f64;
            let mut scale = 0f64;
            for r in 0..g.angular.rows() {
                let a = g.angular.row(r);
                let (mut di, mut dj) = (0f64, 0f64);
                for q in 0..kmin {
                    di += a[ao + q] as f64 * si[so + q] as f64;
                    dj += a[ao + q] as f64 * sj[so + q] as f64;
                }
                want += (di - dj).powi(2);
                scale += di * di + dj * dj;
            }
            prop_assert!((got - want).abs() <= 1e-4 * scale + 1e-12, "channel {}: {} vs {}", ch, got, want);
        }
    }
}

/// An interpolation weight as kernels may see one: mostly in [0, 1), often an exact zero, and
/// now and then −0 or negative (both dropped by `combine`, as every kernel must drop them).
fn weight() -> impl Strategy<Value = f32> {
    prop_oneof![4 => 0f32..1.0, 2 => Just(0f32), 1 => Just(-0f32), 1 => -1f32..0.0]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// Evaluating from light and view weights gives what evaluating the pairs `combine` makes of
    /// them gives, to the bit, in every kernel (zero weights included, as the interpolators
    /// give them).
    #[test]
    fn weights_entry_equals_combined_pairs(
        c in case(),
        lw in prop::array::uniform3((0u32..100, weight())),
        vw in prop::array::uniform3((0u32..100, weight())),
        taps in prop::array::uniform4((0u32..20, 0u32..20, 0f32..1.0)),
    ) {
        let f = build(&c);
        let lights = lw.map(|(l, w)| (l % c.lights as u32, w));
        let views = vw.map(|(v, w)| (v % c.views as u32, w));
        let texels = taps.map(|(x, y, _)| (x, y));
        let b = taps.map(|(_, _, w)| w);
        let (pairs, n) = combine(&lights, &views);
        let want = f.eval(&pairs[..n], &texels, &b);
        let got = f.eval_weights(&lights, &views, &texels, &b);
        prop_assert_eq!(
            got.to_array().map(f32::to_bits),
            want.to_array().map(f32::to_bits),
            "{}: {:?} vs {:?} for {:?}", f.kernel_name(), got, want, c
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// A side of half values is held as halves where the CPU reads them (AVX2, FMA, F16C), a
    /// side with one value that is not a half stays f32, and either way `eval` and
    /// `eval_weights` give what the f32 layout of the same values gives, to the bit, through
    /// every specialised kernel (and the portable loops); `texel` and `mean_table` too.
    #[test]
    fn half_rows_equal_f32_rows(
        c in half_case(),
        picks in prop::collection::vec((0u32..100, 0u32..100, 0f32..1.0), 1..=9),
        lw in prop::array::uniform3((0u32..100, weight())),
        vw in prop::array::uniform3((0u32..100, weight())),
        taps in prop::array::uniform4((0u32..20, 0u32..20, 0f32..1.0)),
    ) {
        let f = build(&c);
        let supported = Kernels::half_supported(f.kp);
        let want = [0, 1].map(|s| supported && c.half[s] && c.poison.is_none_or(|(p, _)| p != s));
        prop_assert_eq!(f.half_sides(), want, "{:?}", c);
        let g = f.to_f32_sides();
        prop_assert_eq!(g.half_sides(), [false; 2]);
        prop_assert!(f.bytes() <= g.bytes());
        let bits = |v: Vec3| v.to_array().map(f32::to_bits);
        let pairs: Vec<_> = picks
            .iter()
            .map(|&(l, v, w)| (l % c.lights as u32, v % c.views as u32, w))
            .collect();
        let lights = lw.map(|(l, w)| (l % c.lights as u32, w));
        let views = vw.map(|(v, w)| (v % c.views as u32, w));
        let texels = taps.map(|(x, y, _)| (x, y));
        let b = taps.map(|(_, _, w)| w);
        prop_assert_eq!(
            bits(f.eval(&pairs, &texels, &b)), bits(g.eval(&pairs, &texels, &b)),
            "{} vs {} for {:?}", f.kernel_name(), g.kernel_name(), c
        );
        prop_assert_eq!(
            bits(f.eval_weights(&lights, &views, &texels, &b)),
            bits(g.eval_weights(&lights, &views, &texels, &b)),
            "{} vs {} for {:?}", f.kernel_name(), g.kernel_name(), c
        );
        prop_assert_eq!(
            bits(f.eval_portable(&pairs, &texels, &b)), bits(g.eval_portable(&pairs, &texels, &b))
        );
        let (l, v) = (pairs[0].0, pairs[0].1);
        prop_assert_eq!(f.texel(l, v, texels[0].0, texels[0].1), g.texel(l, v, texels[0].0, texels[0].1));
        let (mf, mg) = (f.mean_table(c.views), g.mean_table(c.views));
        prop_assert_eq!(mf.into_iter().map(bits).collect::<Vec<_>>(), mg.into_iter().map(bits).collect::<Vec<_>>());
    }
}
