//! `btf-trace roll DIR`: the BTF Roller analysis on its own (paper §3.3). It prints the sample's
//! regularity class and lattices, what the synthesis does and why, the chosen tile size, seam
//! costs, the repetition measure and time, caches the tile set where renders will find it, and writes a preview:
//! one slice enlarged through the tile set beside plain repetition of the sample.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;
use tracer::btf_tiles::{TileOptions, TileOrigin, tile_set};

/// `btf-trace roll DIR [options]`.
#[derive(Debug, Args)]
pub struct RollArgs {
    /// The dataset folder.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Distinct toroidal source tiles (corner colours); 0 = no synthesis (the sample repeats).
    #[arg(long = "btf-tiles", default_value_t = 2, value_parser = clap::value_parser!(u32).range(0..=6))]
    pub tiles: u32,
    /// Tile side in texels; 0 = detect from the sample.
    #[arg(long = "btf-tile-size", default_value_t = 0, value_name = "PX")]
    pub tile_size: u32,
    /// Seed of the aperiodic tiling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Folder for the tile-set cache [default: DIR/.btf-trace, else the user cache folder].
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// Preview image: synthesis (left) beside plain repetition (right).
    #[arg(
        short,
        long,
        default_value = "roll-preview.png",
        value_name = "FILE.png"
    )]
    pub output: PathBuf,
    /// Side of each half of the preview, texels.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(16..=8192))]
    pub preview_size: u32,
}

/// Runs the analysis (or reads it from the cache) and writes the preview.
pub fn run(args: &RollArgs) -> Result<()> {
    let btf = btf::Btf::open(&args.dir, btf::BtfOptions::default())?;
    let opts = TileOptions {
        tiles: args.tiles,
        tile_size: args.tile_size,
        seed: args.seed,
        cache_dir: args.cache_dir.clone(),
    };
    let t0 = Instant::now();
    let (tiles, origin) = tile_set(&btf, &opts)?;
    let elapsed = t0.elapsed();
    let r = tiles.report();
    match &origin {
        TileOrigin::Identity => crate::say!(
            "no synthesis (--btf-tiles 0): the {}×{} sample repeats as it is",
            btf.width(),
            btf.height()
        ),
        TileOrigin::Cached(p) => crate::say!("tile set read from {}", p.display()),
        TileOrigin::Analysed {
            saved,
            features,
            analysis,
        } => {
            crate::say!(
                "analysed in {:.2} s (features {:.2} s, roller {:.2} s: bounds {:.2} s, search {:.2} s, tiles {:.2} s)",
                elapsed.as_secs_f64(),
                features.as_secs_f64(),
                analysis.as_secs_f64(),
                r.timing.bounds_s,
                r.timing.search_s,
                r.timing.tiles_s
            );
            match saved {
                Some(p) => crate::say!("tile set cached at {}", p.display()),
                None => crate::say!(
                    "warning: could not cache the tile set (dataset folder and user cache are not writable)"
                ),
            }
        }
    }
    if !matches!(origin, TileOrigin::Identity) {
        let l = &r.lattices;
        crate::say!("class: {} ({})", l.class.name(), l.explain());
        let show =
            |x: &Option<roller::Lattice>| x.as_ref().map_or("none".to_string(), |l| l.to_string());
        crate::say!(
            "lattices: fine {}; strongest {}; motif {} ({} autocorrelation peaks)",
            show(&l.fine),
            show(&l.strongest),
            show(&l.motif),
            l.peaks
        );
        crate::say!("synthesis: {}", r.synthesis);
    }
    if !tiles.is_identity() {
        crate::say!(
            "tile size {}×{} texels (searched {}..={}, {} sizes), {} source tiles → {} corner tiles",
            tiles.tile_width(),
            tiles.tile_height(),
            r.size_range[0],
            r.size_range[1],
            r.sizes_tried,
            tiles.colours(),
            tiles.tile_count()
        );
        crate::say!(
            "seam cost q = {:.3} (toroidal cuts; 0 = perfect wrap, 1 = a natural neighbour step), cross seams {:.3}",
            r.seam_cost,
            r.corner_seam_cost
        );
        if let (Some(px), Some(py)) = (r.period[0], r.period[1]) {
            crate::say!("axis periods {px}×{py} texels");
        }
    }
    if !matches!(origin, TileOrigin::Identity) {
        crate::say!(
            "result: cross-seam cost {:.3} (seams between different sources, per step, 1 = a natural neighbour step; \
             0 = one source), repetition {:.3} (correlation of the enlarged texture at the {}×{} sample period; \
             plain repetition = 1)",
            r.corner_seam_cost,
            r.repetition,
            btf.width(),
            btf.height()
        );
    }

    let (l, v) = btf.frontal();
    let slice = btf
        .source()
        .decode(l, v)
        .with_context(|| format!("reading the preview slice of {}", args.dir.display()))?;
    let n = args.preview_size as usize;
    let src = |x: u32, y: u32| slice.texel(x, y);
    let synth = roller::render_preview(&tiles, src, n, n);
    let plain = roller::render_repetition(btf.width(), btf.height(), src, n, n);
    let (pixels, width) = roller::side_by_side(&synth, &plain, n, n, 8, [1.0, 1.0, 1.0]);
    // Slices are dim (they hold reflectance × cos θ_i): scale so the brightest percent is white.
    let mut lum: Vec<f32> = pixels.iter().map(|p| p[0].max(p[1]).max(p[2])).collect();
    let k = (lum.len() as f64 * 0.99) as usize;
    let scale = if lum.is_empty() {
        1.0
    } else {
        let last = lum.len() - 1;
        let (_, p99, _) = lum.select_nth_unstable_by(k.min(last), f32::total_cmp);
        if *p99 > 0.0 { 1.0 / *p99 } else { 1.0 }
    };
    let mut film = tracer::film::Film::new(width as u32, n as u32);
    for (i, p) in pixels.iter().enumerate() {
        let c = glam::Vec3::from(*p) * scale;
        film.set((i % width) as u32, (i / width) as u32, c);
    }
    tracer::image_io::write_image(&film, &args.output)?;
    crate::say!(
        "wrote {} ({}×{}: synthesis left, plain repetition right)",
        args.output.display(),
        width,
        n
    );
    Ok(())
}
