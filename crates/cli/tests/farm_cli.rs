//! `btf-trace farm slurm` without a cluster: the scripts it writes ask for what a task needs, and
//! run by hand (Slurm's `#SBATCH` lines are comments to bash) they render every frame × tile,
//! skip finished parts when run again, and merge into the files local full renders write.
//! `tests/slurm/run.sh` runs the same through a real Slurm cluster.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_btf-trace"))
}

fn cornell() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell.gltf")
}

const OPTS: [&str; 10] = [
    "--width",
    "13",
    "--height",
    "10",
    "--spp",
    "2",
    "--max-depth",
    "2",
    "--seed",
    "9",
];

fn run_task(script: &Path, task: u32) -> String {
    let o = Command::new("bash")
        .arg(script)
        .env("SLURM_ARRAY_TASK_ID", task.to_string())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{} task {task}: {}",
        script.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn farm_scripts_render_skip_and_merge_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("farm");
    let o = bin()
        .args(["farm", "slurm"])
        .arg(cornell())
        .args(OPTS)
        .args(["--threads", "1", "--tiles", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("3 tasks") && stdout.contains("submit with: bash"),
        "{stdout}"
    );
    let render = std::fs::read_to_string(out.join("render.sbatch")).unwrap();
    for want in [
        "#SBATCH --array=0-2",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --mem=",
        "--skip-complete",
        "--seed 9",
    ] {
        assert!(render.contains(want), "{want} not in:\n{render}");
    }
    let merge = std::fs::read_to_string(out.join("merge.sbatch")).unwrap();
    assert!(merge.contains("#SBATCH --array=0-0"), "{merge}");
    let submit = std::fs::read_to_string(out.join("submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:$render"), "{submit}");

    for t in 0..3 {
        let log = run_task(&out.join("render.sbatch"), t);
        assert!(log.contains("spp in"), "task {t}: {log}");
    }
    // Run again: every part is complete and skipped.
    for t in 0..3 {
        let log = run_task(&out.join("render.sbatch"), t);
        assert!(log.contains("already complete"), "task {t}: {log}");
    }
    run_task(&out.join("merge.sbatch"), 0);
    let full = dir.path().join("full.exr");
    let o = bin()
        .arg(cornell())
        .args(OPTS)
        .arg("-o")
        .arg(&full)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read(out.join("frame.exr")).unwrap() == std::fs::read(&full).unwrap(),
        "the merged farm output differs from the full render"
    );
}

#[test]
fn farm_refuses_what_it_cannot_split() {
    let dir = tempfile::tempdir().unwrap();
    let c = cornell();
    let d = dir.path().join("f");
    for (args, needle) in [
        (vec!["--tile", "1/2"], "--tiles N instead"),
        (vec!["--tiles", "11"], "only 10 rows"),
        (vec!["-o", "x.png"], "EXR"),
        (vec!["--frames", "1..3", "-o", "shot.exr"], "frame pattern"),
        (vec!["--skip-complete"], "always skip"),
        (vec!["--spp", "0"], "--spp"),
        (
            vec!["--frames", "1..2", "--animation", "walk"],
            "has no animations",
        ),
        (vec!["--frames", "2..1"], "--frames 2..1"),
    ] {
        let o = bin()
            .args(["farm", "slurm"])
            .arg(&c)
            .args(OPTS)
            .args(&args)
            .arg("--out")
            .arg(&d)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}
