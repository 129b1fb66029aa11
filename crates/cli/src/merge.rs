//! `btf-trace merge PARTS... -o FULL.exr`: joins parts rendered with `--crop`/`--tile` into the
//! full image. Parts must be complete renders of one scene, settings, frame and size and cover
//! the image exactly once; anything else is refused with an error naming the part. The merged
//! file is the file a single full render writes, byte for byte.

use anyhow::{Result, bail};
use clap::Args;
use std::path::PathBuf;
use tracer::film::Film;
use tracer::image_io::{OutputFormat, read_exr_part, write_image_part};
use tracer::part::{Crop, PartInfo};

/// `btf-trace merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Parts: EXR files written by `btf-trace SCENE --crop ...` or `--tile I/N`.
    #[arg(value_name = "PARTS", required = true)]
    pub parts: Vec<PathBuf>,
    /// The merged image (`.exr`).
    #[arg(short, long, value_name = "FULL.exr")]
    pub output: PathBuf,
}

/// The merged film and its record, or an error naming the offending part.
pub fn merge_parts(parts: &[PathBuf]) -> Result<(PartInfo, Film)> {
    let Some(first_path) = parts.first() else {
        bail!("no parts given: btf-trace merge PART.exr... -o FULL.exr");
    };
    let mut first: Option<PartInfo> = None;
    let mut film = Film::new(0, 0);
    // Which part (index + 1) wrote each pixel; 0 = none yet.
    let mut owner: Vec<u32> = Vec::new();
    for (k, path) in parts.iter().enumerate() {
        let (info, px) = read_exr_part(path)?;
        if !info.complete {
            bail!(
                "{}: an interrupted render (fewer samples than asked); render this part again",
                path.display()
            );
        }
        match &first {
            None => {
                film = Film::new(info.full.0, info.full.1);
                owner = vec![0; film.pixels.len()];
                first = Some(info.clone());
            }
            Some(f) => {
                if let Some(why) = f.differs_from(&info) {
                    bail!(
                        "{}: belongs to another render than {}: {why}",
                        path.display(),
                        first_path.display()
                    );
                }
            }
        }
        let c = info.crop;
        if c.check_inside(info.full.0, info.full.1).is_err() {
            bail!(
                "{}: its crop {c} is not inside the {}x{} image",
                path.display(),
                info.full.0,
                info.full.1
            );
        }
        let w = film.width as usize;
        for y in c.y0..c.y1 {
            for x in c.x0..c.x1 {
                let i = y as usize * w + x as usize;
                if owner[i] != 0 {
                    bail!(
                        "{}: overlaps {} at pixel ({x}, {y}); give each pixel once (the tiles of one --tile I/N split, or disjoint --crop rectangles)",
                        path.display(),
                        parts[owner[i] as usize - 1].display()
                    );
                }
                owner[i] = k as u32 + 1;
                film.pixels[i] = px.get(x - c.x0, y - c.y0);
            }
        }
    }
    let Some(info) = first else {
        bail!("no parts given");
    };
    let w = film.width;
    let missing: Vec<(u32, u32)> = owner
        .iter()
        .enumerate()
        .filter(|(_, o)| **o == 0)
        .map(|(i, _)| (i as u32 % w, i as u32 / w))
        .collect();
    if let (Some(lo), Some(hi)) = (missing.first(), missing.last()) {
        let x0 = missing.iter().map(|p| p.0).min().unwrap_or(0);
        let x1 = missing.iter().map(|p| p.0).max().unwrap_or(0);
        bail!(
            "{} pixels of the {}x{} image are in no part (within {},{},{},{}); add the missing part (e.g. the --tile or --crop that covers row {})",
            missing.len(),
            info.full.0,
            info.full.1,
            x0,
            lo.1,
            x1 + 1,
            hi.1 + 1,
            lo.1
        );
    }
    Ok((
        PartInfo {
            crop: Crop::full(info.full.0, info.full.1),
            ..info
        },
        film,
    ))
}

/// Runs `btf-trace merge`.
pub fn run(args: &MergeArgs) -> Result<()> {
    if OutputFormat::from_path(&args.output)? != OutputFormat::Exr {
        bail!(
            "{}: merge writes EXR; give an -o FULL.exr name",
            args.output.display()
        );
    }
    tracer::image_io::check_writable(&args.output)?;
    // The parts are read before the output is written, but a part named as the output would be
    // replaced by the merge and lost if the merge had to be redone.
    if let Some(p) = args
        .parts
        .iter()
        .find(|p| fileio::same_file(&args.output, p))
    {
        bail!(
            "-o {}: is the part {}; merging would overwrite it: choose another output name",
            args.output.display(),
            p.display()
        );
    }
    let (info, film) = merge_parts(&args.parts)?;
    write_image_part(&film, &args.output, Some(&info))?;
    crate::say!(
        "{}: {}x{} merged from {} parts{}",
        args.output.display(),
        film.width,
        film.height,
        args.parts.len(),
        info.frame
            .map_or(String::new(), |f| format!(" (frame {f})"))
    );
    Ok(())
}
