//! Many punctual lights: one light is chosen by power per shading point, so 10⁵ point lights cost
//! about what one does (#17: "a scene with 10⁵ point lights renders within 2× the time of one
//! light at equal samples"), and the choice is unbiased: 10⁵ lights of intensity I/10⁵ clustered
//! within 10⁻³ of one point give the image of one light of intensity I there.

mod common;

use glam::Vec3;
use std::time::{Duration, Instant};
use tracer::light::PunctualLight;
use tracer::{RenderSettings, Scene};

const LIGHTS: usize = 100_000;

fn scene(lights: usize) -> Scene {
    let mut b = common::lambert_plane_from_above("many-lights", 0.5);
    // A deterministic cloud of radius 1e-3 around (0.3, 1.5, 0), total intensity 3 W/sr.
    let mut r = tracer::sampler::Sampler::new(11, 0, 0);
    for i in 0..lights {
        let jitter = if lights == 1 {
            Vec3::ZERO
        } else {
            (Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()) - 0.5) * 2e-3
        };
        // Unequal intensities so that the choice by power is exercised.
        let weight = if lights == 1 {
            1.0
        } else {
            (1 + i % 3) as f32 / (2.0 * lights as f32)
        };
        b.add_light(PunctualLight::Point {
            position: Vec3::new(0.3, 1.5, 0.0) + jitter,
            intensity: Vec3::splat(3.0 * weight),
        });
    }
    b.build()
}

#[test]
fn hundred_thousand_point_lights_cost_about_one() {
    let one = scene(1);
    let many = scene(LIGHTS);
    assert_eq!(many.lights.len(), LIGHTS);
    // Large enough that a render outlasts the scheduler's time slices on a loaded machine.
    let settings = RenderSettings {
        width: 64,
        height: 64,
        spp: 16,
        seed: 5,
        max_depth: 2,
        ..RenderSettings::default()
    };
    let time = |s: &Scene| {
        let t = Instant::now();
        let out = tracer::render(s, &settings, &|_, _| {}).unwrap();
        let total = t.elapsed();
        println!(
            "{} lights: setup {:?}, tracing {:?}, total {total:?}",
            s.lights.len(),
            out.stats.setup_time,
            out.stats.render_time
        );
        (total, out.film)
    };
    // Interleaved, fastest of seven each: the machine may be loaded by other work. Each pair's
    // own ratio is printed too, so that a run shows the spread (`bench/many_lights.sh`).
    let (mut t1, mut tn) = (Duration::MAX, Duration::MAX);
    let (mut f1, mut fnn) = (None, None);
    let mut pairs = Vec::new();
    for _ in 0..7 {
        let (a, f) = time(&one);
        t1 = t1.min(a);
        f1 = Some(f);
        let (b, f) = time(&many);
        tn = tn.min(b);
        fnn = Some(f);
        pairs.push(b.as_secs_f64() / a.as_secs_f64());
    }
    pairs.sort_by(f64::total_cmp);
    let ratio = tn.as_secs_f64() / t1.as_secs_f64();
    println!("1 light {t1:?}, {LIGHTS} lights {tn:?}: ratio {ratio:.2}");
    println!(
        "pair ratios: min {:.2}, median {:.2}, max {:.2} (of {})",
        pairs[0],
        pairs[pairs.len() / 2],
        pairs[pairs.len() - 1],
        pairs.len()
    );
    // Timing on a shared, loaded machine is not reproducible enough for CI: the bound is checked
    // when asked for (`BTF_TRACE_TIMING=1`), the ratio is always printed.
    if std::env::var_os("BTF_TRACE_TIMING").is_some() {
        assert!(
            ratio < 2.0,
            "{LIGHTS} lights take {ratio:.2}× the time of one"
        );
    }

    // The same image in expectation: compare 4×4-pixel block means.
    let (a, b) = (f1.unwrap(), fnn.unwrap());
    let mut worst = 0.0f32;
    for by in 0..16 {
        for bx in 0..16 {
            let (mut sa, mut sb) = (0.0f32, 0.0f32);
            for y in by * 4..by * 4 + 4 {
                for x in bx * 4..bx * 4 + 4 {
                    sa += a.get(x, y).x;
                    sb += b.get(x, y).x;
                }
            }
            worst = worst.max((sa - sb).abs() / sa);
        }
    }
    println!("worst 4×4 block difference {:.3} %", worst * 100.0);
    assert!(worst < 0.02, "block means differ by {worst}");
}
