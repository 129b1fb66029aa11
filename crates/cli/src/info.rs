//! `btf-trace info DIR`: what a BTF dataset holds, before anyone renders with it.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `btf-trace info DIR`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The dataset: a UBO2003 folder of slice images, or a folder with `btf.json`.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// Prints the dataset's directions, slice size, encoding, size on disk and decoded size.
pub fn run(args: &InfoArgs) -> Result<()> {
    let info = btf::describe(&args.dir)?;
    println!("{info}");
    Ok(())
}
