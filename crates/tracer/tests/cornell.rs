//! The glTF Cornell box (`assets/cornell/cornell.gltf`: Lambertian walls, one point light)
//! against an independent renderer: `assets/cornell/reference.exr`, rendered by Mitsuba 3
//! (`scalar_rgb`, `path`, 16384 spp) from the same geometry by `assets/cornell/make_cornell.py`.
//!
//! Statistic: the image is cut into 8×8-pixel blocks. Two independent renders (seeds 1 and 2)
//! give the block mean m = (A + B)/2 and, from the per-pixel differences A − B, its standard error
//! σ = sqrt(mean((A−B)²) / (4·64)); the reference's own noise adds σ·sqrt(spp/16384). Every block
//! and channel must satisfy |m − ref| ≤ 4.5·σ_total + 0.5 %·ref: 4.5σ is a Šidák-corrected 1 %
//! test over 192 block-channels, and the 0.5 % floor covers geometry the two renderers
//! rasterise differently at block edges (none is needed in practice; see the printed figures).

mod common;

use glam::Vec3;
use tracer::{RenderSettings, render};

/// Samples per pixel of each of the two renders (`CORNELL_SPP` overrides, for measurements).
fn spp() -> u32 {
    std::env::var("CORNELL_SPP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64)
}
const REF_SPP: f32 = 16384.0;
const BLOCK: usize = 8;

#[test]
fn cornell_box_matches_mitsuba() {
    let root = common::workspace_root().join("assets/cornell");
    let scene = tracer::loader::load_gltf(&root.join("cornell.gltf")).unwrap();
    let (w, h, reference) = tracer::image_io::read_exr_rgb(&root.join("reference.exr")).unwrap();
    assert_eq!((w, h), (64, 64));
    let settings = RenderSettings {
        width: w as u32,
        height: h as u32,
        spp: spp(),
        max_depth: 64,
        seed: 1,
        ..RenderSettings::default()
    };
    let a = render(&scene, &settings, &|_, _| {}).unwrap().film;
    let b = render(
        &scene,
        &RenderSettings {
            seed: 2,
            ..settings
        },
        &|_, _| {},
    )
    .unwrap()
    .film;

    let (bw, bh) = (w / BLOCK, h / BLOCK);
    let n = (BLOCK * BLOCK) as f32;
    let (mut worst_z, mut worst_rel, mut sum_rel) = (0.0f32, 0.0f32, 0.0f32);
    let mut failures = Vec::new();
    for by in 0..bh {
        for bx in 0..bw {
            let (mut m, mut r, mut d2) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
            for y in by * BLOCK..(by + 1) * BLOCK {
                for x in bx * BLOCK..(bx + 1) * BLOCK {
                    let i = y * w + x;
                    let (pa, pb) = (a.pixels[i], b.pixels[i]);
                    m += (pa + pb) * 0.5;
                    r += reference[i];
                    d2 += (pa - pb) * (pa - pb);
                }
            }
            let (m, r) = (m / n, r / n);
            let sigma = (d2 / n / (4.0 * n)).max(Vec3::splat(1e-12));
            let sigma_total = (sigma + sigma * (2.0 * spp() as f32 / REF_SPP)).powf(0.5);
            let z = ((m - r).abs() / sigma_total).max_element();
            let rel = ((m - r).abs() / r.max(Vec3::splat(1e-3))).max_element();
            worst_z = worst_z.max(z);
            worst_rel = worst_rel.max(rel);
            sum_rel += rel;
            let tol = sigma_total * 4.5 + r * 0.005;
            if (m - r).abs().cmpgt(tol).any() {
                failures.push(format!(
                    "block ({bx},{by}): ours {m} vs Mitsuba {r}, σ {sigma_total}"
                ));
            }
        }
    }
    let ma = (a.mean() + b.mean()) * 0.5;
    let mr = reference.iter().copied().sum::<Vec3>() / reference.len() as f32;
    println!(
        "Cornell vs Mitsuba 3: image mean ours {ma} / Mitsuba {mr}; 8x8 blocks: worst |z| {worst_z:.2}, \
         worst relative error {:.2} %, mean relative error {:.2} %",
        worst_rel * 100.0,
        sum_rel / (bw * bh) as f32 * 100.0
    );
    assert!(
        failures.is_empty(),
        "{} blocks disagree:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(
        ((ma - mr).abs() / mr).max_element() < 0.01,
        "image means differ: {ma} vs {mr}"
    );
}
