//! The render benchmark of the core: time per sample and error per sample on two scenes, so that
//! efficiency = 1 / (time × relMSE) can be compared between variants and between commits.
//!
//! - `cornell`: `assets/cornell/cornell.gltf` (34 triangles, Lambertian, one point light),
//!   128² (512² with `--full`), 16 spp (64 with `--full`), up to 64 scattering events;
//! - `spheres`: 1000 UV spheres of 1020 triangles each (1.02 M triangles) on a ground plane, one
//!   point light, 160×90 (640×360 with `--full`), 16 spp, up to 8 scattering events. The bench
//!   writes this glTF itself (into the target directory) and loads it through the glTF loader.
//!
//! Each scene is rendered once per variant (samplers, see [`variants`]); the bench prints wall time
//! of the tracing (BVH build excluded), samples/s, rays/s, relMSE = mean over pixels and channels
//! of (x − r)² / (r² + 10⁻²) against a high-sample reference (64 × the bench's spp, independent
//! sampler, another seed) made once and cached in `<target>/bench-render/`, and efficiency relative
//! to the first variant. The reference's own noise adds about 1/64 of an independent-sampler run's relMSE.
//! `--refresh` re-renders the references (do that when a change is meant to alter the converged
//! image); `--quick`/`--test` is a smoke run (tiny images, no reference).
//!
//! The machine may be shared and loaded: compare ratios within one run, and repeat (`--reps N`,
//! the fastest time is kept) where a figure matters.
//!
//! Besides wall time the bench prints the process's CPU time of each render (BVH build excluded)
//! and the efficiency from it (`cpu ×`), which other jobs on the machine disturb much less.
//!
//! `cargo bench -p tracer --bench render [-- --full] [-- --reps 3] [-- --only cornell]
//! [-- --variants sobol-rr3,indep-rr3] [-- --seeds 4]`; `--seeds` also prints the relMSE's
//! standard error over the seeds.

use glam::Vec3;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tracer::sampler::SamplerKind;
use tracer::{RenderSettings, Scene};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn cache_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"));
    target.join("bench-render")
}

/// The variants a scene can be rendered with (sampler, Russian roulette start); the first is the
/// renderer's default and the baseline of the efficiency ratios. Without `--variants` the bench
/// renders the first [`DEFAULT_VARIANTS`]; the others are there to be named.
const DEFAULT_VARIANTS: usize = 4;

/// See [`DEFAULT_VARIANTS`].
fn variants() -> Vec<(&'static str, SamplerKind, u32)> {
    use SamplerKind::{Independent as I, ZSobol as Z};
    vec![
        ("sobol rr5", Z, 5),
        ("indep rr5", I, 5),
        ("sobol rr3", Z, 3),
        ("indep rr3", I, 3),
        ("sobol rr4", Z, 4),
        ("sobol rr6", Z, 6),
        ("sobol rr1", Z, 1),
        ("indep rr1", I, 1),
        ("indep rr4", I, 4),
        ("indep rr6", I, 6),
        ("indep rr8", I, 8),
        ("indep rr64", I, 64),
    ]
}

/// A UV sphere of `segments` × `rings` (2·segments·(rings − 1) triangles) with smooth normals.
fn uv_sphere(segments: u32, rings: u32) -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<u32>) {
    let mut p = Vec::new();
    let mut n = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let v = [
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            ];
            p.push(v);
            n.push(v);
        }
    }
    let row = segments + 1;
    let mut idx = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let (a, b) = (r * row + s, r * row + s + 1);
            let (c, d) = ((r + 1) * row + s, (r + 1) * row + s + 1);
            if r != 0 {
                idx.extend_from_slice(&[a, c, b]);
            }
            if r != rings - 1 {
                idx.extend_from_slice(&[b, c, d]);
            }
        }
    }
    (p, n, idx)
}

/// Writes the sphere scene (once) and returns its path.
fn spheres_gltf() -> PathBuf {
    let dir = cache_dir();
    let path = dir.join("spheres.gltf");
    if path.exists() {
        return path;
    }
    std::fs::create_dir_all(&dir).expect("create the bench cache directory");
    let (p, n, idx) = uv_sphere(34, 16);
    assert_eq!(idx.len() / 3, 1020);
    let ground_p: [[f32; 3]; 4] = [
        [-60.0, 0.0, -60.0],
        [60.0, 0.0, -60.0],
        [60.0, 0.0, 60.0],
        [-60.0, 0.0, 60.0],
    ];
    let ground_i: [u32; 6] = [0, 2, 1, 0, 3, 2];
    let mut bin = Vec::new();
    let mut push = |v: &[u8]| {
        let off = bin.len();
        bin.extend_from_slice(v);
        (off, v.len())
    };
    let f32s = |v: &[[f32; 3]]| {
        v.iter()
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect::<Vec<u8>>()
    };
    let u32s = |v: &[u32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let views = [
        push(&f32s(&p)),
        push(&f32s(&n)),
        push(&u32s(&idx)),
        push(&f32s(&ground_p)),
        push(&u32s(&ground_i)),
    ];
    let view_json: Vec<String> = views
        .iter()
        .map(|(o, l)| format!(r#"{{"buffer":0,"byteOffset":{o},"byteLength":{l}}}"#))
        .collect();
    // A 40 × 25 grid of spheres of varied radius and colour (a fixed LCG, so the file is the same
    // on every machine).
    let mut state = 12345u32;
    let mut rnd = || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / 16_777_216.0
    };
    let mut nodes = vec![
        r#"{"mesh":0}"#.to_string(),
        r#"{"camera":0,"translation":[0,14,34],"rotation":[-0.2164396,0,0,0.976296]}"#.to_string(),
        r#"{"translation":[5,30,10],"extensions":{"KHR_lights_punctual":{"light":0}}}"#.to_string(),
    ];
    for i in 0..1000 {
        let (gx, gz) = ((i % 40) as f32, (i / 40) as f32);
        let r = 0.35 + 0.3 * rnd();
        let x = (gx - 19.5) * 1.5 + 0.3 * (rnd() - 0.5);
        let z = (gz - 12.0) * 1.5 + 0.3 * (rnd() - 0.5);
        let y = r + if rnd() < 0.2 { 1.0 + rnd() } else { 0.0 };
        let mesh = 1 + (i % 3);
        nodes.push(format!(
            r#"{{"mesh":{mesh},"translation":[{x},{y},{z}],"scale":[{r},{r},{r}]}}"#
        ));
    }
    let scene_nodes: Vec<String> = (0..nodes.len()).map(|i| i.to_string()).collect();
    let material = |name: &str, c: [f32; 3]| {
        format!(
            r#"{{"name":"{name}","pbrMetallicRoughness":{{"baseColorFactor":[{},{},{},1],"metallicFactor":0,"roughnessFactor":1}},"extensions":{{"KHR_materials_specular":{{"specularFactor":0}}}}}}"#,
            c[0], c[1], c[2]
        )
    };
    let sphere_mesh = |m: u32| {
        format!(
            r#"{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}},"indices":2,"material":{m}}}]}}"#
        )
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0","generator":"btf-trace benches/render.rs"}},
"extensionsUsed":["KHR_lights_punctual","KHR_materials_specular"],
"extensions":{{"KHR_lights_punctual":{{"lights":[{{"type":"point","color":[1,1,1],"intensity":900}}]}}}},
"buffers":[{{"uri":"spheres.bin","byteLength":{}}}],
"bufferViews":[{}],
"accessors":[
{{"bufferView":0,"componentType":5126,"count":{np},"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]}},
{{"bufferView":1,"componentType":5126,"count":{np},"type":"VEC3"}},
{{"bufferView":2,"componentType":5125,"count":{ni},"type":"SCALAR"}},
{{"bufferView":3,"componentType":5126,"count":4,"type":"VEC3","min":[-60,0,-60],"max":[60,0,60]}},
{{"bufferView":4,"componentType":5125,"count":6,"type":"SCALAR"}}],
"materials":[{},{},{},{}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":3}},"indices":4,"material":0}}]}},{},{},{}],
"cameras":[{{"type":"perspective","perspective":{{"yfov":0.75,"aspectRatio":1.7777778,"znear":0.1}}}}],
"nodes":[{}],
"scenes":[{{"nodes":[{}]}}],"scene":0}}"#,
        bin.len(),
        view_json.join(","),
        material("ground", [0.7, 0.7, 0.7]),
        material("red", [0.7, 0.2, 0.15]),
        material("green", [0.2, 0.6, 0.25]),
        material("blue", [0.2, 0.3, 0.7]),
        sphere_mesh(1),
        sphere_mesh(2),
        sphere_mesh(3),
        nodes.join(",\n"),
        scene_nodes.join(","),
        np = p.len(),
        ni = idx.len(),
    );
    std::fs::write(dir.join("spheres.bin"), &bin).expect("write spheres.bin");
    std::fs::write(&path, json).expect("write spheres.gltf");
    path
}

struct Case {
    name: &'static str,
    scene: Scene,
    settings: RenderSettings,
}

/// CPU time of the whole process (all threads) so far: on a machine other jobs load, the render's
/// CPU time moves far less than its wall time (it still includes cache and core sharing).
fn process_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec and the clock id is a constant libc knows.
    let r = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if r != 0 {
        return Duration::ZERO;
    }
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

fn rel_mse(img: &[Vec3], reference: &[Vec3]) -> f64 {
    let mut s = 0.0f64;
    for (a, r) in img.iter().zip(reference) {
        for c in 0..3 {
            let (a, r) = (a[c] as f64, r[c] as f64);
            s += (a - r) * (a - r) / (r * r + 1e-2);
        }
    }
    s / (3 * img.len()) as f64
}

/// The cached reference of a case, rendered when missing (or with `--refresh`).
fn reference(case: &Case, refresh: bool) -> Vec<Vec3> {
    let s = &case.settings;
    let ref_spp = s.spp * 64;
    let file = cache_dir().join(format!(
        "{}-{}x{}-d{}-{}spp.exr",
        case.name, s.width, s.height, s.max_depth, ref_spp
    ));
    if !refresh
        && let Ok((w, h, px)) = tracer::image_io::read_exr_rgb(&file)
        && (w as u32, h as u32) == (s.width, s.height)
    {
        return px;
    }
    eprintln!(
        "{}: rendering the reference ({} spp, independent sampler) into {}",
        case.name,
        ref_spp,
        file.display()
    );
    let rs = RenderSettings {
        spp: ref_spp,
        seed: 0xfeed,
        sampler: SamplerKind::Independent,
        ..s.clone()
    };
    let out = tracer::render(&case.scene, &rs, &|_, _| {}).expect("reference render");
    std::fs::create_dir_all(cache_dir()).expect("cache dir");
    tracer::image_io::write_image(&out.film, &file).expect("write the reference");
    out.film.pixels
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick" || a == "--test");
    let full = args.iter().any(|a| a == "--full");
    let refresh = args.iter().any(|a| a == "--refresh");
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let reps: usize = value("--reps").and_then(|s| s.parse().ok()).unwrap_or(1);
    // relMSE of one render at the bench's few samples is itself noisy (±10 % between seeds on the
    // Cornell box): `--seeds N` averages it over N seeds (times are the fastest of all renders).
    let seeds: u64 = value("--seeds")
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
        .max(1);
    let only = value("--only");
    // Variant names with '-' for ' ', comma-separated (e.g. `--variants sobol-rr3,indep-rr3`).
    let chosen: Option<Vec<String>> =
        value("--variants").map(|v| v.split(',').map(|n| n.replace('-', " ")).collect());

    let mut cases = Vec::new();
    let want = |n: &str| only.as_deref().is_none_or(|o| o == n);
    if want("cornell") {
        let scene = tracer::loader::load_gltf(&root().join("assets/cornell/cornell.gltf"))
            .expect("load the Cornell box");
        let (res, spp) = match (quick, full) {
            (true, _) => (32, 2),
            (_, true) => (512, 64),
            _ => (128, 16),
        };
        cases.push(Case {
            name: "cornell",
            scene,
            settings: RenderSettings {
                width: res,
                height: res,
                spp,
                max_depth: 64,
                seed: 1,
                ..RenderSettings::default()
            },
        });
    }
    if want("spheres") {
        let path = spheres_gltf();
        let t = std::time::Instant::now();
        let scene = tracer::loader::load_gltf(&path).expect("load the sphere scene");
        eprintln!(
            "spheres: {} triangles, loaded in {:.2} s",
            scene.triangles.len(),
            t.elapsed().as_secs_f64()
        );
        let ((w, h), spp) = match (quick, full) {
            (true, _) => ((64, 36), 2),
            (_, true) => ((640, 360), 16),
            _ => ((160, 90), 16),
        };
        cases.push(Case {
            name: "spheres",
            scene,
            settings: RenderSettings {
                width: w,
                height: h,
                spp,
                max_depth: 8,
                seed: 1,
                ..RenderSettings::default()
            },
        });
    }

    println!(
        "{:<8} {:<12} {:>4} {:>9} {:>9} {:>10} {:>10} {:>10} {:>8} {:>10} {:>8} {:>8}",
        "scene",
        "variant",
        "spp",
        "time s",
        "cpu s",
        "Msamples/s",
        "Mrays/s",
        "relMSE",
        "± sem",
        "1/(t·err)",
        "eff ×",
        "cpu ×"
    );
    for case in &cases {
        let reference = (!quick).then(|| reference(case, refresh));
        // Built once per scene, so neither time includes the BVH build.
        let accel = tracer::accel::Accel::from_scene(&case.scene);
        let mut base_eff = None;
        let mut base_cpu_eff = None;
        for (i, (vname, kind, rr_depth)) in variants().into_iter().enumerate() {
            let wanted = match &chosen {
                Some(c) => c.iter().any(|n| n == vname),
                None => i < DEFAULT_VARIANTS,
            };
            if !wanted {
                continue;
            }
            let mut best: Option<(Duration, tracer::Rendered)> = None;
            let mut best_cpu: Option<Duration> = None;
            let mut errs = Vec::new();
            for seed in 0..seeds {
                let rs = RenderSettings {
                    sampler: kind,
                    rr_depth,
                    seed: case.settings.seed + seed,
                    ..case.settings.clone()
                };
                let mut err = None;
                for _ in 0..reps.max(1) {
                    let c0 = process_cpu_time();
                    let out = tracer::render_with_accel(&case.scene, &accel, &rs, &|_, _| {})
                        .expect("render");
                    let cpu = process_cpu_time() - c0;
                    best_cpu = Some(best_cpu.map_or(cpu, |b| b.min(cpu)));
                    err.get_or_insert_with(|| {
                        reference
                            .as_ref()
                            .map(|r| rel_mse(&out.film.pixels, r))
                            .unwrap_or(f64::NAN)
                    });
                    let t = out.stats.render_time;
                    if best.as_ref().is_none_or(|(b, _)| t < *b) {
                        best = Some((t, out));
                    }
                }
                errs.push(err.expect("one repetition"));
            }
            let err = errs.iter().sum::<f64>() / seeds as f64;
            // Standard error of that mean over the seeds (0 with one seed).
            let sem = if seeds > 1 {
                let var =
                    errs.iter().map(|e| (e - err) * (e - err)).sum::<f64>() / (seeds - 1) as f64;
                (var / seeds as f64).sqrt()
            } else {
                0.0
            };
            let (t, out) = best.expect("one repetition");
            let secs = t.as_secs_f64();
            let cpu = best_cpu.expect("one repetition").as_secs_f64();
            let eff = 1.0 / (secs * err);
            let ratio = match base_eff {
                None => {
                    base_eff = Some(eff);
                    1.0
                }
                Some(b) => eff / b,
            };
            let cpu_eff = 1.0 / (cpu * err);
            let cpu_ratio = cpu_eff / *base_cpu_eff.get_or_insert(cpu_eff);
            println!(
                "{:<8} {:<12} {:>4} {:>9.3} {:>9.3} {:>10.3} {:>10.3} {:>10.5} {:>8.5} {:>10.1} {:>8.3} {:>8.3}",
                case.name,
                vname,
                case.settings.spp,
                secs,
                cpu,
                out.stats.samples as f64 / secs / 1e6,
                out.stats.rays() as f64 / secs / 1e6,
                err,
                sem,
                eff,
                ratio,
                cpu_ratio
            );
        }
    }
}
