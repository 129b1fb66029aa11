//! Image parts: a rectangle of a render ([`Crop`], `--crop`/`--tile`), and the record every EXR
//! render carries of what it is ([`PartInfo`]: scene hash, settings, frame, full size, crop).
//!
//! A render farm cuts a frame into parts rendered on different machines; `btf-trace merge` puts
//! them back together. Every pixel of a part gets the samples it gets in a full render (samples
//! are seeded by the full-image pixel index), so the merged file is the very file one machine
//! writes, and the record lets the merge refuse parts of another scene, frame or setting.

use sha2::{Digest, Sha256};
use std::fmt;
use std::path::Path;

/// A rectangle of pixels `[x0, x1) × [y0, y1)` in full-image coordinates (row 0 at the top).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Crop {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

impl Crop {
    /// The whole `width × height` image.
    pub fn full(width: u32, height: u32) -> Crop {
        Crop {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.x1.saturating_sub(self.x0)
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.y1.saturating_sub(self.y0)
    }

    /// Number of pixels.
    pub fn area(&self) -> u64 {
        self.width() as u64 * self.height() as u64
    }

    /// Parses `X0,Y0,X1,Y1` (pixels; X1 and Y1 exclusive).
    pub fn parse(s: &str) -> Result<Crop, String> {
        let v: Option<Vec<u32>> = s.split(',').map(|p| p.trim().parse().ok()).collect();
        match v.as_deref() {
            Some(&[x0, y0, x1, y1]) if x1 > x0 && y1 > y0 => Ok(Crop { x0, y0, x1, y1 }),
            Some(&[_, _, _, _]) => Err(format!(
                "--crop {s}: the rectangle is empty; X1 must exceed X0 and Y1 exceed Y0 (X1, Y1 exclusive), e.g. 0,0,320,240"
            )),
            _ => Err(format!(
                "--crop {s}: write four pixel coordinates X0,Y0,X1,Y1 (X1, Y1 exclusive), e.g. 0,0,320,240"
            )),
        }
    }

    /// Checks that the rectangle lies inside a `width × height` image.
    pub fn check_inside(&self, width: u32, height: u32) -> Result<(), String> {
        if self.x1 > width || self.y1 > height || self.width() == 0 || self.height() == 0 {
            return Err(format!(
                "--crop {self}: not inside the {width}x{height} image; X1 may be at most {width} and Y1 at most {height}"
            ));
        }
        Ok(())
    }

    /// Tile `i` of `n` (1-based) of a `width × height` image: horizontal bands whose rows split
    /// the height as evenly as integers allow (`⌊(i−1)·H/n⌋ .. ⌊i·H/n⌋`), so the `n` tiles cover
    /// the image exactly once.
    pub fn tile(i: u32, n: u32, width: u32, height: u32) -> Result<Crop, String> {
        if n == 0 || i == 0 || i > n {
            return Err(format!(
                "--tile {i}/{n}: write I/N with 1 <= I <= N, e.g. --tile 1/4"
            ));
        }
        if n > height {
            return Err(format!(
                "--tile {i}/{n}: a {width}x{height} image has only {height} rows; use at most {height} tiles"
            ));
        }
        let row = |k: u32| (k as u64 * height as u64 / n as u64) as u32;
        Ok(Crop {
            x0: 0,
            y0: row(i - 1),
            x1: width,
            y1: row(i),
        })
    }
}

impl fmt::Display for Crop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{},{},{}", self.x0, self.y0, self.x1, self.y1)
    }
}

/// Parses `--tile I/N` into (I, N).
pub fn parse_tile(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("--tile {s}: write I/N with 1 <= I <= N, e.g. --tile 1/4");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let i: u32 = i.trim().parse().map_err(|_| bad())?;
    let n: u32 = n.trim().parse().map_err(|_| bad())?;
    if i == 0 || n == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// What an EXR render is, stored in its header (attribute [`PartInfo::ATTRIBUTE`]) so that parts
/// can be checked against each other and merged, and a farm task can tell a finished part.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartInfo {
    /// SHA-256 (hex) of the scene file and the files it references (see [`scene_hash`]).
    pub scene_hash: String,
    /// The settings that decide the pixels, one canonical line (the CLI writes it).
    pub settings: String,
    /// The animation frame, when the render is one.
    pub frame: Option<i64>,
    /// Full image size (width, height).
    pub full: (u32, u32),
    /// The rectangle this file holds.
    pub crop: Crop,
    /// False when the render was interrupted: the pixels have fewer samples than asked.
    pub complete: bool,
}

/// Why a [`PartInfo`] record could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PartInfoError(pub String);

impl fmt::Display for PartInfoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PartInfoError {}

impl PartInfo {
    /// Name of the EXR header attribute (one text attribute: the exr crate keeps custom
    /// attributes in a hash map, so several would be written in a different order each run).
    pub const ATTRIBUTE: &'static str = "btfTrace";

    /// Format tag, first line of the record.
    const VERSION: &'static str = "btf-trace part 1";

    /// The record as text: a version line, then `key=value` lines in a fixed order.
    pub fn to_text(&self) -> String {
        let frame = self.frame.map_or("-".to_string(), |f| f.to_string());
        format!(
            "{}\nscene={}\nsettings={}\nframe={frame}\nfull={}x{}\ncrop={}\ncomplete={}\n",
            Self::VERSION,
            self.scene_hash,
            escape(&self.settings),
            self.full.0,
            self.full.1,
            self.crop,
            if self.complete { "yes" } else { "no" },
        )
    }

    /// Reads a record written by [`PartInfo::to_text`].
    pub fn from_text(text: &str) -> Result<PartInfo, PartInfoError> {
        let err = |m: String| PartInfoError(m);
        let mut lines = text.lines();
        if lines.next() != Some(Self::VERSION) {
            return Err(err(format!(
                "the {} record is not a '{}' record; render the part with this btf-trace",
                Self::ATTRIBUTE,
                Self::VERSION
            )));
        }
        let mut get = |key: &str| -> Result<String, PartInfoError> {
            let line = lines.next().unwrap_or("");
            line.strip_prefix(key)
                .and_then(|l| l.strip_prefix('='))
                .map(str::to_string)
                .ok_or_else(|| PartInfoError(format!("the part record has no '{key}=' line")))
        };
        let scene_hash = get("scene")?;
        let settings = unescape(&get("settings")?);
        let frame = match get("frame")?.as_str() {
            "-" => None,
            f => Some(
                f.parse()
                    .map_err(|_| err(format!("the part record's frame '{f}' is not a number")))?,
            ),
        };
        let full_s = get("full")?;
        let full = full_s
            .split_once('x')
            .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
            .ok_or_else(|| err(format!("the part record's full size '{full_s}' is not WxH")))?;
        let crop_s = get("crop")?;
        let crop = Crop::parse(&crop_s).map_err(|_| {
            err(format!(
                "the part record's crop '{crop_s}' is not X0,Y0,X1,Y1"
            ))
        })?;
        let complete = match get("complete")?.as_str() {
            "yes" => true,
            "no" => false,
            c => {
                return Err(err(format!(
                    "the part record's complete '{c}' is not yes/no"
                )));
            }
        };
        Ok(PartInfo {
            scene_hash,
            settings,
            frame,
            full,
            crop,
            complete,
        })
    }

    /// The first field in which `other` is a different render (scene, settings, frame or
    /// size), or `None` when both are parts of one image.
    pub fn differs_from(&self, other: &PartInfo) -> Option<String> {
        if self.scene_hash != other.scene_hash {
            return Some(format!(
                "another scene (hash {} vs {})",
                short(&other.scene_hash),
                short(&self.scene_hash)
            ));
        }
        if self.full != other.full {
            return Some(format!(
                "another image size ({}x{} vs {}x{})",
                other.full.0, other.full.1, self.full.0, self.full.1
            ));
        }
        if self.frame != other.frame {
            let f = |f: Option<i64>| f.map_or("none".to_string(), |f| f.to_string());
            return Some(format!(
                "another frame ({} vs {})",
                f(other.frame),
                f(self.frame)
            ));
        }
        if self.settings != other.settings {
            // Name the first option that differs rather than print two long lines.
            let (mut a, mut b) = (self.settings.split(' '), other.settings.split(' '));
            let (mine, theirs) = loop {
                match (a.next(), b.next()) {
                    (Some(x), Some(y)) if x == y => continue,
                    (x, y) => break (x.unwrap_or("-"), y.unwrap_or("-")),
                }
            };
            return Some(format!("other settings ({theirs} vs {mine})"));
        }
        None
    }
}

fn short(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// Settings are one line: a backslash escapes itself and line breaks.
fn escape(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('\n', "\\n")
        .replace('\r', "\\r")
}

fn unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut it = s.chars();
    while let Some(c) = it.next() {
        if c == '\\' {
            match it.next() {
                Some('n') => out.push('\n'),
                Some('r') => out.push('\r'),
                Some(o) => out.push(o),
                None => out.push('\\'),
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// SHA-256 (hex) of a glTF scene: the file's bytes, then the name and bytes of every external
/// buffer and image it references, in file order (a missing one hashes its name only; the
/// loader reports it). Extra `(label, path)` files — an environment map — are hashed after.
/// BTF datasets are named in the settings, not hashed: they are gigabytes.
pub fn scene_hash(scene: &Path, extra: &[&Path]) -> std::io::Result<String> {
    // Bounded the way the loader reads: regular files only, each within its limit; a buffer
    // hashes the `byteLength` bytes the loader reads, not a longer (perhaps sparse) file.
    let read = |path: &Path, what: &str, limit: u64| {
        fileio::read_limited(path, what, limit).map_err(std::io::Error::other)
    };
    let bytes = read(scene, "scene", crate::loader::import::MAX_SCENE_BYTES)?;
    let mut h = Sha256::new();
    h.update(b"scene\0");
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(&bytes);
    if let Ok(doc) = gltf::Gltf::from_slice_without_validation(&bytes) {
        let dir = scene.parent().unwrap_or(Path::new(""));
        let uris = doc
            .buffers()
            .filter_map(|b| match b.source() {
                gltf::buffer::Source::Uri(u) => Some((u.to_string(), Some(b.length() as u64))),
                gltf::buffer::Source::Bin => None,
            })
            .chain(doc.images().filter_map(|i| match i.source() {
                gltf::image::Source::Uri { uri, .. } => Some((uri.to_string(), None)),
                gltf::image::Source::View { .. } => None,
            }));
        for (uri, length) in uris {
            // Data URIs are part of the file's bytes already.
            if uri.starts_with("data:") {
                continue;
            }
            h.update(b"uri\0");
            h.update(uri.as_bytes());
            let decoded = urlencoding::decode(&uri)
                .map(|c| c.into_owned())
                .unwrap_or(uri);
            let file = dir.join(&decoded);
            let data = match length {
                Some(n) => {
                    fileio::read_prefix(&file, "buffer", n, crate::loader::import::MAX_BUFFER_BYTES)
                }
                None => fileio::read_limited(
                    &file,
                    "texture",
                    crate::loader::import::MAX_TEXTURE_FILE_BYTES,
                ),
            };
            if let Ok(data) = data {
                h.update((data.len() as u64).to_le_bytes());
                h.update(&data);
            }
        }
    }
    for path in extra {
        let data = read(path, "input", crate::image_io::MAX_EXR_FILE_BYTES)?;
        h.update(b"extra\0");
        h.update((data.len() as u64).to_le_bytes());
        h.update(&data);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn crops_parse_and_check() {
        assert_eq!(
            Crop::parse("1, 2,30,40").unwrap(),
            Crop {
                x0: 1,
                y0: 2,
                x1: 30,
                y1: 40
            }
        );
        assert!(Crop::parse("5,0,5,4").unwrap_err().contains("empty"));
        assert!(Crop::parse("1,2,3").is_err());
        assert!(Crop::parse("a,b,c,d").is_err());
        assert!(Crop::parse("-1,0,3,3").is_err());
        assert!(
            Crop::parse("0,0,10,10")
                .unwrap()
                .check_inside(10, 10)
                .is_ok()
        );
        assert!(
            Crop::parse("0,0,11,10")
                .unwrap()
                .check_inside(10, 10)
                .unwrap_err()
                .contains("10x10")
        );
        assert_eq!(parse_tile("3/7").unwrap(), (3, 7));
        assert!(parse_tile("0/7").is_err());
        assert!(parse_tile("8/7").is_err());
        assert!(parse_tile("7").is_err());
        assert!(Crop::tile(1, 5, 10, 4).unwrap_err().contains("4 rows"));
    }

    proptest! {
        /// The n tiles of any image cover every pixel exactly once.
        #[test]
        fn tiles_partition_the_image(w in 1u32..50, h in 1u32..200, n in 1u32..20) {
            prop_assume!(n <= h);
            let mut covered = vec![0u32; (w * h) as usize];
            for i in 1..=n {
                let c = Crop::tile(i, n, w, h).unwrap();
                prop_assert!(c.check_inside(w, h).is_ok());
                for y in c.y0..c.y1 {
                    for x in c.x0..c.x1 {
                        covered[(y * w + x) as usize] += 1;
                    }
                }
            }
            prop_assert!(covered.iter().all(|&c| c == 1));
        }

        /// Records survive the trip through text, whatever the settings line holds.
        #[test]
        fn records_round_trip(settings in ".*", frame in proptest::option::of(any::<i64>()),
                              w in 1u32..100_000, h in 1u32..100_000, complete: bool) {
            let info = PartInfo {
                scene_hash: "ab".repeat(32),
                settings,
                frame,
                full: (w, h),
                crop: Crop::full(w, h),
                complete,
            };
            prop_assert_eq!(PartInfo::from_text(&info.to_text()).unwrap(), info);
        }
    }

    #[test]
    fn differences_are_named() {
        let a = PartInfo {
            scene_hash: "0".repeat(64),
            settings: "spp=4".into(),
            frame: Some(3),
            full: (10, 10),
            crop: Crop::full(10, 10),
            complete: true,
        };
        assert_eq!(a.differs_from(&a.clone()), None);
        let crop_only = PartInfo {
            crop: Crop::tile(1, 2, 10, 10).unwrap(),
            ..a.clone()
        };
        assert_eq!(a.differs_from(&crop_only), None);
        let f = PartInfo {
            frame: Some(4),
            ..a.clone()
        };
        assert!(a.differs_from(&f).unwrap().contains("frame"));
        let s = PartInfo {
            settings: "spp=8".into(),
            ..a.clone()
        };
        assert!(a.differs_from(&s).unwrap().contains("settings"));
        let h = PartInfo {
            scene_hash: "1".repeat(64),
            ..a.clone()
        };
        assert!(a.differs_from(&h).unwrap().contains("scene"));
        assert!(PartInfo::from_text("hello").is_err());
    }

    #[test]
    fn scene_hash_follows_referenced_files() {
        let dir = tempfile::tempdir().unwrap();
        let gltf = dir.path().join("s.gltf");
        std::fs::write(
            &gltf,
            r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"b%201.bin","byteLength":4}]}"#,
        )
        .unwrap();
        let bin = dir.path().join("b 1.bin");
        std::fs::write(&bin, [1u8, 2, 3, 4]).unwrap();
        let a = scene_hash(&gltf, &[]).unwrap();
        assert_eq!(a.len(), 64);
        assert_eq!(a, scene_hash(&gltf, &[]).unwrap());
        std::fs::write(&bin, [1u8, 2, 3, 5]).unwrap();
        let b = scene_hash(&gltf, &[]).unwrap();
        assert_ne!(a, b, "a changed buffer changes the hash");
        let c = scene_hash(&gltf, &[&bin]).unwrap();
        assert_ne!(b, c, "an extra file changes the hash");
        assert!(scene_hash(&dir.path().join("none.gltf"), &[]).is_err());
    }
}
