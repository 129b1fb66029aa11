//! Prints the regularity measurements of the test samples, for DESIGN.md §7:
//! `cargo test -p roller --test regular_measure -- --ignored --nocapture` (`ONLY=brick` for one).
mod common;
use common::motifs::*;
use roller::{AnalysisParams, FeatureImage, LatticeMode, analyze};

/// A named test sample, made on demand.
type Sample = Box<dyn Fn() -> FeatureImage>;

fn show(name: &str, f: &FeatureImage) {
    for mode in [LatticeMode::Auto, LatticeMode::Free, LatticeMode::Aligned] {
        let t0 = std::time::Instant::now();
        let set = analyze(
            f,
            &AnalysisParams {
                lattice_mode: mode,
                ..Default::default()
            },
        )
        .unwrap();
        let r = set.report();
        println!(
            "{name:28} {mode:?}: class {:?} Λ {:.3} peaks {} fine {:?} strongest {:?} motif {:?} | tile {} C {} q {:.3} cross {:.3} rep {:.3} | {:.3}s (lattice {:.3}s)\n   {}",
            r.lattices.class,
            r.lattices.large_structure,
            r.lattices.peaks,
            r.lattices.fine.as_ref().map(|l| (l.a, l.b, l.regularity)),
            r.lattices
                .strongest
                .as_ref()
                .map(|l| (l.a, l.b, l.regularity)),
            r.lattices.motif.as_ref().map(|l| (l.a, l.b, l.regularity)),
            set.tile_width(),
            set.colours(),
            r.seam_cost,
            r.corner_seam_cost,
            r.repetition,
            t0.elapsed().as_secs_f64(),
            r.timing.lattice_s,
            r.synthesis
        );
    }
}

#[test]
#[ignore]
fn measure() {
    let only = std::env::var("ONLY").unwrap_or_default();
    let cases: Vec<(&str, Sample)> = vec![
        (
            "motif 96/96 exact",
            Box::new(|| motif_features(96, 96, 0.0, 1)),
        ),
        (
            "motif 96/48 exact",
            Box::new(|| motif_features(96, 48, 0.0, 1)),
        ),
        (
            "motif 96/48 noisy copies",
            Box::new(|| motif_features(96, 48, 0.3, 1)),
        ),
        (
            "jittered 96/32 j1",
            Box::new(|| jittered_features(96, 32, 1.0, 3)),
        ),
        (
            "jittered 96/32 j2",
            Box::new(|| jittered_features(96, 32, 2.0, 3)),
        ),
        (
            "jittered 96/32 j4",
            Box::new(|| jittered_features(96, 32, 4.0, 3)),
        ),
        (
            "jittered 96/32 j8",
            Box::new(|| jittered_features(96, 32, 8.0, 3)),
        ),
        (
            "seamless stochastic",
            Box::new(|| seamless_stochastic(96, 5)),
        ),
        (
            "smooth (non-torus)",
            Box::new(|| common::smooth_features(96, 96, 3, 42)),
        ),
        ("brick 96/48", Box::new(|| brick_features(96, 48))),
        (
            "periodic p8",
            Box::new(|| common::periodic_features(96, 96, 8, 3, 5)),
        ),
    ];
    for (name, make) in cases {
        if only.is_empty() || name.contains(&only) {
            show(name, &make());
        }
    }
}
