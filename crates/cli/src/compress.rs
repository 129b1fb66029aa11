//! `btf-trace compress DIR -o OUT.btf`: factor a dataset of raw slices into a Bonn DFMF file
//! (`btf::compress`): a few MB that stay resident instead of a slice cache.

use anyhow::{Context, Result, bail};
use btf::compress::ColorModel;
use btf::{CompressOptions, Rank};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `btf-trace compress DIR -o OUT.btf [options]`.
#[derive(Debug, Args)]
pub struct CompressArgs {
    /// The dataset: a UBO2003 folder of slice images or a folder with btf.json.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// The factored file to write (`.btf`; replaced atomically if it exists).
    #[arg(short, long, value_name = "OUT.btf")]
    pub output: PathBuf,
    /// Components kept per channel [default: 16].
    #[arg(long, value_name = "K", conflicts_with = "max_error")]
    pub components: Option<usize>,
    /// Keep the smallest K whose relative RMSE on a sample of slices is at most E in every RGB channel.
    #[arg(long, value_name = "E")]
    pub max_error: Option<f64>,
    /// The largest K that --max-error may choose.
    #[arg(long, value_name = "K", default_value_t = 64)]
    pub max_components: usize,
    /// Stored channels: rgb (model 0), yuv (1) or ylog (11: log luminance, chroma / luminance).
    #[arg(long, default_value = "rgb", value_name = "MODEL")]
    pub color_model: ColorModel,
    /// Power iterations of the randomized SVD (each costs two more passes over the slices).
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub power_iterations: usize,
    /// Sketch columns beyond K.
    #[arg(long, default_value_t = 8, value_name = "N")]
    pub oversampling: usize,
    /// Seed of the random sketch (same seed, same file).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Slices compared with the raw ones at the end: `all`, or a number spread evenly.
    #[arg(long, default_value = "all", value_name = "all|N")]
    pub error_sample: String,
}

/// Compresses the dataset and prints the report.
pub fn run(args: &CompressArgs) -> Result<()> {
    let start = Instant::now();
    let error_sample = match args.error_sample.trim().to_ascii_lowercase().as_str() {
        "all" => None,
        n => match n.parse::<usize>() {
            Ok(n) if n > 0 => Some(n),
            _ => bail!(
                "--error-sample {}: write `all` or a positive number of slices",
                args.error_sample
            ),
        },
    };
    let rank = match (args.components, args.max_error) {
        (_, Some(e)) => Rank::MaxError {
            error: e,
            max_components: args.max_components,
        },
        (Some(k), None) => Rank::Components(k),
        (None, None) => Rank::Components(16),
    };
    if let Rank::MaxError { error, .. } = rank
        && !(error > 0.0 && error < 1.0)
    {
        bail!("--max-error {error}: the relative RMSE target must be in (0, 1), e.g. 0.02");
    }
    check_output_name(&args.output)?;
    let src = btf::open(&args.dir)?;
    check_output_is_not_an_input(&args.output, &args.dir, &*src)?;
    let bound = btf::compress::rank_bound(&*src);
    if let Rank::Components(k) = rank
        && (k == 0 || k > bound)
    {
        bail!(
            "--components {k}: K must be between 1 and {bound}, the rank bound of {} \
             (min({} slices, {} texels))",
            args.dir.display(),
            src.slice_count(),
            src.width() as u64 * src.height() as u64
        );
    }
    let opts = CompressOptions {
        rank,
        color_model: args.color_model,
        power_iterations: args.power_iterations,
        oversampling: args.oversampling,
        seed: args.seed,
        error_sample,
        ..Default::default()
    };

    let bar = std::io::stderr().is_terminal().then(|| {
        let pb = ProgressBar::new(1);
        pb.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {msg:12} [{wide_bar}] {percent}% ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb
    });
    let progress = |stage: btf::compress::Stage, done: u64, total: u64| {
        if let Some(pb) = &bar {
            if pb.length() != Some(total) || pb.message() != stage.to_string() {
                pb.set_message(stage.to_string());
                pb.set_length(total);
                pb.reset_eta();
            }
            pb.set_position(done);
        }
    };
    let (file, report) = btf::compress(&*src, &opts, &progress)?;
    if let Some(pb) = &bar {
        pb.finish_and_clear();
    }
    file.save(&args.output)
        .with_context(|| format!("could not write {}", args.output.display()))?;
    crate::say!(
        "{}: {} slices of {}x{} from {} ({})",
        args.output.display(),
        report.slices,
        src.width(),
        src.height(),
        args.dir.display(),
        src.format_name()
    );
    crate::say!("{report}");
    crate::say!(
        "total {:.1} s including reading and writing",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The output must be a file name ending in `.btf` and its folder must exist.
fn check_output_name(out: &Path) -> Result<()> {
    let ext_ok = out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("btf"));
    if !ext_ok {
        bail!(
            "{}: the output must end in .btf (that is how --btf and glTF extras recognise a factored BTF)",
            out.display()
        );
    }
    if let Some(kind) = fileio::not_regular_kind(out).filter(|&k| k != "a folder") {
        bail!(
            "{}: is {kind}, not a file; writing would replace it: give a file name such as out.btf",
            out.display()
        );
    }
    if out.is_dir() {
        bail!(
            "{}: is a folder; give a file name such as out.btf",
            out.display()
        );
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        bail!(
            "{}: the folder {} does not exist; create it first",
            out.display(),
            parent.display()
        );
    }
    Ok(())
}

/// An existing output that is one of the dataset's files (or its folder) would be destroyed.
fn check_output_is_not_an_input(out: &Path, dir: &Path, src: &dyn btf::SliceSource) -> Result<()> {
    // Same device and inode, whatever the spelling (hard links too); a missing output is no input.
    let same = |p: &Path| fileio::same_file(out, p);
    let mut inputs = vec![dir.to_path_buf(), dir.join(btf::dataset::MANIFEST_NAME)];
    for v in 0..src.views().len() as u32 {
        for l in 0..src.lights().len() as u32 {
            inputs.extend(src.slice_path(l, v));
        }
    }
    if let Some(p) = inputs.iter().find(|p| same(p)) {
        bail!(
            "{}: the output is an input of the dataset ({}); choose another output file",
            out.display(),
            p.display()
        );
    }
    Ok(())
}
