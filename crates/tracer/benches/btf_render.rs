//! BTF rendering cost, as ratios measured in one run (the machine is noisy; absolute times are not
//! comparable between runs). On the bundled demo scene (`assets/demo`, two BTF datasets):
//!
//! 1. full BTF (exact and stochastic slice filter) versus `--smooth` at equal samples, cache holding
//!    both datasets (target ≤ 1.3×): cold (the render decodes every slice it touches, as a one-off
//!    render does) and warm (a second render on the same materials: the steady-state cost per
//!    sample). Modes alternate within each repetition and the fastest of five is kept;
//! 2. the noise each filter leaves at equal samples (and the bias of `--btf-indirect mean`): RMSE
//!    against a many-sample exact reference, and the efficiency 1 / (RMSE² · time) relative to
//!    exact;
//! 3. the slice-cache hit rate and time at budgets of 5, 10, 25, 50 and 100 % of the datasets: the
//!    lookups are those of a real path-traced render (camera, light and bounce directions);
//! 4. the smallest legal budget (9 slices per dataset), the paper's "buffer" at its worst.
//!
//! `cargo bench -p tracer --bench btf_render` (add `-- --quick` for a smaller image).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tracer::btf_assign::{AssignedBtf, BtfSettings, assign_btfs};
use tracer::btf_material::{BtfFilter, BtfIndirect, BtfMode};
use tracer::btf_tiles::TileOptions;
use tracer::{RenderSettings, Scene};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[derive(Clone, Copy, Debug)]
struct Run {
    time: Duration,
    hit_rate: f64,
    evictions: u64,
    peak: usize,
    budget: usize,
}

/// A scene with its BTFs assigned (datasets opened, tile sets loaded), ready to render.
struct Prepared {
    scene: Scene,
    assigned: Vec<AssignedBtf>,
}

fn prepare(base: &Scene, settings: &BtfSettings) -> Prepared {
    let mut scene = base.clone();
    let assigned = assign_btfs(&mut scene, &[], settings).expect("assign BTFs");
    Prepared { scene, assigned }
}

fn render(p: &Prepared, rs: &RenderSettings) -> (Run, Vec<glam::Vec3>) {
    for a in &p.assigned {
        a.material.btf.cache().unwrap().reset_stats();
    }
    let t = Instant::now();
    let out = tracer::render(&p.scene, rs, &|_, _| {}).expect("render");
    let time = t.elapsed();
    let (mut lookups, mut hits, mut evictions, mut peak, mut budget) =
        (0u64, 0u64, 0u64, 0usize, 0usize);
    for a in &p.assigned {
        let s = a.material.btf.stats();
        lookups += s.lookups;
        hits += s.hits + s.waits;
        evictions += s.evictions;
        peak += s.peak_resident_bytes;
        budget += s.budget_bytes;
        assert!(
            s.peak_resident_bytes <= s.budget_bytes,
            "budget broken: {s}"
        );
    }
    let run = Run {
        time,
        hit_rate: if lookups == 0 {
            1.0
        } else {
            hits as f64 / lookups as f64
        },
        evictions,
        peak,
        budget,
    };
    (run, out.film.pixels)
}

fn rmse(a: &[glam::Vec3], b: &[glam::Vec3]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).length_squared() as f64 / 3.0)
        .sum();
    (s / a.len() as f64).sqrt()
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick" || a == "--test");
    let scene =
        tracer::loader::load_gltf(&root().join("assets/demo/demo.gltf")).expect("demo scene");
    let (w, spp) = if quick { (96, 2) } else { (240, 8) };
    let rs = RenderSettings {
        width: w,
        height: w * 2 / 3,
        spp,
        max_depth: 4,
        ..RenderSettings::default()
    };
    let tiles = TileOptions {
        cache_dir: Some(std::env::temp_dir().join("btf-trace-bench-tiles")),
        ..TileOptions::default()
    };
    // Both demo datasets together (decoded): the 100 % budget.
    let full_bytes: u64 = ["assets/btf/fabric", "assets/btf/corduroy"]
        .iter()
        .map(|d| {
            btf::describe(&root().join(d))
                .expect("dataset")
                .decoded_bytes
        })
        .sum();
    let with_indirect =
        |mode: BtfMode, filter: BtfFilter, indirect: BtfIndirect, budget: u64| BtfSettings {
            cache_budget: budget,
            tiles: tiles.clone(),
            mode,
            filter: Some(filter),
            indirect,
            ..BtfSettings::default()
        };
    let with = |mode: BtfMode, filter: BtfFilter, budget: u64| {
        with_indirect(mode, filter, BtfIndirect::Full, budget)
    };
    let big = full_bytes * 2;
    // Warm the tile cache and the OS file cache once.
    render(
        &prepare(&scene, &with(BtfMode::Full, BtfFilter::Exact, big)),
        &rs,
    );
    println!(
        "demo scene {}x{} at {} spp, max depth 4, {} threads",
        rs.width,
        rs.height,
        rs.spp,
        rayon::current_num_threads()
    );

    // 1. Cold and warm times, modes interleaved.
    use BtfFilter::{Exact, Stochastic};
    use BtfIndirect::{Full, Mean};
    let modes = [
        ("smooth", BtfMode::Smooth, Exact, Full),
        ("BTF exact", BtfMode::Full, Exact, Full),
        ("BTF stochastic", BtfMode::Full, Stochastic, Full),
        ("exact, mean@bounce", BtfMode::Full, Exact, Mean),
        ("stoch., mean@bounce", BtfMode::Full, Stochastic, Mean),
    ];
    let reps = if quick { 1 } else { 5 };
    let mut cold = [Duration::MAX; 5];
    let mut warm = [Duration::MAX; 5];
    let mut images: Vec<Vec<glam::Vec3>> = vec![Vec::new(); 5];
    for _ in 0..reps {
        for (k, &(_, mode, filter, indirect)) in modes.iter().enumerate() {
            let p = prepare(&scene, &with_indirect(mode, filter, indirect, big));
            let (c, _) = render(&p, &rs);
            let (wr, img) = render(&p, &rs);
            cold[k] = cold[k].min(c.time);
            warm[k] = warm[k].min(wr.time);
            images[k] = img;
        }
    }
    // 2. Noise (and, for the mean at bounces, bias) at equal samples against a converged exact
    // reference.
    let ref_rs = RenderSettings {
        spp: if quick { 8 } else { 128 },
        seed: 99,
        ..rs.clone()
    };
    let (_, reference) = render(
        &prepare(&scene, &with(BtfMode::Full, BtfFilter::Exact, big)),
        &ref_rs,
    );
    let errors: Vec<f64> = images.iter().map(|img| rmse(img, &reference)).collect();
    println!(
        "1-2. equal samples, cache holds the datasets (fastest of {reps}; target <= 1.3x smooth); RMSE vs a {}-spp exact reference; efficiency = 1/(RMSE² · warm time) relative to exact:",
        ref_rs.spp
    );
    for (k, (name, _, _, _)) in modes.iter().enumerate() {
        let eff = 1.0
            / (errors[k] * errors[k] * warm[k].as_secs_f64())
            / (1.0 / (errors[1] * errors[1] * warm[1].as_secs_f64()));
        println!(
            "   {name:<20} cold {:.3} s = {:.2}x smooth, warm {:.3} s = {:.2}x smooth, RMSE {:.5}, efficiency {:.2}x",
            cold[k].as_secs_f64(),
            cold[k].as_secs_f64() / cold[0].as_secs_f64(),
            warm[k].as_secs_f64(),
            warm[k].as_secs_f64() / warm[0].as_secs_f64(),
            errors[k],
            eff
        );
    }

    // 3. Budgets (one cold render each: misses are what these rows measure), on a quarter of the
    // pixels and half the samples: at small budgets every miss decodes an image.
    let small = RenderSettings {
        width: rs.width / 2,
        height: rs.height / 2,
        spp: (rs.spp / 2).max(1),
        ..rs.clone()
    };
    println!(
        "3. budget (% of the {:.1} MiB of both datasets), {}x{} at {} spp, cold render: hit rate, evictions, time, time vs 100 % exact",
        full_bytes as f64 / 1048576.0,
        small.width,
        small.height,
        small.spp
    );
    let at = |pct: u64, filter: BtfFilter, indirect: BtfIndirect| {
        let budget = if pct == 100 {
            full_bytes + 1024
        } else {
            full_bytes * pct / 100
        };
        render(
            &prepare(
                &scene,
                &with_indirect(BtfMode::Full, filter, indirect, budget),
            ),
            &small,
        )
        .0
    };
    let full = at(100, Exact, Full);
    for pct in [100u64, 50, 25, 10, 5] {
        for (name, filter, indirect) in [
            ("exact", Exact, Full),
            ("stochastic", Stochastic, Full),
            ("stoch.+mean", Stochastic, Mean),
        ] {
            let r = if pct == 100 && filter == Exact {
                full
            } else {
                at(pct, filter, indirect)
            };
            println!(
                "   {pct:>3} % {name:<11}: {:>7.3} % hits, {:>8} evictions, {:>7.2} s, {:>6.2}x, peak {:.1} of {:.1} MiB",
                100.0 * r.hit_rate,
                r.evictions,
                r.time.as_secs_f64(),
                r.time.as_secs_f64() / full.time.as_secs_f64(),
                r.peak as f64 / 1048576.0,
                r.budget as f64 / 1048576.0
            );
        }
    }
    // 4. At the minimum nearly every evaluation decodes slices: measure it on a small image and
    // compare with the full cache on the same image.
    let tiny = RenderSettings {
        width: 48,
        height: 32,
        spp: 1,
        ..rs.clone()
    };
    let slice = 64 * 64 * 3;
    let tiny_full = render(
        &prepare(&scene, &with(BtfMode::Full, BtfFilter::Exact, big)),
        &tiny,
    )
    .0;
    for (name, filter, indirect) in [
        ("exact", Exact, Full),
        ("stochastic", Stochastic, Full),
        ("stochastic + mean at bounces", Stochastic, Mean),
    ] {
        let minimum = render(
            &prepare(
                &scene,
                &with_indirect(BtfMode::Full, filter, indirect, 2 * 9 * slice),
            ),
            &tiny,
        )
        .0;
        println!(
            "4. minimum budget (9 slices per dataset), {name}, {}x{} at 1 spp: {:.3} % hits, {} evictions, {:.2} s vs {:.2} s with the full cache (exact) = {:.1}x",
            tiny.width,
            tiny.height,
            100.0 * minimum.hit_rate,
            minimum.evictions,
            minimum.time.as_secs_f64(),
            tiny_full.time.as_secs_f64(),
            minimum.time.as_secs_f64() / tiny_full.time.as_secs_f64()
        );
    }
}
