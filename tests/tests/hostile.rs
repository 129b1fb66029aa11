//! The hostile-input table (issue 17), one table per class of the issue: reads that trust the
//! file system or a header, unbounded counts, data destroyed, physical nonsense, messages that do
//! not name the culprit. Every input is made here (device files, FIFOs, sparse files, header
//! bombs, shared-child node graphs, outputs equal to inputs, signals, a closed stdout).
//!
//! Each case asserts its exit status (2 with one `error:` line naming every given string, or 0
//! with a stated warning where that is the documented rule), no panic, a peak resident set below
//! [`MAX_RSS_KB`] (from `wait4`'s rusage, per child), a bounded wall time, and that every file
//! that existed before the case is byte-identical afterwards.

use btf::{DirectionSpec, FileKind, GonioOptions, ProceduralMaterial};
use btf_trace_tests::{
    Plane, PlaneCamera, Scratch, base64, btf_trace_bin, dataset_slices as slices,
};
use serde_json::{Value, json};
use std::ffi::OsString;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The most a case may hold resident (500 MB).
const MAX_RSS_KB: i64 = 500 * 1000;

/// Wall time after which a case is killed and fails.
const MAX_TIME: Duration = Duration::from_secs(60);

/// What a case expects.
enum Expect {
    /// Exit 2; the `error:` line names every string.
    Error(Vec<&'static str>),
    /// Exit 0; a `warning:` line names every string (empty: no warning needed).
    Render(Vec<&'static str>),
}

/// What a child did.
struct Run {
    code: Option<i32>,
    signal: Option<i32>,
    stderr: String,
    max_rss_kb: i64,
    took: Duration,
}

/// Runs `btf-trace args` with stdout and stderr captured; measures peak RSS with `wait4`; kills
/// the child after [`MAX_TIME`]. `signals` are (delay after start, signal) sent to the child.
fn run(args: &[OsString], signals: &[(Duration, i32)], close_stdout: bool) -> Run {
    let start = Instant::now();
    let mut child = Command::new(btf_trace_bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn btf-trace");
    let pid = child.id() as libc::pid_t;
    let stdout = child.stdout.take().unwrap();
    let out_thread = if close_stdout {
        // The reader goes away at once: every write to stdout meets a closed pipe (EPIPE).
        drop(stdout);
        None
    } else {
        Some(std::thread::spawn(move || {
            let mut s = stdout;
            let mut v = Vec::new();
            let _ = s.read_to_end(&mut v);
        }))
    };
    let mut stderr = child.stderr.take().unwrap();
    let err_thread = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = stderr.read_to_end(&mut v);
        String::from_utf8_lossy(&v).into_owned()
    });
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watchdog = {
        let done = done.clone();
        let signals = signals.to_vec();
        std::thread::spawn(move || {
            for (at, sig) in signals {
                while start.elapsed() < at {
                    std::thread::sleep(Duration::from_millis(2));
                }
                if !done.load(std::sync::atomic::Ordering::SeqCst) {
                    // SAFETY: signalling our own child, which has not been reaped yet.
                    unsafe { libc::kill(pid, sig) };
                }
            }
            while start.elapsed() < MAX_TIME {
                if done.load(std::sync::atomic::Ordering::SeqCst) {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            // SAFETY: as above.
            unsafe { libc::kill(pid, libc::SIGKILL) };
        })
    };
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid out-parameter; `pid` is our unreaped child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(r, pid, "wait4");
    done.store(true, std::sync::atomic::Ordering::SeqCst);
    let took = start.elapsed();
    watchdog.join().unwrap();
    if let Some(t) = out_thread {
        t.join().unwrap();
    }
    let stderr = err_thread.join().unwrap();
    // The child is reaped; keep std from waiting on it again.
    std::mem::forget(child);
    let (code, signal) = if libc::WIFEXITED(status) {
        (Some(libc::WEXITSTATUS(status)), None)
    } else {
        (None, Some(libc::WTERMSIG(status)))
    };
    Run {
        code,
        signal,
        stderr,
        max_rss_kb: usage.ru_maxrss,
        took,
    }
}

/// Every file below `dir` with its contents (regular files up to 1 MiB) or its length and
/// modification time (larger ones, sparse files included), and the other entries by kind.
fn snapshot(dir: &Path) -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            let Ok(ft) = e.file_type() else { continue };
            let Ok(meta) = std::fs::symlink_metadata(&p) else {
                continue;
            };
            let what = if ft.is_dir() {
                stack.push(p.clone());
                "dir".to_string()
            } else if ft.is_file() && meta.len() <= 1 << 20 {
                let bytes = std::fs::read(&p).unwrap_or_default();
                format!("{} bytes {:016x}", bytes.len(), fnv(&bytes))
            } else if ft.is_file() {
                format!("{} bytes modified {:?}", meta.len(), meta.modified().ok())
            } else {
                format!("{ft:?}")
            };
            out.push((p, what));
        }
    }
    out.sort();
    out
}

fn fnv(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| {
        (h ^ x as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0, "mkfifo");
}

fn symlink(target: &str, link: &Path) {
    std::os::unix::fs::symlink(target, link).unwrap();
}

/// A sparse file of `len` bytes (no blocks on disk).
fn sparse(p: &Path, len: u64) {
    std::fs::File::create(p).unwrap().set_len(len).unwrap();
}

/// Edits the JSON of a written scene in place.
fn edit(scene: &Path, f: impl FnOnce(&mut Value)) {
    let mut doc: Value = serde_json::from_slice(&std::fs::read(scene).unwrap()).unwrap();
    f(&mut doc);
    std::fs::write(scene, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
}

/// A plane scene in its own folder, edited by `f`.
fn scene(root: &Path, name: &str, plane: Plane, f: impl FnOnce(&mut Value, &Path)) -> PathBuf {
    let d = root.join(name);
    std::fs::create_dir_all(&d).unwrap();
    let s = plane.write(&d);
    edit(&s, |doc| f(doc, &d));
    s
}

fn perspective() -> Plane {
    Plane {
        camera: PlaneCamera::Perspective,
        ..Plane::default()
    }
}

/// A PNG texture on the plane's material, stored in `file` (relative to the scene).
fn with_texture(doc: &mut Value, file: &str) {
    doc["images"] = json!([{"uri": file}]);
    doc["textures"] = json!([{"source": 0}]);
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
}

fn small_png() -> Vec<u8> {
    let mut v = Vec::new();
    image::RgbImage::from_pixel(4, 4, image::Rgb([128, 100, 80]))
        .write_to(&mut std::io::Cursor::new(&mut v), image::ImageFormat::Png)
        .unwrap();
    v
}

/// A PNG whose IHDR claims `w × h` (CRC fixed, so only the size is a lie).
fn png_bomb(w: u32, h: u32) -> Vec<u8> {
    let mut v = small_png();
    v[16..20].copy_from_slice(&w.to_be_bytes());
    v[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&v[12..29]);
    v[29..33].copy_from_slice(&crc.to_be_bytes());
    v
}

/// A baseline JPEG whose SOF0 claims `w × h`.
fn jpeg_bomb(w: u16, h: u16) -> Vec<u8> {
    let mut v = Vec::new();
    image::RgbImage::from_pixel(16, 16, image::Rgb([90, 90, 90]))
        .write_to(&mut std::io::Cursor::new(&mut v), image::ImageFormat::Jpeg)
        .unwrap();
    let sof = v.windows(2).position(|m| m == [0xFF, 0xC0]).expect("SOF0");
    v[sof + 5..sof + 7].copy_from_slice(&h.to_be_bytes());
    v[sof + 7..sof + 9].copy_from_slice(&w.to_be_bytes());
    v
}

/// An RGB EXR whose pixels come from `f`.
fn exr_file(p: &Path, w: usize, h: usize, f: impl Fn(usize, usize) -> (f32, f32, f32) + Sync) {
    exr::prelude::write_rgb_file(p, w, h, f).unwrap();
}

/// A 4×2 EXR whose data window is then rewritten to claim `w × h`.
fn exr_bomb(p: &Path, w: i32, h: i32) {
    exr_file(p, 4, 2, |_, _| (0.5, 0.5, 0.5));
    let mut v = std::fs::read(p).unwrap();
    for key in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = v
            .windows(key.len())
            .position(|m| m == key)
            .expect("window attribute")
            + key.len()
            + 4;
        for (k, x) in [0i32, 0, w - 1, h - 1].iter().enumerate() {
            v[at + 4 * k..at + 4 * k + 4].copy_from_slice(&x.to_le_bytes());
        }
    }
    std::fs::write(p, v).unwrap();
}

fn dataset(dir: &Path) {
    let opts = GonioOptions {
        material: ProceduralMaterial::Corduroy,
        size: 16,
        lights: DirectionSpec::coarse(),
        views: DirectionSpec::coarse(),
        format: FileKind::Png,
        seed: 5,
        exposure: 1.0,
        write_manifest: true,
    };
    btf::measure(dir, &opts).expect("measure");
}

/// A copy of dataset `src` (slices only, no manifest) whose `k`-th slice is replaced by `file`
/// (a name relative to the slice's folder) made by `make`. Returns the folder and the new file.
fn dataset_with(
    src: &Path,
    dst: &Path,
    k: usize,
    ext: &str,
    make: impl FnOnce(&Path),
) -> (PathBuf, PathBuf) {
    for f in slices(src) {
        let to = dst.join(f.strip_prefix(src).unwrap());
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(&f, &to).unwrap();
    }
    let victim = slices(dst)[k].clone();
    std::fs::remove_file(&victim).unwrap();
    let new = victim.with_extension(ext);
    make(&new);
    (dst.to_path_buf(), new)
}

/// A Bonn DFMF `.btf` of dataset `src` (2 components per channel), as `btf-trace compress`
/// writes it.
fn bonn_btf(src: &Path, out: &Path) {
    let source = btf::open(src).expect("open dataset");
    let opts = btf::CompressOptions {
        rank: btf::Rank::Components(2),
        ..Default::default()
    };
    let (file, _) = btf::compress(&*source, &opts, &|_, _, _| {}).expect("compress");
    file.save(out).expect("save .btf");
}

/// Two EXR parts (`--tile 1/2`, `--tile 2/2`) of an 8×8 render of `scene`, named `a.exr` and
/// `b.exr` in `dir`.
fn parts(scene: &Path, dir: &Path) -> [PathBuf; 2] {
    std::fs::create_dir_all(dir).unwrap();
    ["1/2", "2/2"].map(|t| {
        let p = dir.join(if t == "1/2" { "a.exr" } else { "b.exr" });
        let mut args = render_args(scene, &p, &["--tile", t]);
        args.push("--progress".into());
        args.push("none".into());
        let st = Command::new(btf_trace_bin())
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .unwrap();
        assert!(st.success(), "rendering part {t}");
        p
    })
}

fn os(v: &[&str]) -> Vec<OsString> {
    v.iter().map(OsString::from).collect()
}

fn name(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().into_owned()
}

/// A case of the table.
struct Case {
    name: &'static str,
    args: Vec<OsString>,
    expect: Expect,
    /// The output the case would write (an earlier good render is placed there first).
    output: Option<PathBuf>,
    /// The error line must also name these (computed paths).
    names: Vec<String>,
    signals: Vec<(Duration, i32)>,
    close_stdout: bool,
}

impl Case {
    fn new(name: &'static str, args: Vec<OsString>, expect: Expect) -> Case {
        Case {
            name,
            args,
            expect,
            output: None,
            names: Vec::new(),
            signals: Vec::new(),
            close_stdout: false,
        }
    }
    fn naming(mut self, s: impl Into<String>) -> Case {
        self.names.push(s.into());
        self
    }
    fn writes(mut self, out: &Path) -> Case {
        self.output = Some(out.to_path_buf());
        self
    }
}

const SENTINEL: &[u8] = b"an earlier good render";

/// Runs the cases; returns one line per failure.
fn check(root: &Path, cases: Vec<Case>) -> Vec<String> {
    let mut failures = Vec::new();
    for c in cases {
        if let Some(o) = &c.output
            && o.parent().is_some_and(Path::is_dir)
            && !o.exists()
        {
            std::fs::write(o, SENTINEL).unwrap();
        }
        let before = snapshot(root);
        let r = run(&c.args, &c.signals, c.close_stdout);
        let after = snapshot(root);
        let mut problems = Vec::new();
        if r.stderr.contains("panicked") || r.code == Some(101) {
            problems.push("panicked".to_string());
        }
        if r.max_rss_kb > MAX_RSS_KB {
            problems.push(format!("peak RSS {} MB", r.max_rss_kb / 1000));
        }
        if r.took > MAX_TIME - Duration::from_secs(5) {
            problems.push(format!("took {:?}", r.took));
        }
        let error_line = r
            .stderr
            .lines()
            .find(|l| l.starts_with("error:"))
            .unwrap_or("")
            .to_string();
        match &c.expect {
            Expect::Error(names) => {
                if r.code != Some(2) {
                    problems.push(format!("exit {:?} (signal {:?}), want 2", r.code, r.signal));
                }
                if error_line.is_empty() {
                    problems.push("no `error:` line".into());
                }
                for n in names.iter().map(|s| s.to_string()).chain(c.names.clone()) {
                    if !error_line.contains(&n) {
                        problems.push(format!("error line does not name {n:?}"));
                    }
                }
                // Nothing that existed may change; a new file is only allowed where no render
                // was expected (none is, for an error).
                if after != before {
                    let changed: Vec<String> = after
                        .iter()
                        .filter(|a| !before.contains(a))
                        .chain(before.iter().filter(|b| !after.contains(b)))
                        .map(|(p, _)| p.display().to_string())
                        .collect();
                    problems.push(format!("files changed: {}", changed.join(", ")));
                }
            }
            Expect::Render(warnings) => {
                if r.code != Some(0) {
                    problems.push(format!("exit {:?} (signal {:?}), want 0", r.code, r.signal));
                }
                for w in warnings {
                    if !r
                        .stderr
                        .lines()
                        .any(|l| l.starts_with("warning:") && l.contains(w))
                    {
                        problems.push(format!("no warning naming {w:?}"));
                    }
                }
                if let Some(o) = &c.output
                    && std::fs::read(o).unwrap_or_default() == SENTINEL
                {
                    problems.push("did not write the render".into());
                }
                // Only the output may have changed.
                let changed: Vec<&PathBuf> = after
                    .iter()
                    .filter(|a| !before.contains(a))
                    .chain(before.iter().filter(|b| !after.contains(b)))
                    .map(|(p, _)| p)
                    .filter(|p| Some(*p) != c.output.as_ref())
                    .collect();
                if !changed.is_empty() {
                    problems.push(format!("other files changed: {changed:?}"));
                }
            }
        }
        eprintln!(
            "{:<58} exit {:?} {:>6} ms {:>5} MB  {}",
            c.name,
            r.code.or(r.signal.map(|s| -s)),
            r.took.as_millis(),
            r.max_rss_kb / 1000,
            error_line.chars().take(150).collect::<String>()
        );
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {}\n    stderr: {}",
                c.name,
                problems.join("; "),
                r.stderr.trim()
            ));
        }
    }
    failures
}

fn report(class: &str, failures: Vec<String>, count: usize) {
    assert!(
        failures.is_empty(),
        "{class}: {} of {count} cases failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// `SCENE` small options `-o OUT` and `extra`.
fn render_args(scene: &Path, out: &Path, extra: &[&str]) -> Vec<OsString> {
    let mut v = vec![scene.as_os_str().to_owned()];
    v.extend(os(&btf_trace_tests::SMALL_RENDER));
    v.extend(os(extra));
    v.push("-o".into());
    v.push(out.as_os_str().to_owned());
    v
}

fn with_btf(mut v: Vec<OsString>, dir: &Path) -> Vec<OsString> {
    v.push("--btf".into());
    v.push(dir.as_os_str().to_owned());
    v.extend(os(&["--btf-tiles", "0"]));
    v
}

#[test]
fn class1_reads_that_trust_the_file_system_or_a_header() {
    let tmp = Scratch::new("hostile-reads");
    let root = tmp.path();
    let out_dir = root.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join("render.png");
    let data = root.join("data");
    dataset(&data);
    let good = scene(root, "good", Plane::default(), |_, _| {});

    let fifo_scene = root.join("pipe.gltf");
    mkfifo(&fifo_scene);
    let zero_scene = root.join("zero.gltf");
    symlink("/dev/zero", &zero_scene);
    let sparse_scene = root.join("huge.glb");
    sparse(&sparse_scene, 5 << 30);
    let sparse_bin = scene(root, "sparse_bin", Plane::default(), |_, d| {
        // The buffer file grows to 2 GB (sparse) after the 144 bytes byteLength declares.
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(d.join("scene.bin"))
            .unwrap();
        f.set_len(2 << 30).unwrap();
    });
    let huge_buffer = scene(root, "huge_buffer", Plane::default(), |doc, d| {
        sparse(&d.join("big.bin"), 5 << 30);
        doc["buffers"][0]["uri"] = json!("big.bin");
        doc["buffers"][0]["byteLength"] = json!(5u64 << 30);
    });
    let short_buffer = scene(root, "short_buffer", Plane::default(), |doc, _| {
        doc["buffers"][0]["byteLength"] = json!(4096);
    });
    let zero_buffer = scene(root, "zero_buffer", Plane::default(), |doc, d| {
        symlink("/dev/zero", &d.join("zero.bin"));
        doc["buffers"][0]["uri"] = json!("zero.bin");
    });
    let fifo_texture = scene(root, "fifo_texture", Plane::default(), |doc, d| {
        mkfifo(&d.join("wood.png"));
        with_texture(doc, "wood.png");
    });
    let urandom_texture = scene(root, "urandom_texture", Plane::default(), |doc, d| {
        symlink("/dev/urandom", &d.join("noise.png"));
        with_texture(doc, "noise.png");
    });
    let bomb_texture = scene(root, "bomb_texture", Plane::default(), |doc, d| {
        std::fs::write(d.join("bomb.jpg"), jpeg_bomb(60000, 60000)).unwrap();
        with_texture(doc, "bomb.jpg");
    });
    let (fifo_slice_ds, fifo_slice) =
        dataset_with(&data, &root.join("fifo_slice"), 3, "png", mkfifo);
    let (zero_slice_ds, zero_slice) =
        dataset_with(&data, &root.join("zero_slice"), 4, "png", |p| {
            symlink("/dev/zero", p)
        });
    let (png_bomb_ds, png_bomb_file) = dataset_with(&data, &root.join("png_bomb"), 5, "png", |p| {
        std::fs::write(p, png_bomb(60000, 60000)).unwrap()
    });
    let (png_small_bomb_ds, png_small_bomb_file) =
        dataset_with(&data, &root.join("png_small_bomb"), 5, "png", |p| {
            std::fs::write(p, png_bomb(8000, 8000)).unwrap()
        });
    let (jpeg_bomb_ds, jpeg_bomb_file) =
        dataset_with(&data, &root.join("jpeg_bomb"), 6, "jpg", |p| {
            std::fs::write(p, jpeg_bomb(60000, 60000)).unwrap()
        });
    let (sparse_slice_ds, sparse_slice) =
        dataset_with(&data, &root.join("sparse_slice"), 7, "png", |p| {
            sparse(p, 3 << 30)
        });
    let fifo_manifest = root.join("fifo_manifest");
    let first_slice = slices(&data)[0].clone();
    dataset_with(&data, &fifo_manifest, 0, "png", |p| {
        std::fs::copy(&first_slice, p).unwrap();
    });
    mkfifo(&fifo_manifest.join("btf.json"));
    let env_bomb = root.join("bomb.exr");
    exr_bomb(&env_bomb, 60000, 60000);
    let env_short = root.join("short.exr");
    exr_bomb(&env_short, 8000, 4000);
    let env_fifo = root.join("sky.exr");
    mkfifo(&env_fifo);
    // Bonn .btf files (the factored reader) and EXR parts (merge).
    let btf_dir = root.join("bonn");
    std::fs::create_dir_all(&btf_dir).unwrap();
    let good_btf = btf_dir.join("good.btf");
    bonn_btf(&data, &good_btf);
    let fifo_btf = btf_dir.join("pipe.btf");
    mkfifo(&fifo_btf);
    let zero_btf = btf_dir.join("zero.btf");
    symlink("/dev/zero", &zero_btf);
    let sparse_btf = btf_dir.join("huge.btf");
    sparse(&sparse_btf, 5 << 30);
    let cut_btf = btf_dir.join("cut.btf");
    {
        let v = std::fs::read(&good_btf).unwrap();
        std::fs::write(&cut_btf, &v[..v.len() / 2]).unwrap();
    }
    let [part_a, part_b] = parts(&good, &root.join("parts"));
    let fifo_part = root.join("parts").join("pipe.exr");
    mkfifo(&fifo_part);
    let bomb_part = root.join("parts").join("bomb.exr");
    exr_bomb(&bomb_part, 60000, 60000);
    let merged = out_dir.join("merged.exr");
    let merge = |parts: &[&Path]| {
        let mut v = os(&["merge"]);
        v.extend(parts.iter().map(|p| p.as_os_str().to_owned()));
        v.push("-o".into());
        v.push(merged.as_os_str().to_owned());
        v
    };

    let e = |v: &[&'static str]| Expect::Error(v.to_vec());
    let cases = vec![
        Case::new(
            "scene is a FIFO",
            render_args(&fifo_scene, &out, &[]),
            e(&["FIFO"]),
        )
        .naming(name(&fifo_scene))
        .writes(&out),
        Case::new(
            "scene is /dev/zero",
            render_args(&zero_scene, &out, &[]),
            e(&["character device"]),
        )
        .naming(name(&zero_scene))
        .writes(&out),
        Case::new(
            "scene is a 5 GB sparse file",
            render_args(&sparse_scene, &out, &[]),
            e(&["limit"]),
        )
        .naming(name(&sparse_scene))
        .writes(&out),
        Case::new(
            "buffer file 2 GB (sparse), byteLength 144: reads 144",
            render_args(&sparse_bin, &out, &[]),
            Expect::Render(vec![]),
        )
        .writes(&out),
        Case::new(
            "buffer byteLength 5 GB",
            render_args(&huge_buffer, &out, &[]),
            e(&["buffer 0", "byteLength", "limit"]),
        )
        .writes(&out),
        Case::new(
            "buffer file shorter than byteLength",
            render_args(&short_buffer, &out, &[]),
            e(&["scene.bin", "4096"]),
        )
        .writes(&out),
        Case::new(
            "buffer is /dev/zero",
            render_args(&zero_buffer, &out, &[]),
            e(&["zero.bin", "character device"]),
        )
        .writes(&out),
        Case::new(
            "texture is a FIFO",
            render_args(&fifo_texture, &out, &[]),
            e(&["wood.png", "FIFO"]),
        )
        .writes(&out),
        Case::new(
            "texture is /dev/urandom",
            render_args(&urandom_texture, &out, &[]),
            e(&["noise.png", "character device"]),
        )
        .writes(&out),
        Case::new(
            "texture JPEG header claims 60000²",
            render_args(&bomb_texture, &out, &[]),
            e(&["image 0", "60000×60000"]),
        )
        .writes(&out),
        Case::new(
            "slice is a FIFO",
            with_btf(render_args(&good, &out, &[]), &fifo_slice_ds),
            e(&["FIFO"]),
        )
        .naming(name(&fifo_slice))
        .writes(&out),
        Case::new(
            "slice is /dev/zero",
            with_btf(render_args(&good, &out, &[]), &zero_slice_ds),
            e(&["character device"]),
        )
        .naming(name(&zero_slice))
        .writes(&out),
        Case::new(
            "slice 3 GB sparse",
            with_btf(render_args(&good, &out, &[]), &sparse_slice_ds),
            e(&["limit"]),
        )
        .naming(name(&sparse_slice))
        .writes(&out),
        Case::new(
            "slice PNG header claims 60000²",
            with_btf(render_args(&good, &out, &[]), &png_bomb_ds),
            e(&["60000×60000", "limit"]),
        )
        .naming(name(&png_bomb_file))
        .writes(&out),
        Case::new(
            "slice PNG header claims 8000² in 70 bytes",
            with_btf(render_args(&good, &out, &[]), &png_small_bomb_ds),
            e(&["8000×8000", "truncated"]),
        )
        .naming(name(&png_small_bomb_file))
        .writes(&out),
        Case::new(
            "slice JPEG of 1 KB claims 60000²",
            with_btf(render_args(&good, &out, &[]), &jpeg_bomb_ds),
            e(&["60000×60000", "limit"]),
        )
        .naming(name(&jpeg_bomb_file))
        .writes(&out),
        Case::new(
            "btf.json is a FIFO",
            with_btf(render_args(&good, &out, &[]), &fifo_manifest),
            e(&["btf.json", "FIFO"]),
        )
        .writes(&out),
        Case::new(
            "--env EXR header claims 60000²",
            render_args(&good, &out, &["--env", env_bomb.to_str().unwrap()]),
            e(&["bomb.exr", "60000×60000"]),
        )
        .writes(&out),
        Case::new(
            "--env EXR header claims 8000×4000 in a few bytes",
            render_args(&good, &out, &["--env", env_short.to_str().unwrap()]),
            e(&["short.exr", "truncated"]),
        )
        .writes(&out),
        Case::new(
            "--env is a FIFO",
            render_args(&good, &out, &["--env", env_fifo.to_str().unwrap()]),
            e(&["sky.exr", "FIFO"]),
        )
        .writes(&out),
        Case::new(
            "--btf Bonn .btf is a FIFO",
            with_btf(render_args(&good, &out, &[]), &fifo_btf),
            e(&["pipe.btf", "FIFO"]),
        )
        .writes(&out),
        Case::new(
            "--btf Bonn .btf is /dev/zero",
            with_btf(render_args(&good, &out, &[]), &zero_btf),
            e(&["zero.btf", "character device"]),
        )
        .writes(&out),
        Case::new(
            "--btf Bonn .btf of 5 GB (sparse)",
            with_btf(render_args(&good, &out, &[]), &sparse_btf),
            e(&["huge.btf", "limit"]),
        )
        .writes(&out),
        Case::new(
            "--btf Bonn .btf cut in half",
            with_btf(render_args(&good, &out, &[]), &cut_btf),
            e(&["cut.btf"]),
        )
        .writes(&out),
        Case::new(
            "merge: a part is a FIFO",
            merge(&[&part_a, &fifo_part]),
            e(&["pipe.exr", "FIFO"]),
        )
        .writes(&merged),
        Case::new(
            "merge: a part's EXR header claims 60000²",
            merge(&[&part_a, &bomb_part]),
            e(&["bomb.exr", "60000×60000"]),
        )
        .writes(&merged),
        Case::new(
            "--skip-complete: the output is a FIFO",
            render_args(&good, &fifo_part, &["--tile", "1/2", "--skip-complete"]),
            e(&["pipe.exr", "FIFO"]),
        ),
        Case::new(
            "merge -o is a FIFO",
            {
                let mut v = os(&["merge"]);
                v.extend([part_a.as_os_str().to_owned(), part_b.as_os_str().to_owned()]);
                v.push("-o".into());
                v.push(fifo_part.as_os_str().to_owned());
                v
            },
            e(&["pipe.exr", "FIFO"]),
        ),
    ];
    let n = cases.len();
    report("class 1", check(root, cases), n);
}

#[test]
fn class2_unbounded_counts() {
    let tmp = Scratch::new("hostile-counts");
    let root = tmp.path();
    let out_dir = root.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join("render.png");
    let good = scene(root, "good", Plane::default(), |_, _| {});
    // 40 levels of two nodes, each the parent of both nodes of the next level: 2^40 instances.
    let shared = scene(root, "shared", Plane::default(), |doc, _| {
        let mut nodes = doc["nodes"].as_array().unwrap().clone();
        let base = nodes.len();
        for level in 0..40 {
            for _ in 0..2 {
                let next = base + 2 * (level + 1);
                let mut n = json!({"mesh": 0, "translation": [0.0, 0.001, 0.0]});
                if level < 39 {
                    n["children"] = json!([next, next + 1]);
                }
                nodes.push(n);
            }
        }
        doc["nodes"] = Value::Array(nodes);
        doc["scenes"][0]["nodes"] = json!([0, 1, 2, base]);
    });
    let cycle = scene(root, "cycle", Plane::default(), |doc, _| {
        let mut nodes = doc["nodes"].as_array().unwrap().clone();
        let base = nodes.len();
        // b → c → b, with b listed as a scene root: every node has one parent.
        nodes.push(json!({"name": "b", "mesh": 0, "children": [base + 1]}));
        nodes.push(json!({"name": "c", "mesh": 0, "children": [base]}));
        doc["nodes"] = Value::Array(nodes);
        doc["scenes"][0]["nodes"] = json!([0, 1, 2, base]);
    });
    let self_child = scene(root, "self_child", Plane::default(), |doc, _| {
        doc["nodes"][0]["children"] = json!([0]);
    });
    let root_child = scene(root, "root_child", Plane::default(), |doc, _| {
        doc["nodes"][1]["children"] = json!([0]);
    });
    let synth_out = root.join("synth_out");
    let mut synth = os(&["synth"]);
    synth.push(synth_out.as_os_str().to_owned());
    synth.extend(os(&["--directions", "0:1,45:4294967295", "--size", "4"]));
    let mut synth_many = os(&["synth"]);
    synth_many.push(root.join("synth_many").as_os_str().to_owned());
    synth_many.extend(os(&[
        "--directions",
        "0:1,10:360,20:360,30:360,40:360,50:360,60:360",
        "--size",
        "4",
    ]));

    let e = |v: &[&'static str]| Expect::Error(v.to_vec());
    let cases = vec![
        Case::new(
            "synth ring of 4294967295 azimuths",
            synth,
            e(&["4294967295", "360"]),
        ),
        Case::new("synth 2161² slices", synth_many, e(&["2161", "100000"])),
        Case::new(
            "--threads 100000",
            render_args(&good, &out, &["--threads", "100000"]),
            e(&["--threads", "1024"]),
        )
        .writes(&out),
        Case::new(
            "shared children, 2^40 instances",
            render_args(&shared, &out, &[]),
            e(&["child of both", "node 4", "node 5"]),
        )
        .writes(&out),
        Case::new(
            "node cycle",
            render_args(&cycle, &out, &[]),
            e(&["cycle", "node 3 (b)", "node 4 (c)"]),
        )
        .writes(&out),
        Case::new(
            "node that is its own child",
            render_args(&self_child, &out, &[]),
            e(&["cycle", "node 0 (plane)"]),
        )
        .writes(&out),
        Case::new(
            "scene root that is also a child",
            render_args(&root_child, &out, &[]),
            e(&["node 0 (plane)", "node 1 (camera)", "root"]),
        )
        .writes(&out),
    ];
    let n = cases.len();
    report("class 2", check(root, cases), n);
}

#[test]
fn class3_data_is_never_destroyed() {
    let tmp = Scratch::new("hostile-data");
    let root = tmp.path();
    let out_dir = root.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join("render.png");
    let data = root.join("data");
    dataset(&data);
    let good = scene(root, "good", Plane::default(), |_, _| {});
    let textured = scene(root, "textured", Plane::default(), |doc, d| {
        std::fs::write(d.join("wood.png"), small_png()).unwrap();
        with_texture(doc, "wood.png");
    });
    let sky = root.join("sky.exr");
    exr_file(&sky, 8, 4, |_, y| (0.2 + y as f32 * 0.1, 0.3, 0.4));
    let slice = slices(&data)[2].clone();
    // A scene of 1 M triangles: loading and building its BVH takes long enough to be
    // interrupted (Ctrl-C during setup, before any sample).
    let big = root.join("big");
    std::fs::create_dir_all(&big).unwrap();
    let big_scene = {
        let n = 700usize;
        let mut bin = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                for c in [i as f32 / n as f32 - 0.5, 0.0, j as f32 / n as f32 - 0.5] {
                    bin.extend_from_slice(&c.to_le_bytes());
                }
            }
        }
        let pos_len = bin.len();
        for j in 0..n {
            for i in 0..n {
                let a = (j * (n + 1) + i) as u32;
                for k in [
                    a,
                    a + n as u32 + 1,
                    a + 1,
                    a + 1,
                    a + n as u32 + 1,
                    a + n as u32 + 2,
                ] {
                    bin.extend_from_slice(&k.to_le_bytes());
                }
            }
        }
        std::fs::write(big.join("grid.bin"), &bin).unwrap();
        let doc = json!({
            "asset": {"version": "2.0"},
            "scene": 0, "scenes": [{"nodes": [0, 1]}],
            "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0.0, 2.0, 0.0], "rotation": [-0.70710677, 0.0, 0.0, 0.70710677]}],
            "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01}}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": (n + 1) * (n + 1), "type": "VEC3", "min": [-0.5, 0.0, -0.5], "max": [0.5, 0.0, 0.5]},
                {"bufferView": 1, "componentType": 5125, "count": n * n * 6, "type": "SCALAR"}],
            "bufferViews": [{"buffer": 0, "byteLength": pos_len}, {"buffer": 0, "byteOffset": pos_len, "byteLength": bin.len() - pos_len}],
            "buffers": [{"byteLength": bin.len(), "uri": "grid.bin"}]
        });
        let p = big.join("grid.gltf");
        std::fs::write(&p, serde_json::to_vec(&doc).unwrap()).unwrap();
        p
    };
    let synth_into = root.join("data_again");
    for f in slices(&data).iter().take(3) {
        let to = synth_into.join(f.strip_prefix(&data).unwrap());
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(f, to).unwrap();
    }
    std::fs::copy(data.join("btf.json"), synth_into.join("btf.json")).unwrap();
    let mut synth = os(&["synth"]);
    synth.push(synth_into.as_os_str().to_owned());
    synth.extend(os(&[
        "--directions",
        "coarse",
        "--size",
        "8",
        "--format",
        "png",
    ]));

    let good_btf = root.join("good.btf");
    bonn_btf(&data, &good_btf);
    // The reader goes by the signature, not the name: a factored file may be called anything.
    let btf_as_exr = root.join("factors.exr");
    std::fs::copy(&good_btf, &btf_as_exr).unwrap();
    let [part_a, part_b] = parts(&good, &root.join("parts"));
    let mut merge_onto_part = os(&["merge"]);
    merge_onto_part.extend([part_a.as_os_str().to_owned(), part_b.as_os_str().to_owned()]);
    merge_onto_part.push("-o".into());
    merge_onto_part.push(part_b.as_os_str().to_owned());
    let compress = |input: &Path, output: &Path| {
        let mut v = os(&["compress"]);
        v.push(input.as_os_str().to_owned());
        v.extend(os(&["--components", "2", "-o"]));
        v.push(output.as_os_str().to_owned());
        v
    };
    let manifest = data.join("btf.json");

    let e = |v: &[&'static str]| Expect::Error(v.to_vec());
    let sky_out = sky.clone();
    let interrupted = |delay_ms: u64| {
        let mut c = Case::new(
            "SIGINT during setup keeps the earlier output",
            render_args(&big_scene, &out, &[]),
            Expect::Error(vec!["interrupted", "nothing was written"]),
        )
        .writes(&out);
        c.signals = vec![(Duration::from_millis(delay_ms), libc::SIGINT)];
        c
    };
    let mut cases = vec![
        Case::new(
            "synth into an existing dataset folder",
            synth,
            e(&["not empty"]),
        )
        .naming(name(&synth_into)),
        Case::new(
            "-o equal to the --env EXR",
            render_args(&good, &sky_out, &["--env", sky.to_str().unwrap()]),
            e(&["-o", "--env map", "sky.exr"]),
        ),
        Case::new(
            "-o equal to a slice of the dataset rendered",
            with_btf(render_args(&good, &slice, &[]), &data),
            e(&["BTF dataset file"]),
        )
        .naming(name(&slice)),
        Case::new(
            "-o equal to the scene's texture, spelt differently",
            render_args(
                &textured,
                &textured.parent().unwrap().join(".").join("wood.png"),
                &[],
            ),
            e(&["scene's file", "wood.png"]),
        ),
        Case::new(
            "-o equal to the Bonn .btf rendered (named .exr)",
            with_btf(render_args(&good, &btf_as_exr, &[]), &btf_as_exr),
            e(&["BTF dataset file", "factors.exr"]),
        ),
        Case::new(
            "merge -o equal to one of its parts",
            merge_onto_part,
            e(&["-o", "part", "b.exr"]),
        ),
        Case::new(
            "compress -o equal to a slice of its dataset",
            compress(&data, &slice),
            e(&["must end in .btf"]),
        )
        .naming(name(&slice)),
        Case::new(
            "compress -o equal to the dataset's btf.json",
            compress(&data, &manifest),
            e(&["must end in .btf", "btf.json"]),
        ),
        Case::new(
            "compress -o equal to the .btf it reads",
            compress(&good_btf, &good_btf),
            e(&["input of the dataset", "good.btf"]),
        ),
    ];
    // The signal lands while the scene loads or its BVH is built: the exit is 2 (our handler
    // ran) and the earlier output is untouched. Before the handler is installed the default
    // action kills the process: also no output change, but then the case must say so.
    // (Setup of this scene takes about 1 s in a debug build: 300 ms lands inside it.)
    for ms in [150, 300] {
        cases.push(interrupted(ms));
    }
    let mut closed = Case::new(
        "closed stdout (EPIPE) after the image is written",
        render_args(&good, &out, &[]),
        Expect::Render(vec![]),
    )
    .writes(&out);
    closed.close_stdout = true;
    cases.push(closed);
    let n = cases.len();
    let mut failures = check(root, cases);

    // A second Ctrl-C while the image is being written: no image half-written under the output
    // name and no temporary file left behind, whatever moment the signals land.
    for ms in [150, 400, 900] {
        let before: Vec<_> = std::fs::read_dir(&out_dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        let big_out = out_dir.join("big.exr");
        let r = run(
            &[
                good.as_os_str().to_owned(),
                "--width".into(),
                "2048".into(),
                "--height".into(),
                "2048".into(),
                "--spp".into(),
                "100000".into(),
                "-o".into(),
                big_out.as_os_str().to_owned(),
            ],
            &[
                (Duration::from_millis(ms), libc::SIGINT),
                (Duration::from_millis(ms + 3), libc::SIGINT),
            ],
            false,
        );
        let after: Vec<_> = std::fs::read_dir(&out_dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        let stray: Vec<_> = after
            .iter()
            .filter(|n| !before.contains(n) && n.to_string_lossy() != "big.exr")
            .collect();
        if !stray.is_empty() || r.stderr.contains("panicked") {
            failures.push(format!(
                "two SIGINTs at {ms} ms: left {stray:?}; stderr {}",
                r.stderr
            ));
        }
        if big_out.exists() && tracer::image_io::read_exr_rgb(&big_out).is_err() {
            failures.push(format!("two SIGINTs at {ms} ms: a broken big.exr"));
        }
        let _ = std::fs::remove_file(&big_out);
    }
    report("class 3", failures, n + 3);
}

#[test]
fn class4_physical_nonsense_is_refused() {
    let tmp = Scratch::new("hostile-physics");
    let root = tmp.path();
    let out_dir = root.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join("render.png");
    let data = root.join("data");
    dataset(&data);
    let good = scene(root, "good", perspective(), |_, _| {});
    let cam = |n: &str, f: fn(&mut Value)| scene(root, n, perspective(), |doc, _| f(doc));
    let yfov0 = cam("yfov0", |d| {
        d["cameras"][0]["perspective"]["yfov"] = json!(0.0)
    });
    let yfov_neg = cam("yfov_neg", |d| {
        d["cameras"][0]["perspective"]["yfov"] = json!(-0.5)
    });
    let yfov_pi = cam("yfov_pi", |d| {
        d["cameras"][0]["perspective"]["yfov"] = json!(3.2)
    });
    let aspect_tiny = cam("aspect_tiny", |d| {
        d["cameras"][0]["perspective"]["aspectRatio"] = json!(1e-30)
    });
    let aspect_huge = cam("aspect_huge", |d| {
        d["cameras"][0]["perspective"]["aspectRatio"] = json!(1e30)
    });
    let scale0 = cam("scale0", |d| {
        d["nodes"][1]["scale"] = json!([0.0, 0.0, 0.0])
    });
    let ortho = |n: &str, f: fn(&mut Value)| scene(root, n, Plane::default(), |doc, _| f(doc));
    let xmag0 = ortho("xmag0", |d| {
        d["cameras"][0]["orthographic"]["xmag"] = json!(0.0)
    });
    let ymag0 = ortho("ymag0", |d| {
        d["cameras"][0]["orthographic"]["ymag"] = json!(0.0)
    });
    let light = |n: &str, f: fn(&mut Value)| {
        scene(root, n, Plane::default(), |doc, _| {
            f(&mut doc["extensions"]["KHR_lights_punctual"]["lights"][0])
        })
    };
    let neg_intensity = light("neg_intensity", |l| l["intensity"] = json!(-5.0));
    let huge_intensity = light("huge_intensity", |l| l["intensity"] = json!(1e38));
    let neg_colour = light("neg_colour", |l| l["color"] = json!([1.0, -1.0, 1.0]));
    let huge_colour = light("huge_colour", |l| l["color"] = json!([1e38, 1.0, 1.0]));
    let spot = light(
        "spot",
        |l| *l = json!({"type": "spot", "intensity": 10.0, "spot": {"innerConeAngle": 0.6, "outerConeAngle": 0.3}}),
    );
    let mat = |n: &str, f: fn(&mut Value)| {
        scene(root, n, Plane::default(), |doc, _| {
            f(&mut doc["materials"][0]["pbrMetallicRoughness"])
        })
    };
    let neg_base = mat("neg_base", |m| {
        m["baseColorFactor"] = json!([-0.5, 0.5, 0.5, 1.0])
    });
    let huge_base = mat("huge_base", |m| {
        m["baseColorFactor"] = json!([1e38, 0.5, 0.5, 1.0])
    });
    let manifest = |n: &str, f: fn(&mut Value)| {
        let d = root.join(n);
        for fl in slices(&data) {
            let to = d.join(fl.strip_prefix(&data).unwrap());
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::copy(&fl, to).unwrap();
        }
        let mut m: Value =
            serde_json::from_slice(&std::fs::read(data.join("btf.json")).unwrap()).unwrap();
        f(&mut m);
        std::fs::write(d.join("btf.json"), serde_json::to_vec(&m).unwrap()).unwrap();
        d
    };
    let neg_mean = manifest("neg_mean", |m| m["mean_color"] = json!([-0.2, 0.1, 0.1]));
    let huge_mean = manifest("huge_mean", |m| {
        m["slices"][3]["mean"] = json!([3e38, 0.1, 0.1])
    });
    let env = |n: &str, v: (f32, f32, f32)| {
        let p = root.join(n);
        exr_file(
            &p,
            8,
            4,
            move |x, y| if (x, y) == (5, 2) { v } else { (0.3, 0.3, 0.3) },
        );
        p
    };
    let env_neg = env("neg.exr", (0.1, -2.0, 0.1));
    let env_nan = env("nan.exr", (f32::NAN, 0.1, 0.1));
    let env_inf = env("inf.exr", (0.1, f32::INFINITY, 0.1));

    let e = |v: &[&'static str]| Expect::Error(v.to_vec());
    let r = |s: &Path| render_args(s, &out, &[]);
    let with_env = |p: &Path| render_args(&good, &out, &["--env", p.to_str().unwrap()]);
    let cases = vec![
        Case::new("camera yfov 0", r(&yfov0), e(&["camera 0", "yfov"])),
        Case::new(
            "camera yfov negative",
            r(&yfov_neg),
            e(&["camera 0", "yfov"]),
        ),
        Case::new("camera yfov ≥ π", r(&yfov_pi), e(&["camera 0", "yfov"])),
        Case::new(
            "camera aspect 1e-30",
            r(&aspect_tiny),
            e(&["camera 0", "aspectRatio"]),
        ),
        Case::new(
            "camera aspect 1e30",
            r(&aspect_huge),
            e(&["camera 0", "aspectRatio"]),
        ),
        Case::new(
            "camera node of scale 0",
            r(&scale0),
            e(&["camera 0", "scale"]),
        ),
        Case::new("orthographic xmag 0", r(&xmag0), e(&["camera 0", "xmag"])),
        Case::new("orthographic ymag 0", r(&ymag0), e(&["camera 0", "ymag"])),
        Case::new(
            "negative light intensity",
            r(&neg_intensity),
            e(&["light 0", "intensity"]),
        ),
        Case::new(
            "light intensity 1e38",
            r(&huge_intensity),
            e(&["light 0", "intensity"]),
        ),
        Case::new(
            "negative light colour",
            r(&neg_colour),
            e(&["light 0", "color"]),
        ),
        Case::new(
            "light colour 1e38",
            r(&huge_colour),
            e(&["light 0", "color"]),
        ),
        Case::new(
            "spot inner cone > outer",
            r(&spot),
            e(&["light 0", "innerConeAngle", "outerConeAngle"]),
        ),
        Case::new(
            "negative baseColorFactor",
            r(&neg_base),
            e(&["material 0 (cloth)", "baseColorFactor"]),
        ),
        Case::new(
            "baseColorFactor 1e38",
            r(&huge_base),
            e(&["material 0 (cloth)", "baseColorFactor"]),
        ),
        Case::new(
            "btf.json mean_color negative (--preview)",
            with_btf(render_args(&good, &out, &["--preview"]), &neg_mean),
            e(&["btf.json", "mean_color"]),
        ),
        Case::new(
            "btf.json slice mean 3e38 (--aov albedo)",
            with_btf(render_args(&good, &out, &["--aov", "albedo"]), &huge_mean),
            e(&["btf.json", "mean"]),
        ),
        Case::new(
            "--env EXR with a negative value",
            with_env(&env_neg),
            e(&["neg.exr", "negative"]),
        ),
        Case::new(
            "--env EXR with NaN",
            with_env(&env_nan),
            e(&["nan.exr", "NaN"]),
        ),
        Case::new(
            "--env EXR with infinity",
            with_env(&env_inf),
            e(&["inf.exr", "infinite"]),
        ),
    ];
    let cases: Vec<Case> = cases.into_iter().map(|c| c.writes(&out)).collect();
    let n = cases.len();
    report("class 4", check(root, cases), n);
}

#[test]
fn class5_messages_name_the_culprit_and_the_fix() {
    let tmp = Scratch::new("hostile-messages");
    let root = tmp.path();
    let out_dir = root.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join("render.png");
    let data = root.join("data");
    dataset(&data);
    let good = scene(root, "good", Plane::default(), |_, _| {});
    // A fully embedded plane beside a 10 GB (sparse) .bin it does not use.
    let embedded = scene(root, "embedded", Plane::default(), |doc, d| {
        let bin = std::fs::read(d.join("scene.bin")).unwrap();
        std::fs::remove_file(d.join("scene.bin")).unwrap();
        doc["buffers"][0]["uri"] = json!(format!(
            "data:application/octet-stream;base64,{}",
            base64(&bin)
        ));
        sparse(&d.join("unrelated.bin"), 10 << 30);
    });
    let root_hint = scene(root, "root_hint", Plane::default(), |doc, _| {
        doc["materials"][0]["extras"] = json!({"btf": "/"});
    });
    let climbing_hint = scene(root, "climbing_hint", Plane::default(), |doc, _| {
        doc["materials"][0]["extras"] = json!({"btf": "../../../../../../../../../../../../.."});
    });
    let missing_hint = scene(root, "missing_hint", Plane::default(), |doc, _| {
        doc["materials"][0]["extras"] = json!({"btf": "btf/velvet"});
    });
    let cache_file = root.join("not_a_folder");
    std::fs::write(&cache_file, b"x").unwrap();
    let locked = root.join("locked");
    std::fs::create_dir_all(&locked).unwrap();
    let mut tile_cache_file = render_args(&good, &out, &["--btf-tiles", "2"]);
    tile_cache_file.extend([
        "--btf".into(),
        data.as_os_str().to_owned(),
        "--btf-tile-cache".into(),
        cache_file.as_os_str().to_owned(),
    ]);
    let mut tile_cache_under_file = render_args(&good, &out, &["--btf-tiles", "2"]);
    tile_cache_under_file.extend([
        "--btf".into(),
        data.as_os_str().to_owned(),
        "--btf-tile-cache".into(),
        cache_file.join("sub").as_os_str().to_owned(),
    ]);
    let mut non_utf8 = render_args(&good, &out, &[]);
    non_utf8.push("--btf".into());
    {
        use std::os::unix::ffi::OsStringExt;
        let mut b = root.join("dat").into_os_string().into_vec();
        b.extend_from_slice(b"\xff\xfe");
        non_utf8.push(OsString::from_vec(b));
    }
    let long_name = out_dir.join(format!("{}.png", "n".repeat(245)));

    let e = |v: &[&'static str]| Expect::Error(v.to_vec());
    let cases = vec![
        Case::new(
            "embedded scene beside a 10 GB unrelated .bin",
            render_args(&embedded, &out, &[]),
            Expect::Render(vec![]),
        )
        .writes(&out),
        Case::new(
            "extras.btf of /",
            render_args(&root_hint, &out, &[]),
            e(&["material cloth", "extras.btf", "root of the file system"]),
        )
        .naming(name(&root_hint))
        .writes(&out),
        Case::new(
            "extras.btf climbing to /",
            render_args(&climbing_hint, &out, &[]),
            e(&["material cloth", "root of the file system"]),
        )
        .writes(&out),
        Case::new(
            "extras.btf naming a missing folder",
            render_args(&missing_hint, &out, &[]),
            e(&["material cloth", "extras.btf", "velvet"]),
        )
        .naming(name(&missing_hint))
        .writes(&out),
        Case::new(
            "--btf-tile-cache that is a file",
            tile_cache_file,
            e(&["--btf-tile-cache", "not_a_folder"]),
        )
        .writes(&out),
        Case::new(
            "--btf-tile-cache below a file",
            tile_cache_under_file,
            e(&["--btf-tile-cache", "not_a_folder"]),
        )
        .writes(&out),
        Case::new("non-UTF-8 --btf path", non_utf8, e(&["dat"])).writes(&out),
        Case::new(
            "output name too long, found before rendering",
            {
                // Large enough that finding it only after rendering would show in the time.
                let mut v = vec![good.as_os_str().to_owned()];
                v.extend(os(&[
                    "--width", "256", "--height", "256", "--spp", "64", "-o",
                ]));
                v.push(long_name.as_os_str().to_owned());
                v
            },
            e(&["too long", "-o"]),
        ),
    ];
    let n = cases.len();
    report("class 5", check(root, cases), n);
}
