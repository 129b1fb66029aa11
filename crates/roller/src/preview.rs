//! Images for `btf-trace roll`: one slice enlarged through a tile set, and the same slice
//! repeated plainly, to compare side by side.

use crate::TileSet;

/// `width × height` texels (row-major) of the enlarged texture: texel (x, y) is
/// `source(tiles.lookup(x, y))`. `source` reads one slice at a sample texel.
pub fn render_preview(
    tiles: &TileSet,
    source: impl Fn(u32, u32) -> [f32; 3],
    width: usize,
    height: usize,
) -> Vec<[f32; 3]> {
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height as i64 {
        for x in 0..width as i64 {
            let (sx, sy) = tiles.lookup(x, y);
            out.push(source(sx, sy));
        }
    }
    out
}

/// The same size filled by plain repetition of the `sample_width × sample_height` sample.
pub fn render_repetition(
    sample_width: u32,
    sample_height: u32,
    source: impl Fn(u32, u32) -> [f32; 3],
    width: usize,
    height: usize,
) -> Vec<[f32; 3]> {
    let (sw, sh) = (sample_width.max(1) as usize, sample_height.max(1) as usize);
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height {
        for x in 0..width {
            out.push(source((x % sw) as u32, (y % sh) as u32));
        }
    }
    out
}

/// Two `width × height` images next to each other with a `gap`-texel band of `gap_colour`
/// between them. Returns the pixels and the combined width (`2·width + gap`).
pub fn side_by_side(
    left: &[[f32; 3]],
    right: &[[f32; 3]],
    width: usize,
    height: usize,
    gap: usize,
    gap_colour: [f32; 3],
) -> (Vec<[f32; 3]>, usize) {
    let total = 2 * width + gap;
    let mut out = Vec::with_capacity(total * height);
    for y in 0..height {
        out.extend_from_slice(&left[y * width..(y + 1) * width]);
        out.extend(std::iter::repeat_n(gap_colour, gap));
        out.extend_from_slice(&right[y * width..(y + 1) * width]);
    }
    (out, total)
}
