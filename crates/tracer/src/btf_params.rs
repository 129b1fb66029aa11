//! Per-material BTF parameters: the paper's control panel (§3.4) stored on a glTF material's
//! `extras` (DESIGN.md §9), so that a file exported from Blender renders the same way without
//! command-line flags. Every field is optional; flags given on the command line win over them,
//! and they win over the defaults.

use crate::btf_material::{BtfFilter, BtfIndirect, BtfMode};
use btf::Interpolation;

/// The `extras` keys this module reads, besides `btf` (the dataset) itself.
pub const EXTRAS_KEYS: [&str; 9] = [
    "btf_tiles",
    "btf_tile_size",
    "btf_cache",
    "btf_size",
    "btf_interp",
    "btf_filter",
    "btf_indirect",
    "btf_preview",
    "btf_smooth",
];

/// The largest number of distinct source tiles (as `--btf-tiles`).
pub const MAX_TILES: u32 = 6;

/// Optional BTF parameters of one material (from `extras`), or the ones given on the command
/// line (`None` = not given there).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BtfParams {
    /// Distinct toroidal source tiles, 0 = no synthesis (`btf_tiles`, `--btf-tiles`).
    pub tiles: Option<u32>,
    /// Tile side in texels, 0 = detect (`btf_tile_size`, `--btf-tile-size`).
    pub tile_size: Option<u32>,
    /// Slice-cache budget in bytes of this material's dataset (`btf_cache`); on the command line,
    /// `--btf-cache`, the budget shared by all datasets.
    pub cache: Option<u64>,
    /// Size of the enlarged texture spanning UV [0, 1]² (`btf_size`, `--btf-size`).
    pub size: Option<(u32, u32)>,
    /// Direction interpolation (`btf_interp`, `--btf-interp`).
    pub interpolation: Option<Interpolation>,
    /// Slice filter: `Some(None)` is `auto` (`btf_filter`, `--btf-filter`).
    pub filter: Option<Option<BtfFilter>>,
    /// What bounces evaluate (`btf_indirect`, `--btf-indirect`).
    pub indirect: Option<BtfIndirect>,
    /// No slice loading: the mean colour (`btf_preview`, `--preview`).
    pub preview: Option<bool>,
    /// The smooth texture instead of the BTF (`btf_smooth`, `--smooth`).
    pub smooth: Option<bool>,
}

impl BtfParams {
    /// `self`'s values where it has them, `other`'s elsewhere (`self` wins).
    pub fn or(&self, other: &BtfParams) -> BtfParams {
        BtfParams {
            tiles: self.tiles.or(other.tiles),
            tile_size: self.tile_size.or(other.tile_size),
            cache: self.cache.or(other.cache),
            size: self.size.or(other.size),
            interpolation: self.interpolation.or(other.interpolation),
            filter: self.filter.or(other.filter),
            indirect: self.indirect.or(other.indirect),
            preview: self.preview.or(other.preview),
            smooth: self.smooth.or(other.smooth),
        }
    }

    /// The display mode these parameters ask for, `base` when they say nothing. Preview wins
    /// over smooth only within one source; the caller merges sources first.
    pub fn mode(&self, base: BtfMode) -> BtfMode {
        match (self.preview, self.smooth) {
            (Some(true), _) => BtfMode::Preview,
            (_, Some(true)) => BtfMode::Smooth,
            (Some(false), _) | (_, Some(false)) => BtfMode::Full,
            (None, None) => base,
        }
    }

    /// Whether any parameter is set.
    pub fn is_empty(&self) -> bool {
        *self == BtfParams::default()
    }

    /// Reads the `btf_*` keys of a material's `extras` object. Errors name the key and say what
    /// it accepts; a `btf_` key this version does not know is an error too (a typo would
    /// otherwise be ignored silently).
    pub fn from_extras(
        extras: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<BtfParams, String> {
        use serde_json::Value;
        let mut p = BtfParams::default();
        for (key, value) in extras {
            if key == "btf" || !key.starts_with("btf_") {
                continue;
            }
            let bad = |what: &str| format!("extras.{key} is {value}, expected {what}");
            let uint = |what: &str| -> Result<u32, String> {
                value
                    .as_u64()
                    .and_then(|v| u32::try_from(v).ok())
                    .ok_or_else(|| bad(what))
            };
            let boolean = || value.as_bool().ok_or_else(|| bad("true or false"));
            let word = |choices: &[&str]| -> Result<String, String> {
                match value {
                    Value::String(s) if choices.contains(&s.to_ascii_lowercase().as_str()) => {
                        Ok(s.to_ascii_lowercase())
                    }
                    _ => Err(bad(&format!("one of \"{}\"", choices.join("\", \"")))),
                }
            };
            match key.as_str() {
                "btf_tiles" => {
                    let n = uint(&format!("a number of tiles from 0 to {MAX_TILES}"))?;
                    if n > MAX_TILES {
                        return Err(bad(&format!("a number of tiles from 0 to {MAX_TILES}")));
                    }
                    p.tiles = Some(n);
                }
                "btf_tile_size" => {
                    p.tile_size = Some(uint("a tile side in texels (0 = detect)")?);
                }
                "btf_cache" => {
                    let bytes = match value {
                        Value::String(s) => {
                            parse_bytes(s).map_err(|e| format!("extras.{key}: {e}"))?
                        }
                        Value::Number(n) => n
                            .as_u64()
                            .ok_or_else(|| bad("a byte count such as 67108864 or \"64M\""))?,
                        _ => return Err(bad("a byte count such as 67108864 or \"64M\"")),
                    };
                    if bytes == 0 {
                        return Err(bad("a budget above zero, such as \"64M\""));
                    }
                    p.cache = Some(bytes);
                }
                "btf_size" => {
                    let what = "a texture size such as \"1024x1024\", [1024, 1024] or 1024";
                    let size = match value {
                        Value::String(s) => {
                            parse_size(s).map_err(|e| format!("extras.{key}: {e}"))?
                        }
                        Value::Number(_) => {
                            let v = uint(what)?;
                            parse_size(&v.to_string()).map_err(|_| bad(what))?
                        }
                        Value::Array(a) if a.len() == 2 => {
                            let side = |v: &Value| {
                                v.as_u64()
                                    .filter(|&v| (1..=1 << 20).contains(&v))
                                    .map(|v| v as u32)
                                    .ok_or_else(|| bad(what))
                            };
                            (side(&a[0])?, side(&a[1])?)
                        }
                        _ => return Err(bad(what)),
                    };
                    p.size = Some(size);
                }
                "btf_interp" => {
                    p.interpolation = Some(match word(&["delaunay", "nearest3"])?.as_str() {
                        "delaunay" => Interpolation::Delaunay,
                        _ => Interpolation::Nearest3,
                    });
                }
                "btf_filter" => {
                    p.filter = Some(match word(&["auto", "exact", "stochastic"])?.as_str() {
                        "auto" => None,
                        "exact" => Some(BtfFilter::Exact),
                        _ => Some(BtfFilter::Stochastic),
                    });
                }
                "btf_indirect" => {
                    p.indirect = Some(match word(&["full", "mean"])?.as_str() {
                        "full" => BtfIndirect::Full,
                        _ => BtfIndirect::Mean,
                    });
                }
                "btf_preview" => p.preview = Some(boolean()?),
                "btf_smooth" => p.smooth = Some(boolean()?),
                _ => {
                    return Err(format!(
                        "extras.{key} is not a BTF parameter; the known ones are btf, {}",
                        EXTRAS_KEYS.join(", ")
                    ));
                }
            }
        }
        if p.preview == Some(true) && p.smooth == Some(true) {
            return Err(
                "extras.btf_preview and extras.btf_smooth are both true; choose one".to_string(),
            );
        }
        Ok(p)
    }
}

/// Parses a byte count with an optional K/M/G suffix (powers of 1024), e.g. `512M`.
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (num, mult) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let m: u64 = match c.to_ascii_uppercase() {
                'K' => 1 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                'B' => 1,
                _ => {
                    return Err(format!(
                        "{s}: unknown size suffix {c:?}; use K, M or G, e.g. 512M"
                    ));
                }
            };
            (&t[..i], m)
        }
        _ => (t, 1),
    };
    let value: f64 = num.trim().parse().map_err(|_| {
        format!("{s}: not a size; write bytes with an optional K/M/G suffix, e.g. 512M")
    })?;
    if !value.is_finite() || value < 0.0 {
        return Err(format!(
            "{s}: a size must be a non-negative number, e.g. 512M"
        ));
    }
    let bytes = value * mult as f64;
    if bytes > u64::MAX as f64 / 2.0 {
        return Err(format!("{s}: that size is too large"));
    }
    Ok(bytes as u64)
}

/// Parses `WxH` (or a single number for a square) texture size in texels.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let parse = |p: &str| {
        p.trim()
            .parse::<u32>()
            .ok()
            .filter(|&v| (1..=1 << 20).contains(&v))
            .ok_or_else(|| format!("{s}: write the texture size as WxH in texels, e.g. 1024x1024"))
    };
    match s.split_once(['x', 'X', '*']) {
        Some((w, h)) => Ok((parse(w)?, parse(h)?)),
        None => {
            let v = parse(s)?;
            Ok((v, v))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn parse(json: &str) -> Result<BtfParams, String> {
        let v: serde_json::Value = serde_json::from_str(json).unwrap();
        BtfParams::from_extras(v.as_object().unwrap())
    }

    #[test]
    fn every_key_parses() {
        let p = parse(
            r#"{"btf": "x", "other": 1, "btf_tiles": 0, "btf_tile_size": 32, "btf_cache": "64M",
                "btf_size": "512x256", "btf_interp": "Nearest3", "btf_filter": "stochastic",
                "btf_indirect": "mean", "btf_preview": true, "btf_smooth": false}"#,
        )
        .unwrap();
        assert_eq!(
            p,
            BtfParams {
                tiles: Some(0),
                tile_size: Some(32),
                cache: Some(64 << 20),
                size: Some((512, 256)),
                interpolation: Some(Interpolation::Nearest3),
                filter: Some(Some(BtfFilter::Stochastic)),
                indirect: Some(BtfIndirect::Mean),
                preview: Some(true),
                smooth: Some(false),
            }
        );
        assert_eq!(p.mode(BtfMode::Full), BtfMode::Preview);
        let q =
            parse(r#"{"btf_cache": 1000, "btf_size": [64, 32], "btf_filter": "auto"}"#).unwrap();
        assert_eq!(q.cache, Some(1000));
        assert_eq!(q.size, Some((64, 32)));
        assert_eq!(q.filter, Some(None));
        assert_eq!(
            parse(r#"{"btf_size": 128}"#).unwrap().size,
            Some((128, 128))
        );
        assert!(parse(r#"{"btf": "x"}"#).unwrap().is_empty());
    }

    #[test]
    fn bad_values_name_the_key() {
        for (json, key) in [
            (r#"{"btf_tiles": 7}"#, "btf_tiles"),
            (r#"{"btf_tiles": -1}"#, "btf_tiles"),
            (r#"{"btf_tiles": "2"}"#, "btf_tiles"),
            (r#"{"btf_cache": "lots"}"#, "btf_cache"),
            (r#"{"btf_cache": 0}"#, "btf_cache"),
            (r#"{"btf_size": [0, 4]}"#, "btf_size"),
            (r#"{"btf_size": "big"}"#, "btf_size"),
            (r#"{"btf_interp": "cubic"}"#, "btf_interp"),
            (r#"{"btf_filter": 1}"#, "btf_filter"),
            (r#"{"btf_indirect": "half"}"#, "btf_indirect"),
            (r#"{"btf_preview": 1}"#, "btf_preview"),
            (r#"{"btf_tile": 2}"#, "btf_tile"),
            (r#"{"btf_preview": true, "btf_smooth": true}"#, "btf_smooth"),
        ] {
            let e = parse(json).unwrap_err();
            assert!(e.contains(&format!("extras.{key}")), "{json}: {e}");
        }
    }

    #[test]
    fn precedence() {
        let cli = BtfParams {
            tiles: Some(0),
            smooth: Some(true),
            ..BtfParams::default()
        };
        let extras = BtfParams {
            tiles: Some(3),
            tile_size: Some(16),
            preview: Some(true),
            ..BtfParams::default()
        };
        let m = cli.or(&extras);
        assert_eq!(m.tiles, Some(0));
        assert_eq!(m.tile_size, Some(16));
        // The command line's --smooth wins over the material's preview.
        let mode = cli.mode(extras.mode(BtfMode::Full));
        assert_eq!(mode, BtfMode::Smooth);
        assert_eq!(
            BtfParams::default().mode(BtfMode::Preview),
            BtfMode::Preview
        );
    }

    proptest! {
        #[test]
        fn sizes_and_budgets_round_trip(w in 1u32..100_000, h in 1u32..100_000, mib in 1u64..100_000) {
            let json = format!(r#"{{"btf_size": "{w}x{h}", "btf_cache": "{mib}M"}}"#);
            let p = parse(&json).unwrap();
            prop_assert_eq!(p.size, Some((w, h)));
            prop_assert_eq!(p.cache, Some(mib << 20));
            let json = format!(r#"{{"btf_size": [{w}, {h}], "btf_cache": {}}}"#, mib << 20);
            let q = parse(&json).unwrap();
            prop_assert_eq!(q, p);
        }
    }
}
