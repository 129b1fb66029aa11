//! The UBO2003 folder layout (DESIGN.md §4): slice images anywhere under a folder, named like
//! `00162 tl015 pl060 tv000 pv000.jpg` or `tl015_pl060_tv000_pv000.png`, or listed by a `btf.json`.

use crate::BtfError;
use crate::convention::AzimuthConvention;
use crate::dataset::SliceSource;
use crate::directions::DirectionSet;
use crate::image_io::{self, FileKind};
use crate::manifest::{MANIFEST_NAME, Manifest};
use crate::slice::{Encoding, SampleKind, Slice};
use glam::Vec3;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A dataset stored as one image per (light, view) pair.
#[derive(Debug, Clone)]
pub struct Ubo2003Folder {
    root: PathBuf,
    lights: DirectionSet,
    views: DirectionSet,
    /// Index light · views + view.
    files: Vec<PathBuf>,
    width: u32,
    height: u32,
    kind: SampleKind,
    encoding: Encoding,
    convention: AzimuthConvention,
    disk_bytes: u64,
    from_manifest: bool,
    mean_color: Option<Vec3>,
    means: Option<Vec<Vec3>>,
}

/// One file with its four angles (degrees, dataset convention).
struct Entry {
    path: PathBuf,
    tl: f32,
    pl: f32,
    tv: f32,
    pv: f32,
    mean: Option<[f32; 3]>,
}

/// Parses `[index] tlT plP tvT pvP` (separated by spaces or underscores) from a file stem.
///
/// Returns `[θ_light, φ_light, θ_view, φ_view]` in degrees (dataset convention, unchecked range),
/// or `None` when one of the four finite angles is missing.
pub fn parse_name(stem: &str) -> Option<[f32; 4]> {
    let mut out = [None; 4];
    for tok in stem.split([' ', '_']).filter(|t| !t.is_empty()) {
        let t = tok.to_ascii_lowercase();
        for (k, key) in ["tl", "pl", "tv", "pv"].iter().enumerate() {
            if let Some(v) = t
                .strip_prefix(key)
                .and_then(|r| r.parse::<f32>().ok())
                .filter(|v| v.is_finite())
            {
                out[k] = Some(v);
            }
        }
    }
    Some([out[0]?, out[1]?, out[2]?, out[3]?])
}

/// The most directory entries one dataset scan visits: the largest measured BTFs have 6561
/// slices; a folder beyond this is not a dataset (a home folder, a disk).
pub const MAX_SCAN_ENTRIES: usize = 1_000_000;

/// How deep below the dataset folder slices are looked for.
pub const MAX_SCAN_DEPTH: usize = 16;

fn walk(
    root: &Path,
    dir: &Path,
    depth: usize,
    seen: &mut usize,
    out: &mut Vec<PathBuf>,
) -> Result<(), BtfError> {
    let rd = std::fs::read_dir(dir).map_err(|e| BtfError::io(dir, &e))?;
    for e in rd {
        let e = e.map_err(|e| BtfError::io(dir, &e))?;
        *seen += 1;
        if *seen > MAX_SCAN_ENTRIES {
            return Err(BtfError::Options(format!(
                "{}: more than {MAX_SCAN_ENTRIES} files and folders below it; this is not a BTF \
                 dataset folder: give the folder that holds the slice images",
                root.display()
            )));
        }
        let p = e.path();
        let ft = e.file_type().map_err(|err| BtfError::io(&p, &err))?;
        if ft.is_dir() {
            if depth >= MAX_SCAN_DEPTH {
                return Err(BtfError::Options(format!(
                    "{}: folders nested more than {MAX_SCAN_DEPTH} deep below it (at {}); this is not \
                     a BTF dataset folder: give the folder that holds the slice images",
                    root.display(),
                    p.display()
                )));
            }
            walk(root, &p, depth + 1, seen, out)?;
        } else if FileKind::from_path(&p).is_some() && !p.to_string_lossy().contains(".tmp.") {
            out.push(p);
        }
    }
    Ok(())
}

/// Angle key with 0.001° resolution; φ is wrapped and ignored at the pole.
fn key(t: f32, p: f32) -> (i64, i64) {
    let p = if t == 0.0 {
        0.0
    } else {
        crate::frame::wrap_deg(p)
    };
    let pk = (p * 1000.0).round() as i64 % 360_000;
    ((t * 1000.0).round() as i64, pk)
}

fn fmt_angle(v: f32) -> String {
    if v.fract() == 0.0 {
        format!("{:03}", v as i64)
    } else {
        format!("{v}")
    }
}

impl Ubo2003Folder {
    /// Opens a folder: `btf.json` when present, otherwise a recursive scan of image names.
    pub fn open(dir: &Path) -> Result<Ubo2003Folder, BtfError> {
        let mpath = dir.join(MANIFEST_NAME);
        // A `btf.json` that is a FIFO or a device is refused by the reader, not taken as absent.
        let (entries, manifest) = if mpath.exists() {
            let m = Manifest::load(&mpath)?;
            let entries = m
                .slices
                .iter()
                .map(|s| Entry {
                    path: dir.join(&s.file),
                    tl: s.theta_light,
                    pl: s.phi_light,
                    tv: s.theta_view,
                    pv: s.phi_view,
                    mean: s.mean,
                })
                .collect::<Vec<_>>();
            (entries, Some(m))
        } else {
            let mut files = Vec::new();
            walk(dir, dir, 0, &mut 0, &mut files)?;
            files.sort();
            let entries = files
                .into_iter()
                .filter_map(|p| {
                    let a = parse_name(p.file_stem()?.to_str()?)?;
                    Some(Entry {
                        path: p,
                        tl: a[0],
                        pl: a[1],
                        tv: a[2],
                        pv: a[3],
                        mean: None,
                    })
                })
                .collect::<Vec<_>>();
            (entries, None)
        };
        if entries.is_empty() {
            return Err(BtfError::NoSlices {
                dir: dir.to_path_buf(),
            });
        }
        for e in &entries {
            for t in [e.tl, e.tv] {
                if !(0.0..=90.0).contains(&t) {
                    return Err(BtfError::Decode {
                        path: e.path.clone(),
                        message: format!("polar angle {t}° is outside [0, 90]; fix the file name"),
                    });
                }
            }
        }
        // Direction sets: the distinct light and view directions, ring by ring (θ, then φ ascending).
        let mut lk: Vec<((i64, i64), (f32, f32))> = Vec::new();
        let mut vk: Vec<((i64, i64), (f32, f32))> = Vec::new();
        for e in &entries {
            let (l, v) = (key(e.tl, e.pl), key(e.tv, e.pv));
            let pl = if e.tl == 0.0 {
                0.0
            } else {
                crate::frame::wrap_deg(e.pl)
            };
            let pv = if e.tv == 0.0 {
                0.0
            } else {
                crate::frame::wrap_deg(e.pv)
            };
            lk.push((l, (e.tl, pl)));
            vk.push((v, (e.tv, pv)));
        }
        for k in [&mut lk, &mut vk] {
            k.sort_by_key(|a| a.0);
            k.dedup_by_key(|a| a.0);
        }
        let li: HashMap<(i64, i64), usize> = lk.iter().enumerate().map(|(i, k)| (k.0, i)).collect();
        let vi: HashMap<(i64, i64), usize> = vk.iter().enumerate().map(|(i, k)| (k.0, i)).collect();
        let (nl, nv) = (lk.len(), vk.len());
        let mut slot: Vec<Option<usize>> = vec![None; nl * nv];
        for (ei, e) in entries.iter().enumerate() {
            let s = li[&key(e.tl, e.pl)] * nv + vi[&key(e.tv, e.pv)];
            if let Some(prev) = slot[s] {
                return Err(BtfError::DuplicateSlice {
                    first: entries[prev].path.clone(),
                    second: e.path.clone(),
                    theta_l: e.tl,
                    phi_l: e.pl,
                    theta_v: e.tv,
                    phi_v: e.pv,
                });
            }
            slot[s] = Some(ei);
        }
        let missing: Vec<String> = slot
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_none())
            .map(|(i, _)| {
                let (l, v) = (lk[i / nv].1, vk[i % nv].1);
                format!(
                    "tl{} pl{} tv{} pv{}",
                    fmt_angle(l.0),
                    fmt_angle(l.1),
                    fmt_angle(v.0),
                    fmt_angle(v.1)
                )
            })
            .collect();
        if !missing.is_empty() {
            return Err(BtfError::MissingSlices {
                dir: dir.to_path_buf(),
                missing,
            });
        }
        let order: Vec<usize> = slot.into_iter().flatten().collect();
        // Probe every header (in parallel): sizes must agree, the widest sample type wins.
        let probes: Vec<Result<(u32, u32, SampleKind, u64), BtfError>> = order
            .par_iter()
            .map(|&ei| {
                let p = &entries[ei].path;
                let len = fileio::regular_len(p, "slice image")?;
                let (w, h, k) = image_io::probe(p)?;
                Ok((w, h, k, len))
            })
            .collect();
        let probes: Vec<(u32, u32, SampleKind, u64)> =
            probes.into_iter().collect::<Result<_, _>>()?;
        let mut counts: HashMap<(u32, u32), usize> = HashMap::new();
        for p in &probes {
            *counts.entry((p.0, p.1)).or_default() += 1;
        }
        let (width, height) = match &manifest {
            Some(m) => (m.width, m.height),
            None => counts
                .iter()
                .max_by_key(|(k, c)| (**c, std::cmp::Reverse(**k)))
                .map(|(k, _)| *k)
                .unwrap_or((0, 0)),
        };
        let wrong: Vec<String> = order
            .iter()
            .zip(&probes)
            .filter(|(_, p)| (p.0, p.1) != (width, height))
            .map(|(&ei, p)| format!("{} ({}×{})", entries[ei].path.display(), p.0, p.1))
            .collect();
        if !wrong.is_empty() {
            return Err(BtfError::SliceSizeMismatch {
                dir: dir.to_path_buf(),
                width,
                height,
                files: wrong,
            });
        }
        let kind = probes.iter().map(|p| p.2).max().unwrap_or(SampleKind::U8);
        let disk_bytes = probes.iter().map(|p| p.3).sum::<u64>()
            + std::fs::metadata(&mpath).map(|m| m.len()).unwrap_or(0) * manifest.is_some() as u64;
        let means: Option<Vec<Vec3>> = order
            .iter()
            .map(|&ei| entries[ei].mean.map(Vec3::from))
            .collect();
        Ok(Ubo2003Folder {
            root: dir.to_path_buf(),
            lights: DirectionSet::from_degrees(lk.iter().map(|k| k.1)),
            views: DirectionSet::from_degrees(vk.iter().map(|k| k.1)),
            files: order.iter().map(|&ei| entries[ei].path.clone()).collect(),
            width,
            height,
            kind,
            encoding: manifest.as_ref().map(|m| m.encoding).unwrap_or_default(),
            convention: manifest
                .as_ref()
                .map(|m| m.azimuth)
                .unwrap_or(AzimuthConvention::BONN),
            disk_bytes,
            from_manifest: manifest.is_some(),
            mean_color: manifest.as_ref().and_then(|m| m.mean_color).map(Vec3::from),
            means,
        })
    }

    /// Overrides the channel encoding of integer images.
    pub fn set_encoding(&mut self, e: Encoding) {
        if e != self.encoding {
            // Recorded means were computed under the old encoding.
            self.mean_color = None;
            self.means = None;
        }
        self.encoding = e;
    }
}

impl SliceSource for Ubo2003Folder {
    fn lights(&self) -> &DirectionSet {
        &self.lights
    }
    fn views(&self) -> &DirectionSet {
        &self.views
    }
    fn width(&self) -> u32 {
        self.width
    }
    fn height(&self) -> u32 {
        self.height
    }
    fn encoding(&self) -> Encoding {
        self.encoding
    }
    fn convention(&self) -> AzimuthConvention {
        self.convention
    }
    fn sample_kind(&self) -> SampleKind {
        self.kind
    }
    fn decode(&self, light: u32, view: u32) -> Result<Slice, BtfError> {
        let (nl, nv) = (self.lights.len() as u32, self.views.len() as u32);
        if light >= nl || view >= nv {
            return Err(BtfError::SliceIndex {
                light,
                view,
                lights: nl,
                views: nv,
            });
        }
        let p = &self.files[(light * nv + view) as usize];
        let s = image_io::decode(p, self.kind, self.encoding)?;
        if (s.width(), s.height()) != (self.width, self.height) {
            return Err(BtfError::SliceMismatch {
                path: p.clone(),
                expected: format!("{}×{}", self.width, self.height),
                got: format!("{}×{}", s.width(), s.height()),
            });
        }
        Ok(s)
    }
    fn format_name(&self) -> String {
        if self.from_manifest {
            "btf.json manifest".into()
        } else {
            "UBO2003 folder".into()
        }
    }
    fn root(&self) -> &Path {
        &self.root
    }
    fn size_on_disk(&self) -> u64 {
        self.disk_bytes
    }
    fn mean_color_hint(&self) -> Option<Vec3> {
        self.mean_color
    }
    fn mean_table_hint(&self) -> Option<Vec<Vec3>> {
        self.means.clone()
    }
    fn slice_path(&self, light: u32, view: u32) -> Option<PathBuf> {
        self.files
            .get((light as usize) * self.views.len() + view as usize)
            .cloned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_with_spaces_underscores_and_index() {
        assert_eq!(
            parse_name("00162 tl015 pl060 tv000 pv000"),
            Some([15.0, 60.0, 0.0, 0.0])
        );
        assert_eq!(
            parse_name("tl015_pl060_tv030_pv090"),
            Some([15.0, 60.0, 30.0, 90.0])
        );
        assert_eq!(
            parse_name("00008_tl000_pl000_tv030_pv030"),
            Some([0.0, 0.0, 30.0, 30.0])
        );
        assert_eq!(parse_name("thumbnail"), None);
        assert_eq!(parse_name("tl015 pl060 tv000"), None);
    }
}
