//! `--crop`/`--tile` and `btf-trace merge`: merged parts are the full render's file byte for
//! byte, for any tile count and odd image sizes; parts that overlap, leave pixels out, belong to
//! another render, are truncated or were interrupted are refused with an error naming the part.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_btf-trace"))
}

fn cornell() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell.gltf")
}

/// Renders the Cornell box at `w × h` with `extra` options into `out`.
fn render(w: u32, h: u32, extra: &[&str], out: &Path) -> String {
    render_scene(&cornell(), 5, w, h, extra, out)
}

fn render_scene(scene: &Path, seed: u64, w: u32, h: u32, extra: &[&str], out: &Path) -> String {
    let o = bin()
        .arg(scene)
        .args(["--width", &w.to_string(), "--height", &h.to_string()])
        .args(["--spp", "2", "--max-depth", "3", "--threads", "2"])
        .args(["--seed", &seed.to_string()])
        .args(extra)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{extra:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn merge(parts: &[PathBuf], out: &Path) -> std::process::Output {
    bin()
        .arg("merge")
        .args(parts)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

fn merge_ok(parts: &[PathBuf], out: &Path) {
    let o = merge(parts, out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The merge fails with status 2 and one `error:` line that names `culprit` and says `needle`.
fn merge_refuses(parts: &[PathBuf], culprit: &str, needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.exr");
    let o = merge(parts, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    let last = stderr.lines().last().unwrap_or("");
    assert!(
        last.starts_with("error:") && last.contains(culprit) && last.contains(needle),
        "want {culprit:?} and {needle:?} in: {stderr}"
    );
    assert!(!out.exists(), "a refused merge writes nothing");
}

#[test]
fn merged_tiles_are_the_full_render_file() {
    let dir = tempfile::tempdir().unwrap();
    for (w, h) in [(17u32, 11u32), (9, 14)] {
        let full = dir.path().join(format!("full_{w}x{h}.exr"));
        render(w, h, &[], &full);
        let want = std::fs::read(&full).unwrap();
        for n in [1u32, 2, 3, 7] {
            let parts: Vec<PathBuf> = (1..=n)
                .map(|i| {
                    let p = dir.path().join(format!("t{w}x{h}_{i}of{n}.exr"));
                    let out = render(w, h, &["--tile", &format!("{i}/{n}")], &p);
                    if n > 1 {
                        assert!(out.contains("(crop 0,"), "{out}");
                    }
                    p
                })
                .collect();
            // Order of the parts on the command line does not matter.
            let mut shuffled = parts.clone();
            shuffled.reverse();
            let merged = dir.path().join(format!("m{w}x{h}_{n}.exr"));
            merge_ok(&shuffled, &merged);
            assert!(
                std::fs::read(&merged).unwrap() == want,
                "{w}x{h}, {n} tiles: the merged file differs from the full render"
            );
        }
    }
}

#[test]
fn merged_crops_are_the_full_render_file_and_bad_parts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let (w, h) = (15u32, 13u32);
    render(w, h, &[], &d("full.exr"));
    // Four rectangles around an off-centre point.
    let crops = ["0,0,6,5", "6,0,15,5", "0,5,4,13", "4,5,15,13"];
    let parts: Vec<PathBuf> = crops
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let p = d(&format!("c{k}.exr"));
            render(w, h, &["--crop", c], &p);
            p
        })
        .collect();
    merge_ok(&parts, &d("m.exr"));
    assert!(std::fs::read(d("m.exr")).unwrap() == std::fs::read(d("full.exr")).unwrap());

    // Missing: one rectangle left out.
    merge_refuses(&parts[..3], "pixels", "in no part");
    // Overlapping: a part twice, and a rectangle across two others.
    merge_refuses(
        &[parts.clone(), vec![parts[1].clone()]].concat(),
        "c1.exr",
        "overlaps",
    );
    render(w, h, &["--crop", "5,4,7,6"], &d("across.exr"));
    merge_refuses(
        &[parts.clone(), vec![d("across.exr")]].concat(),
        "across.exr",
        "overlaps",
    );
    // Foreign: another seed (settings), another size, another scene.
    render_scene(
        &cornell(),
        6,
        w,
        h,
        &["--crop", "4,5,15,13"],
        &d("seed6.exr"),
    );
    merge_refuses(
        &[parts[..3].to_vec(), vec![d("seed6.exr")]].concat(),
        "seed6.exr",
        "settings",
    );
    render(w, h + 1, &["--crop", "4,5,15,13"], &d("taller.exr"));
    merge_refuses(
        &[parts[..3].to_vec(), vec![d("taller.exr")]].concat(),
        "taller.exr",
        "another",
    );
    let other_scene = d("cornell_copy.gltf");
    let text = std::fs::read_to_string(cornell()).unwrap();
    // The same scene with one changed number is another scene.
    let changed = text.replacen("\"asset\"", "\"extras\":{\"x\":1},\"asset\"", 1);
    assert_ne!(changed, text);
    std::fs::write(&other_scene, changed).unwrap();
    for entry in std::fs::read_dir(cornell().parent().unwrap()).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "bin") {
            std::fs::copy(&p, d(p.file_name().unwrap().to_str().unwrap())).unwrap();
        }
    }
    render_scene(
        &other_scene,
        5,
        w,
        h,
        &["--crop", "4,5,15,13"],
        &d("scene2.exr"),
    );
    merge_refuses(
        &[parts[..3].to_vec(), vec![d("scene2.exr")]].concat(),
        "scene2.exr",
        "another scene",
    );
    // Truncated: the last part cut short.
    let bytes = std::fs::read(&parts[3]).unwrap();
    std::fs::write(d("cut.exr"), &bytes[..bytes.len() - 7]).unwrap();
    merge_refuses(
        &[parts[..3].to_vec(), vec![d("cut.exr")]].concat(),
        "cut.exr",
        "truncated",
    );
    // Not a part: a PNG, and a plain EXR without a record.
    std::fs::write(d("plain.exr"), b"not an exr at all").unwrap();
    merge_refuses(&[d("plain.exr")], "plain.exr", "truncated");
    // Interrupted: a part whose record says so.
    let (mut info, film) = tracer::image_io::read_exr_part(&parts[3]).unwrap();
    info.complete = false;
    tracer::image_io::write_image_part(&film, &d("stopped.exr"), Some(&info)).unwrap();
    merge_refuses(
        &[parts[..3].to_vec(), vec![d("stopped.exr")]].concat(),
        "stopped.exr",
        "interrupted",
    );
}

#[test]
fn skip_complete_skips_only_the_same_finished_part() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.exr");
    let first = render(12, 8, &["--tile", "2/3", "--skip-complete"], &p);
    assert!(first.contains("spp in"), "{first}");
    let before = std::fs::read(&p).unwrap();
    let again = render(12, 8, &["--tile", "2/3", "--skip-complete"], &p);
    assert!(again.contains("already complete"), "{again}");
    assert!(std::fs::read(&p).unwrap() == before);
    // Another tile, or other settings, into the same file: rendered, not skipped.
    let other = render(12, 8, &["--tile", "3/3", "--skip-complete"], &p);
    assert!(other.contains("spp in"), "{other}");
    // An interrupted part is rendered again.
    let (mut info, film) = tracer::image_io::read_exr_part(&p).unwrap();
    info.complete = false;
    tracer::image_io::write_image_part(&film, &p, Some(&info)).unwrap();
    let redo = render(12, 8, &["--tile", "3/3", "--skip-complete"], &p);
    assert!(redo.contains("spp in"), "{redo}");
    // Bad splits are one error line naming the fix.
    for (args, needle) in [
        (vec!["--tile", "9/8"], "1 <= I <= N"),
        (vec!["--tile", "1/9"], "only 8 rows"),
        (vec!["--crop", "0,0,13,8"], "not inside the 12x8 image"),
        (vec!["--crop", "0,0,12"], "X0,Y0,X1,Y1"),
    ] {
        let o = bin()
            .arg(cornell())
            .args(["--width", "12", "--height", "8", "-o"])
            .arg(dir.path().join("x.exr"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}
