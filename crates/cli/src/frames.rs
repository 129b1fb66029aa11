//! Animation frames on the command line: `--frames A..B` ranges and frame patterns in output
//! names (`out_####.exr`, as in Blender).

use std::path::{Path, PathBuf};

/// An inclusive range of frame numbers, `A..B` on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    /// First frame.
    pub first: i32,
    /// Last frame (inclusive, ≥ `first`).
    pub last: i32,
}

impl FrameRange {
    /// The frames in order.
    pub fn frames(&self) -> impl Iterator<Item = i32> {
        self.first..=self.last
    }
}

/// Parses `A..B` (both ends included, like Blender's start and end frame), also `A..=B`, or a
/// single frame `A`.
pub fn parse_frames(s: &str) -> Result<FrameRange, String> {
    let bad = || {
        format!("{s}: write the frames as FIRST..LAST (both included), e.g. 1..24; FIRST ≤ LAST")
    };
    let num = |p: &str| p.trim().parse::<i32>().map_err(|_| bad());
    let (first, last) = match s.split_once("..") {
        Some((a, b)) => (num(a)?, num(b.strip_prefix('=').unwrap_or(b))?),
        None => {
            let f = num(s)?;
            (f, f)
        }
    };
    if first > last {
        return Err(bad());
    }
    Ok(FrameRange { first, last })
}

/// Where the `#` run of a file name is: the last run of `#` in the final path component.
fn hash_run(name: &str) -> Option<(usize, usize)> {
    let end = name.rfind('#')? + 1;
    let start = name[..end].trim_end_matches('#').len();
    Some((start, end))
}

/// True when the output's file name holds a frame pattern (`#`).
pub fn has_pattern(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.contains('#'))
}

/// The output path of `frame`: the last run of `#` in the file name becomes the frame number,
/// zero-padded to the run's length (`out_####.exr`, frame 7 → `out_0007.exr`; frame −3 →
/// `out_-003.exr`). A name without `#` is returned unchanged.
pub fn frame_path(pattern: &Path, frame: i32) -> PathBuf {
    let Some(name) = pattern.file_name().and_then(|n| n.to_str()) else {
        return pattern.to_path_buf();
    };
    let Some((start, end)) = hash_run(name) else {
        return pattern.to_path_buf();
    };
    let width = end - start;
    let number = format!("{frame:0width$}");
    pattern.with_file_name(format!("{}{number}{}", &name[..start], &name[end..]))
}

/// The pattern a sequence writes to: `pattern` itself when it has a `#` run, else `_####` added to
/// its stem (`out.exr` → `out_####.exr`) so that frames do not overwrite each other.
pub fn sequence_pattern(pattern: &Path) -> PathBuf {
    if has_pattern(pattern) {
        return pattern.to_path_buf();
    }
    let stem = pattern
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match pattern.extension() {
        Some(ext) => pattern.with_file_name(format!("{stem}_####.{}", ext.to_string_lossy())),
        None => pattern.with_file_name(format!("{stem}_####")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse() {
        assert_eq!(
            parse_frames("1..24").unwrap(),
            FrameRange { first: 1, last: 24 }
        );
        assert_eq!(parse_frames("1..24").unwrap().frames().count(), 24);
        assert_eq!(
            parse_frames("-2..=3").unwrap(),
            FrameRange { first: -2, last: 3 }
        );
        assert_eq!(parse_frames("5").unwrap().frames().collect::<Vec<_>>(), [5]);
        assert!(parse_frames("3..1").is_err());
        assert!(parse_frames("a..b").is_err());
        assert!(parse_frames("1..").is_err());
    }

    #[test]
    fn patterns_expand() {
        let p = Path::new("renders/out_####.exr");
        assert_eq!(frame_path(p, 7), Path::new("renders/out_0007.exr"));
        assert_eq!(frame_path(p, 12345), Path::new("renders/out_12345.exr"));
        assert_eq!(frame_path(p, -3), Path::new("renders/out_-003.exr"));
        // Only the last run of the file name; folders keep their #.
        assert_eq!(
            frame_path(Path::new("a#/f##_v#.png"), 4),
            Path::new("a#/f##_v4.png")
        );
        assert_eq!(
            frame_path(Path::new("still.exr"), 3),
            Path::new("still.exr")
        );
        assert_eq!(
            sequence_pattern(Path::new("out.exr")),
            Path::new("out_####.exr")
        );
        assert_eq!(
            sequence_pattern(Path::new("x/o_##.png")),
            Path::new("x/o_##.png")
        );
    }
}
