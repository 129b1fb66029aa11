//! `btf-trace farm slurm SCENE [render options] --frames A..B --tiles N --out DIR [--submit]`:
//! writes a Slurm job array with one task per frame × tile and a merge job that waits for it
//! (`afterok`), and submits them with `--submit`.
//!
//! Each task renders `--tile I/N` of one `--frame F` to `DIR/parts/` with `--skip-complete`, so a
//! requeued or resubmitted array only renders the parts that are missing or were interrupted;
//! the merge job (one task per frame) writes `DIR/frame_####.exr` (or the `-o` name pattern).
//! A task asks for the cores `--threads` gives and the memory the render's own estimate gives
//! for one tile (film, BTF cache budget, scene) plus a margin.

use crate::frames::{FrameRange, frame_path, has_pattern, parse_frames};
use crate::memory::{MemoryEstimate, human_bytes};
use anyhow::{Context, Result, bail};
use clap::Parser as _;
use clap::{Args, Subcommand};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use tracer::CameraSelect;
use tracer::render::select_camera;

/// `btf-trace farm`.
#[derive(Debug, Args)]
pub struct FarmArgs {
    /// The scheduler.
    #[command(subcommand)]
    pub scheduler: Scheduler,
}

/// Schedulers `farm` writes jobs for.
#[derive(Debug, Subcommand)]
pub enum Scheduler {
    /// Slurm: an sbatch job array (one task per frame × tile) and a merge job after it.
    Slurm(SlurmArgs),
}

/// `btf-trace farm slurm`: the farm's own options are read from among the render options, so the
/// command line reads as the issue writes it: `farm slurm SCENE [render options] --frames A..B
/// --tiles N --out DIR [--submit]`.
#[derive(Debug, Args)]
#[command(after_help = "Farm options (anywhere after `slurm`):\n  \
    --tiles N          tiles per frame (bands of rows), one array task each [default: 1]\n  \
    --out DIR          folder for scripts, logs, parts and merged frames (shared by all nodes)\n  \
    --frames A..B      frames to render (both included) [default: the rest pose]\n  \
    --submit           submit with sbatch (otherwise print how to)\n  \
    --partition NAME   sbatch --partition\n  \
    --time TIME        sbatch --time per task, e.g. 2:00:00\n\
    Render options are those of `btf-trace SCENE`; --threads is the cores per task (4 if 0).")]
pub struct SlurmArgs {
    /// SCENE, render options and farm options, in any order.
    #[arg(
        value_name = "SCENE [OPTIONS]",
        trailing_var_arg = true,
        allow_hyphen_values = true,
        required = true
    )]
    pub args: Vec<String>,
}

/// The farm's own options, taken out of a `farm slurm` command line.
#[derive(Debug, Default)]
struct FarmOptions {
    tiles: u32,
    out: Option<PathBuf>,
    frames: Option<FrameRange>,
    submit: bool,
    partition: Option<String>,
    time: Option<String>,
}

/// Splits `args` into the farm's options and the render's (passed on to the tasks as typed,
/// which keeps every render option, present and future).
fn split_options(args: &[String]) -> Result<(FarmOptions, Vec<String>)> {
    let mut farm = FarmOptions {
        tiles: 1,
        ..FarmOptions::default()
    };
    let mut render = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let (name, inline) = match a.split_once('=') {
            Some((n, v)) if n.starts_with("--") => (n, Some(v.to_string())),
            _ => (a.as_str(), None),
        };
        let mut value = |name: &str| -> Result<String> {
            match &inline {
                Some(v) => Ok(v.clone()),
                None => it
                    .next()
                    .cloned()
                    .ok_or_else(|| anyhow::anyhow!("{name} needs a value (see farm slurm --help)")),
            }
        };
        match name {
            "--submit" => farm.submit = true,
            "--tiles" => {
                let v = value(name)?;
                farm.tiles = v.parse().ok().filter(|&n| n >= 1).ok_or_else(|| {
                    anyhow::anyhow!("--tiles {v}: give a positive number of tiles per frame")
                })?;
            }
            "--out" => farm.out = Some(PathBuf::from(value(name)?)),
            "--frames" => {
                let v = value(name)?;
                farm.frames = Some(parse_frames(&v).map_err(|e| anyhow::anyhow!("--frames {e}"))?);
            }
            "--partition" => farm.partition = Some(value(name)?),
            "--time" => farm.time = Some(value(name)?),
            "--tile" | "--crop" => {
                bail!("farm splits frames itself: use --tiles N instead of {name}")
            }
            "--frame" => bail!("farm renders --frames A..B (one frame: --frames F..F)"),
            "--skip-complete" => {
                bail!("farm tasks always skip complete parts; drop --skip-complete")
            }
            _ => render.push(a.clone()),
        }
    }
    Ok((farm, render))
}

/// Runs `btf-trace farm ...`.
pub fn run(args: &FarmArgs) -> Result<()> {
    match &args.scheduler {
        Scheduler::Slurm(a) => run_slurm(a),
    }
}

/// Takes `-o`/`--output` (and `--threads`, which the task script sets) out of the render options:
/// the merged frames' name pattern (a file
/// name inside --out, `.exr`) [default: frame_####.exr, or frame.exr without --frames].
fn take_output(options: &[String], frames: bool) -> Result<(Vec<String>, PathBuf)> {
    let mut rest = Vec::new();
    let mut output = None;
    let mut it = options.iter();
    while let Some(a) = it.next() {
        if a == "-o" || a == "--output" {
            output = it.next().cloned();
        } else if a == "--threads" {
            // The task script passes the cores it asked Slurm for.
            it.next();
        } else if let Some(v) = a.strip_prefix("--output=") {
            output = Some(v.to_string());
        } else if let Some(v) = a
            .strip_prefix("-o")
            .filter(|v| !v.is_empty() && !a.starts_with("--"))
        {
            output = Some(v.trim_start_matches('=').to_string());
        } else if !a.starts_with("--threads=") {
            rest.push(a.clone());
        }
    }
    let pattern = match output {
        None => PathBuf::from(if frames {
            "frame_####.exr"
        } else {
            "frame.exr"
        }),
        Some(o) => {
            let name = Path::new(&o)
                .file_name()
                .map(PathBuf::from)
                .unwrap_or_default();
            if name.extension().and_then(|e| e.to_str()) != Some("exr") {
                bail!(
                    "-o {o}: farm merges EXR files; give a name such as shot_####.exr (it goes into --out)"
                );
            }
            name
        }
    };
    Ok((rest, pattern))
}

/// `s` quoted for bash.
fn sh(s: &str) -> String {
    if !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_./=:,+@%^".contains(&b))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

fn run_slurm(args: &SlurmArgs) -> Result<()> {
    let (farm, options) = split_options(&args.args)?;
    // The render options must be valid render options: parse them as `btf-trace` would.
    let cli = crate::args::Cli::try_parse_from(
        std::iter::once("btf-trace".to_string()).chain(options.iter().cloned()),
    )
    .map_err(|e| {
        let text = e.to_string();
        let first = text
            .lines()
            .next()
            .unwrap_or("")
            .trim_start_matches("error: ");
        anyhow::anyhow!("farm slurm: {first} (render options are those of btf-trace SCENE)")
    })?;
    if cli.command.is_some() {
        bail!("farm slurm SCENE [render options]: give a scene, not another verb");
    }
    let r = &cli.render;
    let Some(scene) = r.scene.as_deref() else {
        bail!("no scene given: btf-trace farm slurm SCENE --tiles N --out DIR [options]");
    };
    let Some(out) = farm.out.as_deref() else {
        bail!("farm slurm needs --out DIR: the folder for scripts, logs, parts and frames");
    };
    if r.aov.is_some() {
        bail!("farm renders images; drop --aov");
    }
    // -o names the merged frames inside --out; the tasks get their own -o.
    let (options, pattern) = take_output(&options, farm.frames.is_some())?;
    let frames: Vec<Option<i32>> = match farm.frames {
        Some(r) => r.frames().map(Some).collect(),
        None => vec![None],
    };
    if frames.len() > 1 && !has_pattern(&pattern) {
        bail!(
            "-o {}: several frames need a frame pattern such as shot_####.exr",
            pattern.display()
        );
    }
    let tasks = frames.len() as u64 * farm.tiles as u64;
    if tasks > 1_000_000 {
        bail!("{tasks} tasks: fewer frames or tiles, please (Slurm arrays have a size limit)");
    }

    // Load the scene now: errors show at submission, not on the cluster, and the height and
    // BTF hints decide the memory a task needs.
    let scene_data = tracer::loader::load_gltf(scene)?;
    if let Some(a) = r.animation.as_deref() {
        match &scene_data.rig {
            Some(rig) => {
                tracer::animation::AnimationSelect::parse(a).resolve(&rig.animations, scene)?;
            }
            None => bail!("--animation {a}: {} has no animations", scene.display()),
        }
    }
    let height = match r.height {
        Some(h) => h,
        None => {
            let camera = r
                .camera
                .as_deref()
                .map(CameraSelect::parse)
                .unwrap_or_default();
            let c = select_camera(&scene_data, &camera, 4.0 / 3.0)?;
            let aspect = c.aspect_ratio().unwrap_or(4.0 / 3.0);
            ((r.width as f32 / aspect).round() as u32).clamp(1, 65536)
        }
    };
    if farm.tiles > height {
        bail!(
            "--tiles {}: a {}x{height} image has only {height} rows; use at most {height} tiles",
            farm.tiles,
            r.width
        );
    }
    let threads = if r.threads == 0 { 4 } else { r.threads };
    let band = height.div_ceil(farm.tiles);
    let estimate = MemoryEstimate {
        film: MemoryEstimate::film_bytes(r.width, band),
        btf_caches: if r.btf.is_empty() && scene_data.btf_hints.is_empty() {
            0
        } else {
            r.btf_cache.unwrap_or(512 << 20)
        },
        scene: MemoryEstimate::scene_bytes(&scene_data),
    };
    // The binary, BVH build buffers and thread stacks: a margin the estimate does not count.
    const MARGIN: u64 = 256 << 20;
    let mem_mb = (estimate.total() + MARGIN).div_ceil(1 << 20);

    for sub in ["parts", "logs"] {
        std::fs::create_dir_all(out.join(sub))
            .with_context(|| format!("{}: cannot create the farm folder", out.display()))?;
    }
    let out = out
        .canonicalize()
        .with_context(|| format!("{}: cannot resolve the farm folder", out.display()))?;
    let cwd = std::env::current_dir().context("cannot read the current folder")?;
    let exe = std::env::current_exe().context("cannot find the btf-trace binary")?;
    let options: Vec<String> = options.iter().map(|a| sh(a)).collect();
    let n = farm.tiles;
    let frame_list: Vec<String> = frames
        .iter()
        .map(|f| f.map_or("-".to_string(), |f| f.to_string()))
        .collect();
    let part =
        |f: &str, tile: &str| format!("{}/parts/frame_{f}_tile_{tile}of{n}.exr", out.display());
    let merged = |f: Option<i32>| {
        let p = out.join(&pattern);
        match f {
            Some(f) => frame_path(&p, f),
            None => p,
        }
    };

    let mut head = String::new();
    let sbatch_common = |s: &mut String, name: &str| {
        let _ = writeln!(s, "#SBATCH --job-name={name}");
        let _ = writeln!(s, "#SBATCH --chdir={}", sh(&cwd.display().to_string()));
        if let Some(p) = &farm.partition {
            let _ = writeln!(s, "#SBATCH --partition={}", sh(p));
        }
        if let Some(t) = &farm.time {
            let _ = writeln!(s, "#SBATCH --time={}", sh(t));
        }
    };
    head.push_str("#!/usr/bin/env bash\n");
    let mut render = head.clone();
    sbatch_common(&mut render, "btf-render");
    let _ = writeln!(render, "#SBATCH --array=0-{}", tasks - 1);
    let _ = writeln!(render, "#SBATCH --ntasks=1");
    let _ = writeln!(render, "#SBATCH --cpus-per-task={threads}");
    let _ = writeln!(render, "#SBATCH --mem={mem_mb}M");
    let _ = writeln!(
        render,
        "#SBATCH --output={}/logs/render_%A_%a.log",
        out.display()
    );
    let _ = writeln!(render, "#SBATCH --open-mode=append");
    let _ = write!(
        render,
        "# Written by btf-trace farm slurm: {} frame(s) x {n} tile(s) of {}.\n\
         # Task T renders tile T % {n} + 1 of frame number T / {n} in the list below; a part that\n\
         # is already complete is skipped (--skip-complete), so resubmitting finishes what is missing.\n\
         set -euo pipefail\n\
         frames=({})\n\
         task=${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch}}\n\
         frame=${{frames[task / {n}]}}\n\
         tile=$(( task % {n} + 1 ))\n\
         frame_opt=()\n\
         if [[ $frame != - ]]; then frame_opt=(--frame \"$frame\"); fi\n\
         exec {} {} \"${{frame_opt[@]}}\" --tile \"$tile/{n}\" --threads {threads} --skip-complete \\\n    -o \"{}/parts/frame_${{frame}}_tile_${{tile}}of{n}.exr\"\n",
        frames.len(),
        scene.display(),
        frame_list.join(" "),
        sh(&exe.display().to_string()),
        options.join(" "),
        out.display(),
    );

    let mut merge = head.clone();
    sbatch_common(&mut merge, "btf-merge");
    let _ = writeln!(merge, "#SBATCH --array=0-{}", frames.len() - 1);
    let _ = writeln!(merge, "#SBATCH --ntasks=1");
    let _ = writeln!(merge, "#SBATCH --cpus-per-task=1");
    let merge_mb = (MemoryEstimate::film_bytes(r.width, height) * 2 + MARGIN).div_ceil(1 << 20);
    let _ = writeln!(merge, "#SBATCH --mem={merge_mb}M");
    let _ = writeln!(
        merge,
        "#SBATCH --output={}/logs/merge_%A_%a.log",
        out.display()
    );
    let _ = writeln!(
        merge,
        "# Submitted with --dependency=afterok:<render job>: runs once every part is rendered.\nset -euo pipefail\ncase ${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch}} in"
    );
    for (k, f) in frames.iter().enumerate() {
        let fs = f.map_or("-".to_string(), |f| f.to_string());
        let parts: Vec<String> = (1..=n).map(|t| sh(&part(&fs, &t.to_string()))).collect();
        let _ = writeln!(
            merge,
            "{k}) exec {} merge {} -o {} ;;",
            sh(&exe.display().to_string()),
            parts.join(" "),
            sh(&merged(*f).display().to_string())
        );
    }
    merge.push_str("esac\n");

    let render_path = out.join("render.sbatch");
    let merge_path = out.join("merge.sbatch");
    let submit_path = out.join("submit.sh");
    let submit = format!(
        "#!/usr/bin/env bash\n# Submits the render array, then the merge job after it (afterok).\nset -euo pipefail\n\
         render=$(sbatch --parsable {r})\nrender=${{render%%;*}}\n\
         merge=$(sbatch --parsable --dependency=afterok:$render --kill-on-invalid-dep=yes {m})\n\
         echo \"render job $render, merge job ${{merge%%;*}}\"\n",
        r = sh(&render_path.display().to_string()),
        m = sh(&merge_path.display().to_string()),
    );
    for (p, text) in [
        (&render_path, &render),
        (&merge_path, &merge),
        (&submit_path, &submit),
    ] {
        write_atomic(p, text)?;
    }
    crate::say!(
        "{}: {} frame(s) x {n} tile(s) = {tasks} tasks, each {threads} cores and {} (film {}, BTF cache {}, scene {}, margin {})",
        render_path.display(),
        frames.len(),
        human_bytes(mem_mb << 20),
        human_bytes(estimate.film),
        human_bytes(estimate.btf_caches),
        human_bytes(estimate.scene),
        human_bytes(MARGIN),
    );
    crate::say!(
        "{}: merges each frame into {} after the array (afterok)",
        merge_path.display(),
        out.join(&pattern).display()
    );
    if !farm.submit {
        crate::say!(
            "submit with: bash {}",
            sh(&submit_path.display().to_string())
        );
        return Ok(());
    }
    let render_id = sbatch(&[], &render_path)?;
    let merge_id = sbatch(
        &[
            &format!("--dependency=afterok:{render_id}"),
            "--kill-on-invalid-dep=yes",
        ],
        &merge_path,
    )?;
    crate::say!("submitted: render job {render_id}, merge job {merge_id}");
    Ok(())
}

/// Runs `sbatch --parsable [extra] SCRIPT` and returns the job id.
fn sbatch(extra: &[&str], script: &Path) -> Result<String> {
    let o = std::process::Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .output()
        .context("cannot run sbatch: is Slurm installed and on PATH? (or leave out --submit)")?;
    if !o.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script.display(),
            String::from_utf8_lossy(&o.stderr).trim().replace('\n', " ")
        );
    }
    let id = String::from_utf8_lossy(&o.stdout);
    let id = id.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        bail!("sbatch {}: unexpected answer {id:?}", script.display());
    }
    Ok(id)
}

fn write_atomic(path: &Path, text: &str) -> Result<()> {
    fileio::write_atomic(path, text.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(s: &str) -> Vec<String> {
        s.split(' ').map(str::to_string).collect()
    }

    #[test]
    fn farm_options_are_not_passed_on() {
        let args = v(
            "s.gltf --spp 4 --tiles 3 --out d --frames 1..2 -o x_##.exr --submit --seed 2 --out=e -ofoo.exr --tiles=2 --btf wood",
        );
        let (farm, render) = split_options(&args).unwrap();
        assert_eq!(
            (farm.tiles, farm.frames, farm.submit),
            (2, Some(FrameRange { first: 1, last: 2 }), true)
        );
        assert_eq!(farm.out, Some(PathBuf::from("e")));
        let (rest, pattern) = take_output(&render, true).unwrap();
        assert_eq!(rest, v("s.gltf --spp 4 --seed 2 --btf wood"));
        let (rest, _) = take_output(&v("s.gltf --threads 3 --threads=2 --seed 1"), false).unwrap();
        assert_eq!(rest, v("s.gltf --seed 1"));
        assert_eq!(pattern, PathBuf::from("foo.exr"));
        assert!(split_options(&v("s.gltf --tile 1/2")).is_err());
        assert!(split_options(&v("s.gltf --tiles 0")).is_err());
        assert!(split_options(&v("s.gltf --frames 3..1")).is_err());
        assert!(split_options(&v("s.gltf --out")).is_err());
    }

    #[test]
    fn shell_quoting() {
        assert_eq!(sh("a/b.exr"), "a/b.exr");
        assert_eq!(sh("it's here"), "'it'\\''s here'");
        assert_eq!(sh(""), "''");
        assert_eq!(sh("$HOME"), "'$HOME'");
    }
}
