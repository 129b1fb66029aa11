//! Each sample's random numbers depend only on (seed, pixel, sample index): one thread and two
//! threads give bit-identical images, and another seed gives a different one.

mod common;

use tracer::sampler::SamplerKind;
use tracer::{RenderSettings, render};

#[test]
fn one_and_two_threads_give_identical_images() {
    for sampler in [SamplerKind::ZSobol, SamplerKind::Independent] {
        identical_at_one_and_two_threads(sampler);
    }
}

fn identical_at_one_and_two_threads(sampler: SamplerKind) {
    let path = common::workspace_root().join("assets/cornell/cornell.gltf");
    let scene = tracer::loader::load_gltf(&path).unwrap();
    let base = RenderSettings {
        width: 40,
        height: 30,
        spp: 4,
        seed: 42,
        max_depth: 6,
        sampler,
        ..RenderSettings::default()
    };
    let one = render(
        &scene,
        &RenderSettings {
            threads: 1,
            ..base.clone()
        },
        &|_, _| {},
    )
    .unwrap();
    let two = render(
        &scene,
        &RenderSettings {
            threads: 2,
            ..base.clone()
        },
        &|_, _| {},
    )
    .unwrap();
    let bits = |f: &tracer::film::Film| {
        f.pixels
            .iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&one.film), bits(&two.film));
    assert_eq!(one.stats.rays(), two.stats.rays());
    let other = render(
        &scene,
        &RenderSettings {
            threads: 2,
            seed: 43,
            ..base
        },
        &|_, _| {},
    )
    .unwrap();
    assert_ne!(bits(&one.film), bits(&other.film));
}
