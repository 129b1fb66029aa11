//! Dataset reading and validation on small datasets from the virtual gonioreflectometer.

mod common;
use btf::{BtfError, DirectionSpec, Encoding, FileKind, ProceduralMaterial, SampleKind, open};
use common::*;

fn files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}

#[test]
fn folder_and_manifest_agree() {
    let d = small_dataset("agree", FileKind::Png, true);
    let a = open(&d.0).unwrap();
    assert_eq!(a.format_name(), "btf.json manifest");
    std::fs::remove_file(d.0.join("btf.json")).unwrap();
    let b = open(&d.0).unwrap();
    assert_eq!(b.format_name(), "UBO2003 folder");
    assert_eq!(a.lights(), b.lights());
    assert_eq!(a.views(), b.views());
    assert_eq!(a.lights().len(), 19);
    assert_eq!(
        (b.width(), b.height(), b.sample_kind()),
        (16, 16, SampleKind::U8)
    );
    assert_eq!(b.encoding(), Encoding::Linear);
    // Ring order: pole first, then θ = 30 with φ ascending.
    assert_eq!(b.lights().angles_deg()[0], (0.0, 0.0));
    assert_eq!(b.lights().angles_deg()[1], (30.0, 0.0));
    assert_eq!(b.lights().angles_deg()[2], (30.0, 60.0));
    let (sa, sb) = (a.decode(5, 7).unwrap(), b.decode(5, 7).unwrap());
    assert_eq!(sa.texel(3, 4), sb.texel(3, 4));
    assert!(a.mean_table_hint().is_some() && b.mean_table_hint().is_none());
    let bonn_name = b.slice_path(2, 0).unwrap();
    let name = bonn_name
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert_eq!(name, format!("{:05} tl030 pl060 tv000 pv000.png", 2 * 19));
}

#[test]
fn flat_layout_with_underscores_and_no_index() {
    let d = small_dataset("flat", FileKind::Png, false);
    let flat = Scratch::new("flat-out");
    for f in files(&d.0) {
        let stem = f.file_stem().unwrap().to_string_lossy();
        let parts: Vec<&str> = stem.split(' ').skip(1).collect();
        std::fs::copy(&f, flat.0.join(format!("{}.PNG", parts.join("_")))).unwrap();
    }
    let s = open(&flat.0).unwrap();
    assert_eq!(s.slice_count(), 19 * 19);
    let orig = open(&d.0).unwrap();
    assert_eq!(
        s.decode(3, 11).unwrap().texel(1, 2),
        orig.decode(3, 11).unwrap().texel(1, 2)
    );
}

#[test]
fn validation_names_every_missing_pair_and_wrong_size() {
    let d = small_dataset("missing", FileKind::Png, false);
    let all = files(&d.0);
    let gone: Vec<_> = all
        .iter()
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.contains("tl030 pl060 tv060 pv030") || n.contains("tl060 pl330 tv000 pv000")
        })
        .collect();
    assert_eq!(gone.len(), 2);
    for g in &gone {
        std::fs::remove_file(g).unwrap();
    }
    match open(&d.0) {
        Err(BtfError::MissingSlices { missing, .. }) => {
            assert_eq!(missing.len(), 2, "{missing:?}");
            assert!(missing.contains(&"tl030 pl060 tv060 pv030".to_string()));
            assert!(missing.contains(&"tl060 pl330 tv000 pv000".to_string()));
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("missing slices accepted"),
    }
    let d = small_dataset("wrongsize", FileKind::Png, false);
    let victim = files(&d.0)
        .into_iter()
        .find(|p| p.to_string_lossy().contains("tl000 pl000 tv030 pv060"))
        .unwrap();
    image::RgbImage::new(8, 16).save(&victim).unwrap();
    let err = open(&d.0).err().expect("wrong size accepted");
    let msg = err.to_string();
    assert!(
        matches!(err, BtfError::SliceSizeMismatch { ref files, .. } if files.len() == 1),
        "{msg}"
    );
    assert!(
        msg.contains("tl000 pl000 tv030 pv060") && msg.contains("8×16") && msg.contains("16×16"),
        "{msg}"
    );
}

#[test]
fn sixteen_bit_png_and_exr_decode() {
    let d = small_dataset("exr", FileKind::Exr, false);
    let s = open(&d.0).unwrap();
    assert_eq!(s.sample_kind(), SampleKind::F32);
    let sl = s.decode(0, 0).unwrap();
    assert!(sl.mean().x > 0.0);
    // Re-store one slice as 16-bit PNG: the dataset is widened to 16 bits.
    let p16 = Scratch::new("png16");
    for (i, (l, v)) in [(0.0f32, 0.0f32), (30.0, 30.0)].iter().enumerate() {
        let img = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(4, 4, |x, y| {
            image::Rgb([(x * 1000 + i as u32) as u16, (y * 2000) as u16, 65535])
        });
        img.save(p16.0.join(format!("tl{l:03}_pl000_tv{v:03}_pv000.png")))
            .unwrap();
        let _ = l;
    }
    let e = open(&p16.0).err().expect("2 lights × 2 views need 4 files");
    assert!(matches!(e, BtfError::MissingSlices { ref missing, .. } if missing.len() == 2));
    for name in ["tl030_pl000_tv000_pv000.png", "tl000_pl000_tv030_pv000.png"] {
        let img = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_pixel(
            4,
            4,
            image::Rgb([65535, 0, 32768]),
        );
        img.save(p16.0.join(name)).unwrap();
    }
    let s = open(&p16.0).unwrap();
    assert_eq!(s.sample_kind(), SampleKind::U16);
    let t = s.decode(0, 0).unwrap().texel(2, 3);
    assert!(
        (t[0] - 2000.0 / 65535.0).abs() < 1e-6
            && (t[1] - 6000.0 / 65535.0).abs() < 1e-6
            && t[2] == 1.0
    );
}

#[test]
fn encodings_and_single_view_dataset() {
    let d = Scratch::new("single");
    let mut o = small_opts(ProceduralMaterial::Corduroy, 8, FileKind::Png);
    o.views = DirectionSpec::Frontal;
    o.write_manifest = false;
    btf::measure(&d.0, &o).unwrap();
    let lin = open(&d.0).unwrap();
    assert_eq!((lin.lights().len(), lin.views().len()), (19, 1));
    let srgb = btf::dataset::open_with(&d.0, Some(Encoding::Srgb)).unwrap();
    let (a, b) = (
        lin.decode(0, 0).unwrap().texel(3, 3),
        srgb.decode(0, 0).unwrap().texel(3, 3),
    );
    assert!((Encoding::Srgb.to_linear(a[0]) - b[0]).abs() < 1e-6);
}

#[test]
fn bad_inputs_give_errors_naming_the_folder() {
    let e = open(std::path::Path::new("/nonexistent/btf"))
        .err()
        .unwrap();
    assert!(e.to_string().contains("/nonexistent/btf"));
    let empty = Scratch::new("empty");
    std::fs::write(empty.0.join("notes.txt"), "x").unwrap();
    let e = open(&empty.0).err().unwrap();
    assert!(matches!(e, BtfError::NoSlices { .. }), "{e}");
    std::fs::write(empty.0.join("btf.json"), "{\"format_version\": 1}").unwrap();
    let e = open(&empty.0).err().unwrap();
    assert!(
        matches!(e, BtfError::Manifest { .. }) && e.to_string().contains("btf.json"),
        "{e}"
    );
    // A corrupt slice decodes to an error naming the file.
    let d = small_dataset("corrupt", FileKind::Jpeg, false);
    let s = open(&d.0).unwrap();
    let p = s.slice_path(1, 1).unwrap();
    drop(s);
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 3]).unwrap();
    if let Ok(s) = open(&d.0) {
        let e = s.decode(1, 1).expect_err("truncated JPEG decoded");
        assert!(e.to_string().contains(&*p.to_string_lossy()), "{e}");
    }
}

#[test]
fn info_describes_directions_sizes_and_encoding() {
    let d = Scratch::new("info");
    let mut o = small_opts(ProceduralMaterial::Corduroy, 8, FileKind::Png);
    o.views = DirectionSpec::Frontal;
    btf::measure(&d.0, &o).unwrap();
    let i = btf::describe(&d.0).unwrap();
    assert_eq!(
        (i.slices, i.width, i.slice_bytes, i.decoded_bytes),
        (19, 8, 8 * 8 * 3, 19 * 8 * 8 * 3)
    );
    let on_disk: u64 = files(&d.0)
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().len())
        .sum();
    assert_eq!(i.size_on_disk, on_disk);
    let text = i.to_string();
    println!("{text}");
    for want in [
        "19 (19 lights × 1 views)",
        "8×8 texels",
        "RGB 8-bit",
        "encoding linear",
        "Bonn",
        "θ    30°:   6 azimuth(s) φ = 0..300 step 60",
        "θ     0°:   1 azimuth(s) φ = 0",
        "decoded   3.6 KiB",
    ] {
        assert!(text.contains(want), "missing `{want}` in\n{text}");
    }
}
