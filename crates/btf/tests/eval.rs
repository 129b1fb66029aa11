//! Evaluation through the whole pipeline on small datasets from the virtual gonioreflectometer.

mod common;
use btf::{
    AzimuthConvention, Btf, BtfOptions, FileKind, Interpolation, ProceduralMaterial, Spherical,
    measure,
};
use common::*;
use glam::Vec3;
use proptest::prelude::*;
use std::sync::OnceLock;

fn opts() -> BtfOptions {
    BtfOptions {
        cache_budget: 64 << 20,
        ..Default::default()
    }
}

/// One small fabric dataset shared by the tests of this binary. A static is never dropped, so a
/// scratch folder in the system's temporary folder would outlive every run: this one lives in
/// Cargo's scratch folder for this target and is made anew by each run.
fn shared() -> &'static (Scratch, Btf) {
    static D: OnceLock<(Scratch, Btf)> = OnceLock::new();
    D.get_or_init(|| {
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("eval-fabric-16-png");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        measure(
            &dir,
            &small_opts(ProceduralMaterial::Fabric, 16, FileKind::Png),
        )
        .unwrap();
        let b = Btf::open(&dir, opts()).unwrap();
        (Scratch::kept(dir), b)
    })
}

fn local(theta: f32, phi: f32) -> Vec3 {
    AzimuthConvention::BONN.from_dataset(Spherical::from_degrees(theta, phi).to_local())
}

#[test]
fn measured_directions_reproduce_their_slice_exactly() {
    let (_, b) = shared();
    let g = btf::pin();
    let src = b.source();
    for (l, &(tl, pl)) in src.lights().angles_deg().iter().enumerate().step_by(3) {
        for (v, &(tv, pv)) in src.views().angles_deg().iter().enumerate().step_by(4) {
            let s = src.decode(l as u32, v as u32).unwrap();
            let set = b
                .prepare(&g, local(tl, pl), local(tv, pv))
                .unwrap()
                .unwrap();
            assert_eq!(set.pairs().count(), 1);
            for (x, y) in [(0u32, 0u32), (5, 9), (15, 15)] {
                let want = Vec3::from(s.texel(x, y));
                assert_eq!(set.texel(x as i64, y as i64), want);
                assert!(
                    (b.eval(x as f32 + 0.5, y as f32 + 0.5, local(tl, pl), local(tv, pv))
                        .unwrap()
                        - want)
                        .length()
                        < 1e-6
                );
            }
        }
    }
}

#[test]
fn bonn_orientation_light_toward_left_edge_is_phi_zero() {
    let (_, b) = shared();
    let g = btf::pin();
    // ω_i toward decreasing columns (s_u < 0) at θ = 60°: the measured light (60°, 0°).
    let wi = Vec3::new(-(60f32.to_radians().sin()), 0.0, 60f32.to_radians().cos());
    let set = b.prepare(&g, wi, Vec3::Z).unwrap().unwrap();
    let l = b.source().lights().index_of(60.0, 0.0).unwrap() as u32;
    let v = b.source().views().index_of(0.0, 0.0).unwrap() as u32;
    assert_eq!(set.pairs().collect::<Vec<_>>(), vec![(l, v, 1.0)]);
    // And toward increasing rows (the image's bottom) is φ = 90°: on the 30° ring, between 60° and 120°.
    let wi = Vec3::new(0.0, 30f32.to_radians().sin(), 30f32.to_radians().cos());
    let ls: Vec<(f32, f32)> = b
        .prepare(&g, wi, Vec3::Z)
        .unwrap()
        .unwrap()
        .pairs()
        .map(|p| b.source().lights().angles_deg()[p.0 as usize])
        .collect();
    assert!(
        ls.contains(&(30.0, 60.0)) && ls.contains(&(30.0, 120.0)),
        "{ls:?}"
    );
}

#[test]
fn texels_wrap_and_bilinear_interpolates_between_centres() {
    let (_, b) = shared();
    let g = btf::pin();
    let set = b
        .prepare(&g, local(20.0, 40.0), local(50.0, 200.0))
        .unwrap()
        .unwrap();
    assert_eq!(set.texel(-1, 3), set.texel(15, 3));
    assert_eq!(set.texel(16, -16), set.texel(0, 0));
    let mid = set.bilinear(0.0, 3.5);
    let want = (set.texel(15, 3) + set.texel(0, 3)) * 0.5;
    assert!((mid - want).length() < 1e-5);
    assert!((set.bilinear(7.5, 2.5) - set.texel(7, 2)).length() < 1e-5);
    assert!((set.bilinear(7.5 + 16.0, 2.5 - 32.0) - set.texel(7, 2)).length() < 1e-5);
}

#[test]
fn below_the_horizon_contributes_nothing() {
    let (_, b) = shared();
    let g = btf::pin();
    assert!(
        b.prepare(&g, Vec3::new(0.3, 0.1, -0.2).normalize(), Vec3::Z)
            .unwrap()
            .is_none()
    );
    assert_eq!(
        b.eval(1.0, 1.0, Vec3::Z, Vec3::new(0.0, 1.0, -0.01).normalize())
            .unwrap(),
        Vec3::ZERO
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn eval_is_a_convex_combination_of_slices(th_i in 0.0f32..89.0, ph_i in 0.0f32..360.0, th_o in 0.0f32..89.0, ph_o in 0.0f32..360.0, x in -20.0f32..40.0, y in -20.0f32..40.0) {
        let (_, b) = shared();
        let g = btf::pin();
        let set = b.prepare(&g, local(th_i, ph_i), local(th_o, ph_o)).unwrap().unwrap();
        let w: f32 = set.pairs().map(|p| p.2).sum();
        prop_assert!((w - 1.0).abs() < 1e-5);
        let v = set.bilinear(x, y);
        let mut hi = Vec3::ZERO;
        for (l, vv, _) in set.pairs() {
            let s = b.source().decode(l, vv).unwrap();
            for yy in 0..16 { for xx in 0..16 { hi = hi.max(Vec3::from(s.texel(xx, yy))); } }
        }
        prop_assert!(v.min_element() >= 0.0 && (v - hi).max_element() <= 1e-5);
    }
}

#[test]
fn means_smooth_slice_and_table() {
    let (d, b) = shared();
    let hinted = b.mean_color().unwrap();
    let smooth = b.smooth_slice().unwrap();
    assert!(
        (smooth.mean() - hinted).length() < 1e-5,
        "{} vs {}",
        smooth.mean(),
        hinted
    );
    let t = b.mean_reflectance_table().unwrap().to_vec();
    // Without the manifest the table is computed by decoding: the same numbers.
    let copy = Scratch::new("nomanifest");
    for e in std::fs::read_dir(&d.0).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            let to = copy.0.join(p.file_name().unwrap());
            std::fs::create_dir_all(&to).unwrap();
            for f in std::fs::read_dir(&p).unwrap() {
                let f = f.unwrap().path();
                std::fs::copy(&f, to.join(f.file_name().unwrap())).unwrap();
            }
        }
    }
    let c = Btf::open(&copy.0, opts()).unwrap();
    let t2 = c.mean_reflectance_table().unwrap();
    assert_eq!(t.len(), t2.len());
    for (a, b) in t.iter().zip(t2) {
        assert!((*a - *b).length() < 1e-5);
    }
    assert!((c.mean_color().unwrap() - hinted).length() < 1e-5);
    // Looked up by (light, view), each mean is its decoded slice's.
    let means = c.slice_means().unwrap();
    let (nl, nv) = (
        c.source().lights().len() as u32,
        c.source().views().len() as u32,
    );
    for (l, v) in [
        (0, 0),
        (nl - 1, 0),
        (0, nv - 1),
        (nl / 2, nv / 3),
        (nl - 1, nv - 1),
    ] {
        let decoded = c.source().decode(l, v).unwrap().mean();
        assert!(
            (means.get(l, v) - decoded).length() < 1e-5,
            "slice ({l}, {v})"
        );
    }
}

#[test]
fn slices_include_cos_theta_i() {
    // Nearly flat varnished wood seen from above, lights away from the highlight: the mean falls like cos θ_i.
    let d = Scratch::new("cos");
    let mut o = small_opts(ProceduralMaterial::Wood, 16, FileKind::Exr);
    o.views = btf::DirectionSpec::Frontal;
    measure(&d.0, &o).unwrap();
    let b = Btf::open(&d.0, opts()).unwrap();
    let t = b.mean_reflectance_table().unwrap();
    let l30 = b.source().lights().index_of(30.0, 180.0).unwrap();
    let l60 = b.source().lights().index_of(60.0, 180.0).unwrap();
    let r = t[l60].y / t[l30].y;
    let want = 60f32.to_radians().cos() / 30f32.to_radians().cos();
    assert!((r - want).abs() < 0.08, "ratio {r}, cos ratio {want}");
}

#[test]
fn nearest3_mode_and_small_budget() {
    let (d, _) = shared();
    let slice = 16 * 16 * 3;
    let b = Btf::open(
        &d.0,
        BtfOptions {
            cache_budget: 9 * slice,
            interpolation: Interpolation::Nearest3,
            ..Default::default()
        },
    )
    .unwrap();
    for k in 0..50 {
        let v = b
            .eval(
                3.3,
                4.4,
                local(k as f32, 7.0 * k as f32),
                local(80.0 - k as f32, 3.0 * k as f32),
            )
            .unwrap();
        assert!(v.is_finite());
    }
    let s = b.stats();
    assert!(s.peak_resident_bytes <= 9 * slice && s.evictions > 0);
    assert!(
        Btf::open(
            &d.0,
            BtfOptions {
                cache_budget: 9 * slice - 1,
                ..Default::default()
            }
        )
        .is_err()
    );
}

/// Borrowed slices stay valid and unchanged while other threads evict them: the budget holds one
/// evaluation's 9 slices, so nearly every lookup by one thread evicts what another is reading.
#[test]
fn borrowed_slices_survive_eviction_by_other_threads() {
    use rayon::prelude::*;
    let (d, _) = shared();
    let slice = b_slice_bytes(&d.0);
    let b = Btf::open(
        &d.0,
        BtfOptions {
            cache_budget: 9 * slice,
            ..opts()
        },
    )
    .unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    pool.install(|| {
        (0..300u32).into_par_iter().for_each(|k| {
            let h = k.wrapping_mul(2654435761);
            let wi = local((h % 80) as f32, ((h >> 8) % 360) as f32);
            let wo = local(((h >> 16) % 80) as f32, ((h >> 20) % 360) as f32);
            let g = btf::pin();
            let set = b.prepare(&g, wi, wo).unwrap().unwrap();
            let first = set.texel(3, 11);
            // Give the other threads time to evict this set's slices.
            std::thread::sleep(std::time::Duration::from_micros(200));
            assert_eq!(set.texel(3, 11), first);
            let want: Vec3 = set
                .pairs()
                .map(|(l, v, w)| w * Vec3::from(b.source().decode(l, v).unwrap().texel(3, 11)))
                .sum();
            assert!((first - want).length() < 1e-5, "{first} vs {want}");
        })
    });
    let st = b.stats();
    assert!(st.evictions > 100, "{st}");
    assert!(st.peak_resident_bytes <= 9 * slice, "{st}");
}

fn b_slice_bytes(dir: &std::path::Path) -> usize {
    btf::open(dir).unwrap().slice_bytes()
}
