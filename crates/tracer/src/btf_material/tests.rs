//! Tests of the BTF material: sampler, filters, prefetch, deferred sampling.

use super::*;
use crate::bsdf::Bxdf;
use crate::btf_material::sampler::UNIFORM_FRACTION;
use crate::sampler::Sampler;
use btf::Btf;
use glam::{Vec2, Vec3};
use roller::TileSet;
use std::f32::consts::TAU;
use std::path::PathBuf;
use std::sync::Arc;

fn dataset() -> (tempfile::TempDir, Arc<Btf>) {
    let dir = tempfile::tempdir().unwrap();
    let opts = btf::GonioOptions {
        material: btf::ProceduralMaterial::Corduroy,
        size: 8,
        lights: btf::DirectionSpec::coarse(),
        views: btf::DirectionSpec::coarse(),
        format: btf::FileKind::Png,
        ..btf::GonioOptions::default()
    };
    btf::measure(dir.path(), &opts).unwrap();
    let b = Btf::open(dir.path(), btf::BtfOptions::default()).unwrap();
    (dir, Arc::new(b))
}

/// The full BTF on an identity tile map whose texture is the sample.
fn full_material(b: &Arc<Btf>) -> BtfMaterial {
    let tiles = Arc::new(TileSet::identity(b.width(), b.height()));
    BtfMaterial::new(
        "m".into(),
        PathBuf::from("d"),
        b.clone(),
        tiles,
        (b.width(), b.height()),
        BtfMode::Full,
    )
    .unwrap()
}

/// A direction of the upper hemisphere, kept off the horizon.
fn hemi(u: Vec2) -> Vec3 {
    let z = 0.05 + 0.95 * u.x;
    let r = (1.0 - z * z).sqrt();
    Vec3::new(r * (TAU * u.y).cos(), r * (TAU * u.y).sin(), z)
}

/// The tabulated sampler is a density: it integrates to one over the hemisphere, `sample`
/// reports the density `pdf` gives, and f/pdf stays bounded by 2π·B/ε.
#[test]
fn tabulated_sampler_is_a_bounded_density() {
    let (_dir, b) = dataset();
    let s = BtfSampler::new(&b, b.slice_means().unwrap());
    let mut rng = Sampler::new(7, 0, 0);
    for k in 0..6 {
        let t = 0.1 + 1.3 * k as f32 / 6.0;
        let wo = Vec3::new(t.sin() * 0.6, t.sin() * 0.8, t.cos()).normalize();
        let views = b.view_weights(wo).unwrap();
        // ∫ pdf dω by uniform hemisphere sampling.
        let n = 40_000;
        let mut integral = 0.0f64;
        for _ in 0..n {
            let u = rng.next_2d();
            let z = u.x;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let wi = Vec3::new(r * (TAU * u.y).cos(), r * (TAU * u.y).sin(), z);
            integral += (s.pdf(&views, wi) * TAU) as f64;
        }
        integral /= n as f64;
        assert!(
            (integral - 1.0).abs() < 0.03,
            "∫pdf = {integral} for wo {wo}"
        );
        for _ in 0..2000 {
            let (wi, pdf) = s.sample(&views, rng.next_2d(), rng.next_f32()).unwrap();
            assert!(wi.z > 0.0 && (wi.length() - 1.0).abs() < 1e-4);
            let again = s.pdf(&views, wi);
            assert!(
                (pdf - again).abs() <= 1e-4 * pdf.max(1.0),
                "{pdf} vs {again}"
            );
            assert!(pdf >= UNIFORM_FRACTION / TAU * 0.999);
        }
    }
}

/// The stochastic filter is unbiased: averaged over vertex seeds it gives the exact filter's
/// value, for random texture coordinates and directions (5σ of the sample mean); and a measured
/// pair (weight 1) gives the exact value for every seed.
#[test]
fn stochastic_filter_averages_to_the_exact_sum() {
    let (_dir, b) = dataset();
    let exact = full_material(&b);
    let stochastic = full_material(&b).with_filter(BtfFilter::Stochastic);
    let mut rng = Sampler::new(3, 0, 0);
    for _ in 0..40 {
        let (uv, wi, wo) = (rng.next_2d(), hemi(rng.next_2d()), hemi(rng.next_2d()));
        let want = exact.eval(uv, wi, wo);
        let n = 4000u32;
        let (mut sum, mut sum2) = (Vec3::ZERO, Vec3::ZERO);
        for seed in 0..n {
            let mut bsdf = stochastic.at(uv, wo);
            bsdf.set_seed(seed.wrapping_mul(0x9E37_79B9));
            let v = bsdf.eval(wo, wi);
            sum += v;
            sum2 += v * v;
        }
        let mean = sum / n as f32;
        let var = (sum2 / n as f32 - mean * mean).max(Vec3::ZERO);
        let tol = 5.0 * (var / n as f32).powf(0.5) + Vec3::splat(1e-6);
        assert!(
            (mean - want).abs().cmple(tol).all(),
            "stochastic mean {mean} vs exact {want} (tolerance {tol})"
        );
    }
    // A measured (light, view) pair: one slice of weight 1, so no noise at all.
    let src = b.source();
    let conv = src.convention();
    let wi = conv.from_dataset(src.lights().directions()[5]).normalize();
    let wo = conv.from_dataset(src.views().directions()[2]).normalize();
    let uv = Vec2::new(0.3, 0.6);
    let want = exact.eval(uv, wi, wo);
    for seed in 0..50 {
        let mut bsdf = stochastic.at(uv, wo);
        bsdf.set_seed(seed);
        assert!(
            (bsdf.eval(wo, wi) - want).abs().max_element() <= 1e-6 * want.max_element().max(1.0)
        );
    }
}

/// `BtfIndirect::Mean` at a bounced vertex is the exact BTF averaged over the whole sample:
/// the mean over every texel centre of the exact value, for random directions.
#[test]
fn mean_at_bounces_is_the_spatial_average_of_the_exact_btf() {
    let (_dir, b) = dataset();
    let (w, h) = (b.width(), b.height());
    let exact = full_material(&b);
    let mean = full_material(&b).with_indirect(BtfIndirect::Mean);
    let mut rng = Sampler::new(5, 0, 0);
    for _ in 0..20 {
        let (wi, wo) = (hemi(rng.next_2d()), hemi(rng.next_2d()));
        let mut avg = Vec3::ZERO;
        for y in 0..h {
            for x in 0..w {
                let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                avg += exact.eval(uv, wi, wo);
            }
        }
        avg /= (w * h) as f32;
        let mut bsdf = mean.at(rng.next_2d(), wo);
        bsdf.set_bounced(true);
        let got = bsdf.eval(wo, wi);
        assert!(
            (got - avg).abs().max_element() <= 1e-4 * avg.max_element().max(1e-3),
            "mean {got} vs spatial average {avg}"
        );
        // A camera vertex still sees the texels.
        let uv = Vec2::new(0.3, 0.7);
        assert_eq!(mean.at(uv, wo).eval(wo, wi), exact.eval(uv, wi, wo));
    }
}

/// Prefetching changes nothing: the same values, for every filter and at bounces, whether or
/// not the slices are resident yet; and it loads nothing (no lookup, no miss, no decode).
#[test]
fn prefetch_changes_no_value_and_loads_nothing() {
    let (_dir, b) = dataset();
    let materials = [
        full_material(&b),
        full_material(&b).with_filter(BtfFilter::Stochastic),
        full_material(&b).with_indirect(BtfIndirect::Mean),
    ];
    b.cache().unwrap().reset_stats();
    let mut rng = Sampler::new(11, 0, 0);
    for m in &materials {
        let (uv, wi, wo) = (rng.next_2d(), hemi(rng.next_2d()), hemi(rng.next_2d()));
        let before = b.stats();
        let bsdf = m.at(uv, wo);
        bsdf.prefetch(wo, wi);
        let after = b.stats();
        assert_eq!(
            (after.lookups, after.misses, after.resident_bytes),
            (before.lookups, before.misses, before.resident_bytes),
            "a prefetch loaded slices"
        );
    }
    for _ in 0..200 {
        let (uv, wi, wo) = (rng.next_2d(), hemi(rng.next_2d()), hemi(rng.next_2d()));
        let seed = rng.next_u32();
        for m in &materials {
            for bounced in [false, true] {
                let mut plain = m.at(uv, wo);
                plain.set_seed(seed);
                plain.set_bounced(bounced);
                let warned = plain.clone();
                // Evaluating another direction after a prefetch: the weights remembered for
                // the prefetched one must not leak into it.
                let other = hemi(rng.next_2d());
                warned.prefetch(wo, wi);
                assert_eq!(warned.eval(wo, other), plain.eval(wo, other));
                warned.prefetch(wo, wi);
                assert_eq!(warned.eval(wo, wi), plain.eval(wo, wi));
            }
        }
    }
}

/// A deferred sample (direction now, value after the ray is traced) is the immediate sample:
/// the same direction, density and value, bit for bit, on random frames and inputs.
#[test]
fn deferred_sample_is_the_immediate_sample() {
    use crate::bsdf::{Bsdf, BsdfModel};
    use btf::Frame;
    let (_dir, b) = dataset();
    let materials = [
        full_material(&b),
        full_material(&b).with_filter(BtfFilter::Stochastic),
    ];
    let mut rng = Sampler::new(13, 0, 0);
    let mut deferred_some = 0;
    for _ in 0..300 {
        let n = (hemi(rng.next_2d()) + Vec3::new(0.3, -0.2, 0.1)).normalize();
        let frame = Frame::from_normal(n);
        let wo = frame.to_world(hemi(rng.next_2d()));
        let (uv, u, uc, seed) = (rng.next_2d(), rng.next_2d(), rng.next_f32(), rng.next_u32());
        for m in &materials {
            let mut model = m.at(uv, frame.to_local(wo));
            model.set_seed(seed);
            let bsdf = Bsdf {
                frame,
                ng: n,
                model: BsdfModel::Btf(model),
            };
            let now = bsdf.sample(wo, u, uc);
            let later = bsdf.sample_deferred(wo, u, uc);
            match (now, later) {
                (None, None) => {}
                (Some(a), Some(d)) => {
                    assert_eq!((a.wi, a.pdf), (d.wi, d.pdf));
                    assert_eq!(a.f, bsdf.value(&d));
                    deferred_some += 1;
                }
                (a, d) => panic!("sample {a:?} but deferred {d:?}"),
            }
        }
    }
    assert!(deferred_some > 300, "only {deferred_some} samples compared");
}
