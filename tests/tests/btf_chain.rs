//! The whole BTF chain, end to end through the `btf-trace` binary: glTF plane → texture frame →
//! angles → direction interpolation → slice cache → texel → film → EXR.

use btf::{DirectionSpec, FileKind, GonioOptions, ProceduralMaterial};
use btf_trace_tests::{Plane, Scratch, btf_trace_bin};
use glam::Vec3;
use std::path::Path;
use std::process::Command;

const N: u32 = 16;

/// A 16×16 synthetic fabric measured on rings θ = 0, 30, 60° (60° in 30° azimuth steps), PNG.
fn dataset(dir: &Path) {
    let opts = GonioOptions {
        material: ProceduralMaterial::Fabric,
        size: N,
        lights: DirectionSpec::coarse(),
        views: DirectionSpec::coarse(),
        format: FileKind::Png,
        seed: 3,
        exposure: 2.0,
        write_manifest: true,
    };
    btf::measure(dir, &opts).expect("measure dataset");
}

/// World direction of the light for Bonn angles (θ, φ_d) on the fixture plane with unrotated
/// UVs (t_u = +x, t_v = +z, n = +y): s_u = −sin θ cos φ_d, s_v = sin θ sin φ_d (DESIGN.md §2).
fn bonn_to_world(theta_deg: f32, phi_deg: f32) -> [f32; 3] {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    let (s_u, s_v, s_n) = (-t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
    [s_u, s_n, s_v]
}

fn render(scene: &Path, dataset: &Path, out: &Path) -> Vec<Vec3> {
    let o = Command::new(btf_trace_bin())
        .arg(scene)
        .args(["--btf"])
        .arg(dataset)
        .args([
            "--btf-tiles",
            "0",
            "--btf-size",
            "16x16",
            "--width",
            "16",
            "--height",
            "16",
        ])
        .args([
            "--spp",
            "1",
            "--max-depth",
            "1",
            "--env",
            "0",
            "--no-pixel-jitter",
            "-o",
        ])
        .arg(out)
        .output()
        .expect("run btf-trace");
    assert!(
        o.status.success(),
        "btf-trace failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (w, h, px) = tracer::image_io::read_exr_rgb(out).expect("read render");
    assert_eq!((w, h), (N as usize, N as usize));
    px
}

/// Light and view at a measured pair, no synthesis, texture the size of the sample: every pixel
/// is the measured slice's texel times the light's irradiance. Then the same with the plane's UVs
/// turned by 90°: the light's Bonn azimuth moves by +90° and the texel layout turns with it.
#[test]
fn measured_pair_reproduces_the_slice_and_uv_rotation_rotates_azimuths() {
    let tmp = Scratch::new("chain");
    let data = tmp.join("fabric");
    dataset(&data);
    let source = btf::open(&data).unwrap();
    let view = source.views().index_of(0.0, 0.0).unwrap() as u32;
    let irradiance = 2.5;
    let (theta, phi) = (60.0, 30.0);
    let light_dir = bonn_to_world(theta, phi);

    for rotated in [false, true] {
        let scene_dir = tmp.join(if rotated { "rot" } else { "plain" });
        std::fs::create_dir_all(&scene_dir).unwrap();
        let scene = Plane {
            light_dir,
            irradiance,
            uv_rotated_90: rotated,
            ..Plane::default()
        }
        .write(&scene_dir);
        let px = render(&scene, &data, &scene_dir.join("out.exr"));
        let expected_phi = if rotated { phi + 90.0 } else { phi };
        let light = source.lights().index_of(theta, expected_phi).unwrap() as u32;
        let slice = source.decode(light, view).unwrap();
        let mut worst = 0.0f32;
        for row in 0..N {
            for col in 0..N {
                let (tx, ty) = if rotated {
                    (row, N - 1 - col)
                } else {
                    (col, row)
                };
                let want = Vec3::from(slice.texel(tx, ty)) * irradiance;
                let got = px[(row * N + col) as usize];
                // Relative error, floored at 1 % of full scale: self-shadowed texels are 0.
                let err = (got - want).abs().max_element() / want.max_element().max(1e-2);
                worst = worst.max(err);
            }
        }
        assert!(
            worst < 1e-3,
            "rotated={rotated}: worst relative error {worst} against slice (θ {theta}, φ {expected_phi})"
        );
        // And not by accident: the slice of the unturned azimuth differs from what we rendered.
        if rotated {
            let other = source
                .decode(source.lights().index_of(theta, phi).unwrap() as u32, view)
                .unwrap();
            let diff: f32 = (0..N * N)
                .map(|i| {
                    let (row, col) = (i / N, i % N);
                    (Vec3::from(other.texel(row, N - 1 - col)) * irradiance - px[i as usize])
                        .abs()
                        .max_element()
                })
                .sum();
            assert!(diff > 1e-2, "the rotation changed nothing ({diff})");
        }
    }
}

/// A render whose BTF is larger than its cache budget keeps resident slice bytes within the
/// budget all the way through (and really does evict).
#[test]
fn peak_resident_bytes_stay_within_the_budget_during_a_render() {
    use tracer::btf_assign::{BtfAssignment, BtfSettings, assign_btfs};
    use tracer::btf_tiles::TileOptions;
    let tmp = Scratch::new("budget");
    let data = tmp.join("fabric");
    dataset(&data);
    let scene_path = Plane {
        camera: btf_trace_tests::PlaneCamera::Perspective,
        light_dir: bonn_to_world(40.0, 100.0),
        ..Plane::default()
    }
    .write(tmp.path());
    let mut scene = tracer::loader::load_gltf(&scene_path).unwrap();
    let slice_bytes = (N * N * 3) as u64;
    let budget = 12 * slice_bytes; // the dataset holds 361 slices
    let settings = BtfSettings {
        cache_budget: budget,
        tiles: TileOptions {
            tiles: 0,
            ..TileOptions::default()
        },
        ..BtfSettings::default()
    };
    let assigned = assign_btfs(
        &mut scene,
        &[BtfAssignment {
            material: None,
            dir: data.clone(),
        }],
        &settings,
    )
    .unwrap();
    assert_eq!(assigned.len(), 1);
    let rs = tracer::RenderSettings {
        width: 24,
        height: 24,
        spp: 4,
        max_depth: 3,
        environment: tracer::env::Environment::Constant(Vec3::splat(0.3)),
        ..tracer::RenderSettings::default()
    };
    tracer::render(&scene, &rs, &|_, _| {}).unwrap();
    let st = assigned[0].material.btf.stats();
    assert!(st.evictions > 0, "the budget was never exercised: {st}");
    assert!(
        st.peak_resident_bytes as u64 <= budget,
        "peak {} > budget {budget}",
        st.peak_resident_bytes
    );
    assert!(assigned[0].material.take_error().is_none());
}
