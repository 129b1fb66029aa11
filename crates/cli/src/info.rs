//! `btf-trace info DIR|FILE.btf`: what a BTF dataset holds, before anyone renders with it.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `btf-trace info DIR`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The dataset: a UBO2003 folder of slice images, a folder with `btf.json`, or a Bonn
    /// UBO2014 `.btf` file.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// Prints the dataset's directions, slice size, encoding, size on disk and decoded size; for a
/// `.btf` file also its factorisation (K per channel, colour model, cosine flag, memory).
pub fn run(args: &InfoArgs) -> Result<()> {
    let info = btf::describe(&args.dir)?;
    crate::say!("{info}");
    Ok(())
}
