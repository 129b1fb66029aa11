//! BTF rendering cost, as ratios measured in one run (the machine is noisy; absolute times are not
//! comparable between runs). On the bundled demo scene (`assets/demo`, two BTF datasets):
//!
//! 1. full BTF versus `--smooth` at equal samples, cache holding both datasets (target ≤ 1.3×);
//! 2. the slice-cache hit rate and time at budgets of 5, 10, 25, 50 and 100 % of the datasets —
//!    the lookups are those of a real path-traced render (camera, light and bounce directions);
//! 3. the smallest legal budget (9 slices per dataset), the paper's "buffer" at its worst.
//!
//! `cargo bench -p tracer --bench btf_render` (add `-- --quick` for a smaller image).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tracer::btf_assign::{BtfSettings, assign_btfs};
use tracer::btf_material::BtfMode;
use tracer::btf_tiles::TileOptions;
use tracer::{RenderSettings, Scene};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[derive(Clone, Copy)]
struct Run {
    time: Duration,
    hit_rate: f64,
    evictions: u64,
    peak: usize,
    budget: usize,
}

fn run(base: &Scene, settings: &BtfSettings, rs: &RenderSettings) -> Run {
    let mut scene = base.clone();
    let assigned = assign_btfs(&mut scene, &[], settings).expect("assign BTFs");
    let t = Instant::now();
    tracer::render(&scene, rs, &|_, _| {}).expect("render");
    let time = t.elapsed();
    let (mut lookups, mut hits, mut evictions, mut peak, mut budget) =
        (0u64, 0u64, 0u64, 0usize, 0usize);
    for a in &assigned {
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
    Run {
        time,
        hit_rate: if lookups == 0 {
            1.0
        } else {
            hits as f64 / lookups as f64
        },
        evictions,
        peak,
        budget,
    }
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
    let with = |mode: BtfMode, budget: u64| BtfSettings {
        cache_budget: budget,
        tiles: tiles.clone(),
        mode,
        ..BtfSettings::default()
    };
    // Warm the tile cache and the OS file cache once.
    run(&scene, &with(BtfMode::Full, full_bytes * 2), &rs);
    let reps = if quick { 1 } else { 3 };
    let median = |f: &dyn Fn() -> Run| {
        let mut v: Vec<Run> = (0..reps).map(|_| f()).collect();
        v.sort_by_key(|r| r.time);
        v.swap_remove(v.len() / 2)
    };

    println!(
        "demo scene {}x{} at {} spp, max depth 4, {} threads",
        rs.width,
        rs.height,
        rs.spp,
        rayon::current_num_threads()
    );
    let smooth = median(&|| run(&scene, &with(BtfMode::Smooth, full_bytes * 2), &rs));
    let full = median(&|| run(&scene, &with(BtfMode::Full, full_bytes * 2), &rs));
    println!(
        "1. BTF vs smooth, cache holds the datasets: {:.2} s vs {:.2} s = {:.2}x (target <= 1.3x)",
        full.time.as_secs_f64(),
        smooth.time.as_secs_f64(),
        full.time.as_secs_f64() / smooth.time.as_secs_f64()
    );
    println!(
        "2. budget (% of the {:.1} MiB of both datasets): hit rate, evictions, time, time vs 100 %",
        full_bytes as f64 / 1048576.0
    );
    for pct in [100u64, 50, 25, 10, 5] {
        let r = if pct == 100 {
            full
        } else {
            median(&|| run(&scene, &with(BtfMode::Full, full_bytes * pct / 100), &rs))
        };
        println!(
            "   {pct:>3} %: {:>7.3} % hits, {:>8} evictions, {:.2} s, {:.2}x, peak {:.1} of {:.1} MiB",
            100.0 * r.hit_rate,
            r.evictions,
            r.time.as_secs_f64(),
            r.time.as_secs_f64() / full.time.as_secs_f64(),
            r.peak as f64 / 1048576.0,
            r.budget as f64 / 1048576.0
        );
    }
    // At the minimum nearly every evaluation decodes slices: measure it on a small image and
    // compare with the full cache on the same image.
    let tiny = RenderSettings {
        width: 48,
        height: 32,
        spp: 1,
        ..rs.clone()
    };
    let slice = 64 * 64 * 3;
    let tiny_full = run(&scene, &with(BtfMode::Full, full_bytes * 2), &tiny);
    let minimum = run(&scene, &with(BtfMode::Full, 2 * 9 * slice), &tiny);
    println!(
        "3. minimum budget (9 slices per dataset), {}x{} at 1 spp: {:.3} % hits, {} evictions, {:.2} s vs {:.2} s with the full cache = {:.1}x",
        tiny.width,
        tiny.height,
        100.0 * minimum.hit_rate,
        minimum.evictions,
        minimum.time.as_secs_f64(),
        tiny_full.time.as_secs_f64(),
        minimum.time.as_secs_f64() / tiny_full.time.as_secs_f64()
    );
}
