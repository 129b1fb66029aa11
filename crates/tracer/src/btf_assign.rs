//! Which glTF materials get which BTF dataset: `--btf DIR` (every material), `--btf NAME=DIR`
//! (the material of that name; wins over the former) and glTF `extras` `{"btf": "dir"}`
//! (relative to the scene file; the fallback). A material's BTF parameters come from
//! [`BtfSettings::overrides`] (the command line's flags), else from its `extras` (`btf_tiles`, ...,
//! see [`crate::btf_params`]), else from [`BtfSettings`]' defaults. Each dataset is opened once per
//! distinct interpolation and budget, with its slice cache, however many materials share it.

use crate::btf_material::{BtfFilter, BtfIndirect, BtfMaterial, BtfMode};
use crate::btf_params::BtfParams;
use crate::btf_tiles::{TileOptions, TileOrigin, tile_set};
use crate::error::{Result, TracerError};
use crate::material::Material;
use crate::scene::Scene;
use btf::{Btf, BtfOptions, Interpolation};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One `--btf [MATERIAL=]DIR` argument.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BtfAssignment {
    /// The glTF material name, or `None` for every material.
    pub material: Option<String>,
    /// The dataset folder.
    pub dir: PathBuf,
}

impl std::str::FromStr for BtfAssignment {
    type Err = String;
    /// `NAME=DIR` or `DIR`. A `=` inside a path (after a `/`) is part of the path.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s.is_empty() {
            return Err("--btf needs a dataset folder: --btf DIR or --btf MATERIAL=DIR".into());
        }
        match s.split_once('=') {
            Some((name, dir)) if !name.contains(['/', '\\']) => {
                if name.is_empty() || dir.is_empty() {
                    return Err(format!(
                        "--btf {s}: write MATERIAL=DIR with both parts, e.g. --btf sofa=btf/corduroy"
                    ));
                }
                Ok(BtfAssignment {
                    material: Some(name.to_string()),
                    dir: PathBuf::from(dir),
                })
            }
            _ => Ok(BtfAssignment {
                material: None,
                dir: PathBuf::from(s),
            }),
        }
    }
}

/// How BTF materials are set up (the paper's control panel, §3.4). The fields other than
/// `overrides` are defaults: a material's `extras` parameters win over them.
#[derive(Clone, Debug)]
pub struct BtfSettings {
    /// Slice-cache budget in bytes, shared evenly by the datasets whose materials do not give
    /// their own (`extras.btf_cache`).
    pub cache_budget: u64,
    /// Direction interpolation.
    pub interpolation: Interpolation,
    /// Tile-set options (number of tiles, tile size, seed, cache folder).
    pub tiles: TileOptions,
    /// Size of the enlarged texture spanning UV [0, 1]²; `None` = the sample's size without
    /// synthesis, four times it with synthesis.
    pub size: Option<(u32, u32)>,
    /// Full BTF, preview or smooth texture.
    pub mode: BtfMode,
    /// How each evaluation combines its slices; `None` = exact when the dataset's share of the
    /// budget holds all its slices, stochastic when it does not (one slice read per evaluation
    /// instead of nine keeps the misses, which decode images, nine times rarer).
    pub filter: Option<BtfFilter>,
    /// What vertices reached by a bounce evaluate.
    pub indirect: BtfIndirect,
    /// Parameters given explicitly (on the command line): they win over every material's
    /// `extras`. `overrides.cache` makes all datasets share `cache_budget` evenly, ignoring the
    /// materials' own budgets.
    pub overrides: BtfParams,
}

impl Default for BtfSettings {
    fn default() -> Self {
        BtfSettings {
            cache_budget: 512 << 20,
            interpolation: Interpolation::Delaunay,
            tiles: TileOptions::default(),
            size: None,
            mode: BtfMode::Full,
            filter: None,
            indirect: BtfIndirect::Full,
            overrides: BtfParams::default(),
        }
    }
}

/// A material slot's parameters after precedence (command line, extras, defaults).
#[derive(Clone, Debug, PartialEq)]
struct Resolved {
    dir: PathBuf,
    tiles: TileOptions,
    size: Option<(u32, u32)>,
    interpolation: Interpolation,
    filter: Option<BtfFilter>,
    indirect: BtfIndirect,
    mode: BtfMode,
    /// The dataset's own budget (`extras.btf_cache`), `None` = a share of the global one.
    own_budget: Option<u64>,
}

impl Resolved {
    fn new(dir: PathBuf, extras: &BtfParams, settings: &BtfSettings) -> Resolved {
        let cli = &settings.overrides;
        let p = cli.or(extras);
        Resolved {
            dir,
            tiles: TileOptions {
                tiles: p.tiles.unwrap_or(settings.tiles.tiles),
                tile_size: p.tile_size.unwrap_or(settings.tiles.tile_size),
                ..settings.tiles.clone()
            },
            size: p.size.or(settings.size),
            interpolation: p.interpolation.unwrap_or(settings.interpolation),
            filter: p.filter.unwrap_or(settings.filter),
            indirect: p.indirect.unwrap_or(settings.indirect),
            mode: cli.mode(extras.mode(settings.mode)),
            own_budget: if cli.cache.is_some() {
                None
            } else {
                extras.cache
            },
        }
    }

    fn same_group(&self, other: &Resolved) -> bool {
        same_dir(&self.dir, &other.dir)
            && Resolved {
                dir: PathBuf::new(),
                ..self.clone()
            } == Resolved {
                dir: PathBuf::new(),
                ..other.clone()
            }
    }

    /// Whether two groups can share one opened dataset (and its slice cache).
    fn same_dataset(&self, other: &Resolved) -> bool {
        same_dir(&self.dir, &other.dir)
            && self.interpolation == other.interpolation
            && self.own_budget == other.own_budget
    }
}

/// The budget shared by datasets without their own: `--btf-cache` when given, else the scene's
/// `extras.btf_cache`, else the default.
fn shared_budget(scene: &Scene, settings: &BtfSettings) -> u64 {
    match (settings.overrides.cache, scene.btf_cache) {
        (None, Some(b)) => b,
        _ => settings.cache_budget,
    }
}

/// The total slice-cache budget a render of `scene` may use under `settings`: the shared budget
/// plus the budgets materials give their own datasets (an upper bound, for the memory guard).
pub fn total_budget(scene: &Scene, settings: &BtfSettings) -> u64 {
    if settings.overrides.cache.is_some() {
        return settings.cache_budget;
    }
    shared_budget(scene, settings)
        + scene
            .btf_params
            .iter()
            .filter_map(|(_, p)| p.cache)
            .fold(0u64, u64::saturating_add)
}

/// A dataset placed on the scene's materials.
#[derive(Debug)]
pub struct AssignedBtf {
    /// The material (shared by the slots).
    pub material: Arc<BtfMaterial>,
    /// Names of the glTF materials it was placed on.
    pub slots: Vec<String>,
    /// Where its tile set came from.
    pub tiles: TileOrigin,
}

fn slot_name(scene: &Scene, i: usize) -> String {
    scene.materials[i]
        .name
        .clone()
        .unwrap_or_else(|| format!("#{i}"))
}

/// Replaces the materials named by `assignments` (and by `extras`) with BTF materials. Errors
/// name the culprit: a `NAME=` that matches no material, a BTF material on a mesh without UVs, a
/// dataset that cannot be opened, a budget too small for the datasets.
pub fn assign_btfs(
    scene: &mut Scene,
    assignments: &[BtfAssignment],
    settings: &BtfSettings,
) -> Result<Vec<AssignedBtf>> {
    let names: Vec<String> = (0..scene.materials.len())
        .map(|i| slot_name(scene, i))
        .collect();
    for a in assignments {
        if let Some(n) = &a.material
            && !scene.materials.iter().any(|m| m.name.as_deref() == Some(n))
        {
            let known: Vec<&str> = scene
                .materials
                .iter()
                .filter_map(|m| m.name.as_deref())
                .collect();
            return Err(TracerError::Settings(format!(
                "--btf {n}={}: {} has no material named {n:?}; its materials are: {}",
                a.dir.display(),
                scene.source.display(),
                if known.is_empty() {
                    "(none named)".to_string()
                } else {
                    known.join(", ")
                }
            )));
        }
    }
    let scene_dir = scene
        .source
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let global = assignments.iter().rev().find(|a| a.material.is_none());
    // The dataset of each slot, by precedence.
    let mut chosen: Vec<Option<PathBuf>> = vec![None; scene.materials.len()];
    for (i, slot) in scene.materials.iter().enumerate() {
        let named = slot.name.as_deref().and_then(|n| {
            assignments
                .iter()
                .rev()
                .find(|a| a.material.as_deref() == Some(n))
        });
        chosen[i] = match (named, global) {
            (Some(a), _) | (None, Some(a)) => Some(a.dir.clone()),
            (None, None) => scene
                .btf_hints
                .iter()
                .find(|(m, _)| *m as usize == i)
                .map(|(_, d)| scene_dir.join(d)),
        };
        // A hint of "/" (or one climbing to the root) would scan the whole file system for
        // slice names: a folder with no parent is never a dataset.
        if named.is_none()
            && global.is_none()
            && let Some(d) = &chosen[i]
            && std::fs::canonicalize(d).is_ok_and(|c| c.parent().is_none())
        {
            return Err(TracerError::Scene {
                path: scene.source.clone(),
                message: format!(
                    "material {}: extras.btf names {}, the root of the file system, not a BTF \
                     dataset folder; name the dataset's own folder, relative to the scene (e.g. \"btf/wood\")",
                    names[i],
                    d.display()
                ),
            });
        }
    }
    // The default material (added for primitives without one) keeps glTF PBR under `--btf DIR`:
    // it is not a material the user made.
    if let Some(last) = scene.materials.len().checked_sub(1)
        && scene.materials[last].name.is_none()
        && scene.primitives.iter().all(|p| p.material as usize != last)
    {
        chosen[last] = None;
    }
    for p in &scene.primitives {
        if p.count > 0
            && !p.has_uv0
            && let Some(dir) = &chosen[p.material as usize]
        {
            return Err(TracerError::Scene {
                path: scene.source.clone(),
                message: format!(
                    "mesh {} has no TEXCOORD_0, but its material {} gets the BTF {}: a BTF needs UVs; \
                     UV-unwrap the mesh (Blender: UV → Unwrap) and export with UVs, or do not assign a BTF to it",
                    if p.mesh.is_empty() {
                        "(unnamed)"
                    } else {
                        &p.mesh
                    },
                    names[p.material as usize],
                    dir.display()
                ),
            });
        }
    }
    // Group the slots by dataset and resolved parameters: one material per group.
    let mut groups: Vec<(Resolved, Vec<usize>)> = Vec::new();
    for (i, dir) in chosen.iter().enumerate() {
        let Some(dir) = dir else { continue };
        let extras = scene
            .btf_params
            .iter()
            .find(|(m, _)| *m as usize == i)
            .map(|(_, p)| p.clone())
            .unwrap_or_default();
        let r = Resolved::new(dir.clone(), &extras, settings);
        match groups.iter_mut().find(|(g, _)| g.same_group(&r)) {
            Some((_, slots)) => slots.push(i),
            None => groups.push((r, vec![i])),
        }
    }
    if groups.is_empty() {
        return Ok(Vec::new());
    }
    // Datasets to open: one per folder, interpolation and budget.
    let mut datasets: Vec<Resolved> = Vec::new();
    for (g, _) in &groups {
        if !datasets.iter().any(|d| d.same_dataset(g)) {
            datasets.push(g.clone());
        }
    }
    // Factored files (Bonn .btf) keep their factors resident and need no cache: the shared
    // budget is split among the folders alone.
    let sharing = datasets
        .iter()
        .filter(|d| d.own_budget.is_none() && !d.dir.is_file())
        .count() as u64;
    let shared_budget = shared_budget(scene, settings) / sharing.max(1);
    let mut opened: Vec<(Resolved, u64, Arc<Btf>)> = Vec::with_capacity(datasets.len());
    for d in datasets {
        let budget = d.own_budget.unwrap_or(shared_budget);
        let opts = BtfOptions {
            cache_budget: usize::try_from(budget).unwrap_or(usize::MAX),
            interpolation: d.interpolation,
            ..BtfOptions::default()
        };
        // Materials whose dataset came from the scene file's extras.btf (no --btf for them).
        let hinted: Vec<usize> = (0..chosen.len())
            .filter(|&i| chosen[i].as_ref().is_some_and(|c| same_dir(c, &d.dir)))
            .filter(|&i| {
                let named = scene.materials[i]
                    .name
                    .as_deref()
                    .is_some_and(|n| assignments.iter().any(|a| a.material.as_deref() == Some(n)));
                !named && global.is_none()
            })
            .collect();
        let btf = Btf::open(&d.dir, opts).map_err(|e| match (&e, d.own_budget, sharing) {
            (btf::BtfError::BudgetTooSmall { .. }, None, n) if n > 1 => TracerError::Settings(format!(
                "{e} (--btf-cache is shared evenly by the render's {n} BTF datasets: raise it to at least {n} times that)"
            )),
            (btf::BtfError::BudgetTooSmall { .. }, Some(_), _) => TracerError::Settings(format!(
                "{e} (the budget is the btf_cache of material {} in {}'s extras: raise it, or give --btf-cache)",
                groups
                    .iter()
                    .find(|(g, _)| g.same_dataset(&d))
                    .map(|(_, s)| names[s[0]].as_str())
                    .unwrap_or("?"),
                scene.source.display()
            )),
            // A dataset named by the scene file: say which material of which scene named it.
            _ if !hinted.is_empty() => TracerError::Scene {
                path: scene.source.clone(),
                message: format!(
                    "material {} names the BTF dataset {} in extras.btf: {e}",
                    hinted.iter().map(|&i| names[i].as_str()).collect::<Vec<_>>().join(", "),
                    d.dir.display()
                ),
            },
            _ => TracerError::Btf(e),
        })?;
        opened.push((d, budget, Arc::new(btf)));
    }
    let mut out = Vec::with_capacity(groups.len());
    for (g, slots) in &groups {
        let (_, budget, btf) = opened
            .iter()
            .find(|(d, _, _)| d.same_dataset(g))
            .expect("every group's dataset was opened");
        let (tiles, origin) = tile_set(btf, &g.tiles)?;
        let dataset_bytes = btf.source().slice_bytes() as u64 * btf.source().slice_count() as u64;
        let filter = g
            .filter
            .unwrap_or(if btf.factors().is_some() || *budget >= dataset_bytes {
                BtfFilter::Exact
            } else {
                BtfFilter::Stochastic
            });
        let size = g.size.unwrap_or(if tiles.is_identity() {
            (btf.width(), btf.height())
        } else {
            (btf.width() * 4, btf.height() * 4)
        });
        let slot_names: Vec<String> = slots.iter().map(|&i| names[i].clone()).collect();
        let material = Arc::new(
            BtfMaterial::new(
                slot_names.join(", "),
                g.dir.clone(),
                btf.clone(),
                Arc::new(tiles),
                size,
                g.mode,
            )?
            .with_filter(filter)
            .with_indirect(g.indirect),
        );
        for &i in slots {
            scene.materials[i].material = Material::Btf(material.clone());
        }
        out.push(AssignedBtf {
            material,
            slots: slot_names,
            tiles: origin,
        });
    }
    Ok(out)
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments_parse() {
        let a: BtfAssignment = "sofa=btf/corduroy".parse().unwrap();
        assert_eq!(a.material.as_deref(), Some("sofa"));
        assert_eq!(a.dir, PathBuf::from("btf/corduroy"));
        let b: BtfAssignment = "data/wood".parse().unwrap();
        assert_eq!(b.material, None);
        let c: BtfAssignment = "data/a=b".parse().unwrap();
        assert_eq!(c.material, None);
        assert_eq!(c.dir, PathBuf::from("data/a=b"));
        assert!("=x".parse::<BtfAssignment>().is_err());
        assert!("x=".parse::<BtfAssignment>().is_err());
        assert!("".parse::<BtfAssignment>().is_err());
    }
}
