//! The feature builder: log compression and PCA keep distances, and the first components carry
//! the most variance.

mod common;

use proptest::prelude::*;
use roller::FeatureImage;

/// ln(1 + v / mean) stacked over slices, as documented.
fn transformed(slices: &[Vec<[f32; 3]>]) -> Vec<Vec<f64>> {
    let n = slices[0].len();
    let refs: Vec<f64> = slices
        .iter()
        .map(|s| {
            s.iter()
                .map(|t| t.iter().map(|&v| v.max(0.0) as f64).sum::<f64>())
                .sum::<f64>()
                / (3 * n) as f64
        })
        .collect();
    (0..n)
        .map(|p| {
            slices
                .iter()
                .zip(&refs)
                .flat_map(|(s, r)| s[p].map(|v| (v.max(0.0) as f64 / r).ln_1p()))
                .collect()
        })
        .collect()
}

fn random_slices(w: usize, h: usize, count: usize, seed: u64) -> Vec<Vec<[f32; 3]>> {
    (0..count)
        .map(|k| {
            (0..w * h)
                .map(|p| {
                    [0, 1, 2].map(|c| 3.0 * common::noise(seed + k as u64, (p * 3 + c) as u64))
                })
                .collect()
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// With every component kept, feature distances equal the distances of the stacked
    /// log-compressed slice vectors (the basis is orthonormal).
    #[test]
    fn full_pca_preserves_distances(seed in any::<u64>(), count in 1usize..4) {
        let (w, h) = (9, 7);
        let slices = random_slices(w, h, count, seed);
        let f = FeatureImage::from_slices(w, h, &slices, 3 * count).unwrap();
        prop_assert_eq!(f.channels, 3 * count);
        let t = transformed(&slices);
        for p in 0..w * h {
            let q = (p * 17 + 5) % (w * h);
            let expect: f64 = t[p].iter().zip(&t[q]).map(|(a, b)| (a - b).powi(2)).sum();
            let got = f.distance2((p % w, p / w), (q % w, q / w)) as f64;
            prop_assert!((got - expect).abs() <= 1e-4 * (1.0 + expect), "{got} vs {expect}");
        }
    }

    /// The first component has at least the variance of the data along any other unit
    /// direction (PCA maximality), and fewer components never add distance.
    #[test]
    fn first_component_is_the_direction_of_most_variance(seed in any::<u64>()) {
        let (w, h) = (12, 12);
        let slices = random_slices(w, h, 3, seed);
        let f1 = FeatureImage::from_slices(w, h, &slices, 1).unwrap();
        let f9 = FeatureImage::from_slices(w, h, &slices, 9).unwrap();
        let t = transformed(&slices);
        let n = (w * h) as f64;
        let var_of = |vals: &[f64]| {
            let m = vals.iter().sum::<f64>() / n;
            vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n
        };
        let v1 = var_of(&f1.data.iter().map(|&v| v as f64).collect::<Vec<_>>());
        for k in 0..20u64 {
            let dir: Vec<f64> = (0..9).map(|d| common::noise(seed ^ 77, k * 9 + d) as f64 - 0.5).collect();
            let norm = dir.iter().map(|x| x * x).sum::<f64>().sqrt();
            let proj: Vec<f64> = t.iter().map(|v| v.iter().zip(&dir).map(|(a, b)| a * b / norm).sum()).collect();
            prop_assert!(v1 >= var_of(&proj) * (1.0 - 1e-4), "PC1 {v1} < direction {}", var_of(&proj));
        }
        for p in 0..w * h {
            let q = (p * 5 + 1) % (w * h);
            let a = (p % w, p / w);
            let b = (q % w, q / w);
            prop_assert!(f1.distance2(a, b) <= f9.distance2(a, b) * (1.0 + 1e-4) + 1e-6);
        }
    }
}

#[test]
fn components_are_clamped_and_large_inputs_use_the_sampled_covariance() {
    let slices = common::smooth_slices(160, 120, 2, 3);
    let f = FeatureImage::from_slices(160, 120, &slices, 50).unwrap();
    assert_eq!(f.channels, 6);
    assert!(f.neighbour_difference() > 0.0);
}
