//! Round trips on tiny synthetic datasets: synth → compress → parse the written bytes → decode.

use super::dfmf::tests::parse;
use super::*;
use crate::frame::Spherical;
use crate::gonio::{DirectionSpec, GonioOptions, ProceduralMaterial, measure};
use crate::{FileKind, open};
use proptest::prelude::*;
use std::path::Path;

/// A tiny dataset: `size`² texels, 19 × 19 directions (rings 0/30/60°), 8-bit PNG.
fn tiny(dir: &Path, size: u32) -> Box<dyn SliceSource> {
    let opts = GonioOptions {
        material: ProceduralMaterial::Fabric,
        size,
        lights: DirectionSpec::coarse(),
        views: DirectionSpec::coarse(),
        format: FileKind::Png,
        seed: 3,
        exposure: 1.0,
        write_manifest: true,
    };
    measure(dir, &opts).unwrap();
    open(dir).unwrap()
}

fn options(k: usize, model: ColorModel) -> CompressOptions {
    CompressOptions {
        rank: Rank::Components(k),
        color_model: model,
        block_rows: 50,
        ..Default::default()
    }
}

/// Decoded RGB of texel t of slice row r from parsed factors, as btflib decodes it.
fn reference_decode(f: &DfmfFile, model: ColorModel, r: usize, t: usize) -> [f32; 3] {
    let c = [0, 1, 2].map(|c| f.channels[c].value(r, t));
    model.inverse(c)
}

fn bytes_of(f: &DfmfFile) -> Vec<u8> {
    let mut v = Vec::new();
    f.write_to(&mut v).unwrap();
    v
}

#[test]
fn full_rank_factors_decode_to_the_raw_slices_within_half_precision() {
    let dir = tempfile::tempdir().unwrap();
    let src = tiny(dir.path(), 6);
    let bound = rank_bound(&*src);
    assert_eq!(bound, 36);
    for model in [ColorModel::Rgb, ColorModel::Ylog] {
        let (file, report) = compress(&*src, &options(bound, model), &|_, _, _| {}).unwrap();
        let parsed = parse(&bytes_of(&file));
        assert_eq!(parsed.color_model, model.id());
        assert!(report.half_precision);
        let mut worst = 0f32;
        for r in 0..src.slice_count() {
            let s = src.decode((r % 19) as u32, (r / 19) as u32).unwrap();
            for t in 0..36 {
                let raw = s.texel((t % 6) as u32, (t / 6) as u32);
                let got = reference_decode(&parsed, model, r, t);
                for c in 0..3 {
                    worst = worst.max((raw[c] - got[c]).abs());
                }
            }
        }
        // Half precision keeps 11 significant bits; K = 36 rounded products add up to a few 2^-11 of
        // the largest stored values (≤ 1 for 8-bit data; the log model's ln values reach |ln 1e-5| = 11.5).
        let tol = if model == ColorModel::Rgb { 4e-3 } else { 2e-2 };
        assert!(worst < tol, "{model}: worst |raw − decoded| = {worst}");
        assert!(
            report.relative_rmse.iter().all(|&e| e < tol as f64),
            "{report}"
        );
    }
}

/// The crate's own `.btf` reader on what `compress` wrote: every value of every slice, read through
/// [`SliceSource::decode`] and through [`crate::Factors::texel`], equals the test's decode of the
/// parsed factors (the same stored halves, so within f32 rounding of a K-long dot product); the
/// directions, size and cosine flag are the dataset's.
#[test]
fn reader_reads_back_what_compress_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let src = tiny(dir.path(), 6);
    for model in [ColorModel::Rgb, ColorModel::Yuv, ColorModel::Ylog] {
        let (file, _) = compress(&*src, &options(5, model), &|_, _, _| {}).unwrap();
        let bytes = bytes_of(&file);
        let parsed = parse(&bytes);
        let read = crate::Ubo2014File::from_bytes(&bytes, Path::new("rt.btf")).unwrap();
        assert_eq!(read.factors().components(), [5; 3]);
        assert_eq!(read.factors().color_model().code(), model.id());
        assert!(read.meta().cosine_flag);
        assert_eq!(read.scalar_sizes(), [2, 2, 2]);
        assert_eq!((read.width(), read.height()), (6, 6));
        for (got, want) in [(read.lights(), src.lights()), (read.views(), src.views())] {
            assert_eq!(got.len(), want.len());
            for (a, b) in got.directions().iter().zip(want.directions()) {
                assert!((*a - *b).length() < 1e-5, "{a} vs {b}");
            }
        }
        let mut worst = 0f32;
        for r in 0..src.slice_count() {
            let (l, v) = ((r % 19) as u32, (r / 19) as u32);
            let slice = read.decode(l, v).unwrap();
            for t in 0..36 {
                let (x, y) = ((t % 6) as u32, (t / 6) as u32);
                let want = reference_decode(&parsed, model, r, t);
                for got in [slice.texel(x, y), read.factors().texel(l, v, x, y)] {
                    for c in 0..3 {
                        let e = (got[c] - want[c]).abs() / want[c].abs().max(1e-2);
                        worst = worst.max(e);
                    }
                }
            }
        }
        assert!(worst < 1e-4, "{model}: worst relative difference {worst}");
    }
}

/// K = full rank through the reader: the decoded slices are the raw ones to half precision.
#[test]
fn full_rank_file_read_back_equals_the_raw_slices() {
    let dir = tempfile::tempdir().unwrap();
    let src = tiny(dir.path(), 6);
    let bound = rank_bound(&*src);
    for model in [ColorModel::Rgb, ColorModel::Ylog] {
        let (file, _) = compress(&*src, &options(bound, model), &|_, _, _| {}).unwrap();
        let read = crate::Ubo2014File::from_bytes(&bytes_of(&file), Path::new("full.btf")).unwrap();
        let mut worst = 0f32;
        for l in 0..19 {
            for v in 0..19 {
                let raw = src.decode(l, v).unwrap();
                let got = read.decode(l, v).unwrap();
                for t in 0..36 {
                    let (x, y) = (t % 6, t / 6);
                    let (a, b) = (raw.texel(x, y), got.texel(x, y));
                    for c in 0..3 {
                        worst = worst.max((a[c] - b[c]).abs());
                    }
                }
            }
        }
        // As in the parsed-factor test above: a few 2^-11 of the largest stored values.
        let tol = if model == ColorModel::Rgb { 4e-3 } else { 2e-2 };
        assert!(worst < tol, "{model}: worst |raw − read back| = {worst}");
    }
}

#[test]
fn written_file_holds_the_factors_directions_and_header() {
    let dir = tempfile::tempdir().unwrap();
    let src = tiny(dir.path(), 8);
    let (file, report) = compress(&*src, &options(5, ColorModel::Yuv), &|_, _, _| {}).unwrap();
    let bytes = bytes_of(&file);
    assert_eq!(bytes.len() as u64, report.output_bytes);
    let parsed = parse(&bytes);
    assert_eq!((parsed.width, parsed.height), (8, 8));
    assert_eq!(parsed.cosine_flag, 1);
    assert_eq!(parsed.color_model, 1);
    assert_eq!(parsed.channel_names, ["R", "G", "B"]);
    for (c, want) in parsed.channels.iter().zip(&file.channels) {
        assert_eq!(c.components, 5);
        assert_eq!(*c, want.as_stored());
        // Stored half values are within half rounding of the computed factors.
        for (a, b) in c.u.iter().zip(&want.u) {
            assert!((a - b).abs() <= b.abs() * 4.9e-4 + 6e-8);
        }
    }
    // The directions read back (radians, Bonn's convention = this dataset's) are the dataset's.
    for (got, want) in [(&parsed.lights, src.lights()), (&parsed.views, src.views())] {
        assert_eq!(got.len(), want.len());
        for (&(t, p), &(wt, wp)) in got.iter().zip(want.angles_deg()) {
            assert!((t.to_degrees() - wt).abs() < 1e-4, "{t} {wt}");
            let d = (p.to_degrees() - wp).rem_euclid(360.0);
            assert!(d.min(360.0 - d) < 1e-3, "φ {} vs {wp}", p.to_degrees());
            assert!((-std::f32::consts::PI..std::f32::consts::PI + 1e-6).contains(&p));
        }
    }
    // The reported error is the error of the parsed factors against the raw slices.
    let (mut e, mut q) = ([0f64; 3], [0f64; 3]);
    for r in 0..src.slice_count() {
        let s = src.decode((r % 19) as u32, (r / 19) as u32).unwrap();
        for t in 0..64 {
            let raw = s.texel((t % 8) as u32, (t / 8) as u32);
            let got = reference_decode(&parsed, ColorModel::Yuv, r, t);
            for c in 0..3 {
                e[c] += ((raw[c] - got[c]) as f64).powi(2);
                q[c] += (raw[c] as f64).powi(2);
            }
        }
    }
    for c in 0..3 {
        let want = (e[c] / q[c]).sqrt();
        assert!(
            (report.relative_rmse[c] - want).abs() < 1e-4 * want.max(1e-3),
            "{c}: {} vs {want}",
            report.relative_rmse[c]
        );
    }
}

#[test]
fn truncation_is_near_the_optimal_rank_k_error_of_a_dense_svd() {
    // The dense matrix of a tiny dataset (rgb), its exact best rank-K error, and compress's.
    let dir = tempfile::tempdir().unwrap();
    let src = tiny(dir.path(), 8);
    let (m, n) = (src.slice_count(), 64);
    let mut a: Vec<Mat<f32>> = (0..3).map(|_| Mat::zeros(m, n)).collect();
    for r in 0..m {
        let s = src.decode((r % 19) as u32, (r / 19) as u32).unwrap();
        for t in 0..n {
            let v = s.texel((t % 8) as u32, (t / 8) as u32);
            for c in 0..3 {
                a[c][(r, t)] = v[c];
            }
        }
    }
    for k in [2, 6] {
        let (_, report) = compress(&*src, &options(k, ColorModel::Rgb), &|_, _, _| {}).unwrap();
        for (c, a) in a.iter().enumerate() {
            let s = a.thin_svd().unwrap();
            let sv: Vec<f64> = (0..n).map(|i| s.S().column_vector()[i] as f64).collect();
            let all: f64 = sv.iter().map(|x| x * x).sum();
            let tail: f64 = sv[k..].iter().map(|x| x * x).sum();
            let best = (tail / all).sqrt();
            let got = report.relative_rmse[c];
            // Never better than optimal (up to half rounding), and within 2 % of it.
            assert!(
                got >= best * 0.999 - 1e-4 && got <= best * 1.02 + 1e-4,
                "K={k} channel {c}: {got} vs optimal {best}"
            );
        }
    }
}

#[test]
fn max_error_picks_the_smallest_k_that_meets_the_target() {
    let dir = tempfile::tempdir().unwrap();
    let src = tiny(dir.path(), 8);
    let opts = |rank| CompressOptions {
        rank,
        block_rows: 64,
        ..Default::default()
    };
    let target = 0.05;
    let (file, report) = compress(
        &*src,
        &opts(Rank::MaxError {
            error: target,
            max_components: 40,
        }),
        &|_, _, _| {},
    )
    .unwrap();
    let k = report.components[0];
    assert_eq!(report.target, Some((target, true)));
    assert!(file.channels.iter().all(|c| c.components == k));
    assert!(
        report.relative_rmse.iter().all(|&e| e <= target + 1e-3),
        "{report}"
    );
    assert!(k > 1);
    let (_, smaller) = compress(&*src, &opts(Rank::Components(k - 1)), &|_, _, _| {}).unwrap();
    assert!(
        smaller.relative_rmse.iter().any(|&e| e > target),
        "K = {} would do: {smaller}",
        k - 1
    );
}

#[test]
fn bad_ranks_are_refused_with_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    let src = tiny(dir.path(), 4);
    for k in [0, 17] {
        let e = compress(&*src, &options(k, ColorModel::Rgb), &|_, _, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("between 1 and 16"), "{e}");
    }
    let e = compress(
        &*src,
        &CompressOptions {
            rank: Rank::MaxError {
                error: 0.0,
                max_components: 8,
            },
            ..Default::default()
        },
        &|_, _, _| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("(0, 1)"), "{e}");
}

#[test]
fn same_seed_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let src = tiny(dir.path(), 4);
    let f = |seed| {
        let o = CompressOptions {
            seed,
            ..options(3, ColorModel::Ylog)
        };
        bytes_of(&compress(&*src, &o, &|_, _, _| {}).unwrap().0)
    };
    assert_eq!(f(7), f(7));
}

proptest! {
    /// Converting a dataset's azimuths to Bonn's keeps the physical (texture-frame) direction.
    #[test]
    fn directions_are_converted_to_bonn_exactly(
        off in -360.0f32..360.0, mirrored in any::<bool>(),
        t in 1.0f32..89.0, p in 0.0f32..360.0,
    ) {
        let conv = AzimuthConvention { offset_deg: off, mirrored };
        let set = DirectionSet::from_degrees([(t, p), (0.0, 0.0)]);
        let b = bonn_radians(&set, conv);
        let local = conv.from_dataset(set.directions()[0]);
        let (bt, bp) = b[0];
        let d = Spherical::from_degrees(bt.to_degrees(), bp.to_degrees()).to_local();
        let back = AzimuthConvention::BONN.from_dataset(d);
        prop_assert!((back - local).length() < 1e-4, "{back} vs {local}");
        prop_assert_eq!(b[1], (0.0, 0.0));
    }
}
