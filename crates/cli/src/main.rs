//! `btf-trace`: render glTF 2.0 scenes with measured BTF materials.
//!
//! `btf-trace SCENE [options]` renders (see `args.rs` for the options); other verbs are
//! subcommands (`compress`, `info`, `roll`, `synth`, `merge` — added in their own files). Errors print one `error:` line
//! and exit with status 2.

/// `println!` that ignores a closed standard output (`btf-trace … | head -1`): the image is
/// already written by then, and a summary nobody reads is no reason to panic.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

mod args;
mod compress;
mod farm;
mod frames;
mod info;
mod memory;
mod merge;
mod progress;
mod render;
mod roll;
mod split;
mod synth;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = args::Cli::parse();
    let result = match cli.command {
        Some(command) => match command {
            args::Command::Compress(a) => compress::run(&a),
            args::Command::Info(a) => info::run(&a),
            args::Command::Roll(a) => roll::run(&a),
            args::Command::Synth(a) => synth::run(&a),
            args::Command::Merge(a) => merge::run(&a),
            args::Command::Farm(a) => farm::run(&a),
        },
        None => render::run(cli.render),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of causes joined, the way anyhow's alternate Display does.
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}
