//! Procedural "woven fabric" BTF slices for the benches: a bump-mapped weave (period not a
//! whole number of texels, with per-thread jitter and texel noise), shaded per slice with a
//! different light and view direction (Lambert + Blinn–Phong).

use roller::hash::mix64;

fn noise(seed: u64, x: usize, y: usize) -> f32 {
    (mix64(seed ^ ((y as u64) << 32 | x as u64)) >> 40) as f32 / (1u64 << 24) as f32
}

/// Height field of the weave at texel (x, y).
fn height(x: usize, y: usize) -> f32 {
    let period = 16.3f32;
    let (fx, fy) = (x as f32 / period, y as f32 / period);
    let (cx, cy) = (fx.floor() as i64, fy.floor() as i64);
    let (ux, uy) = (fx - cx as f32, fy - cy as f32);
    // Warp over weft in a checkerboard of crossings; each thread a rounded bump.
    let warp = (std::f32::consts::PI * ux).sin();
    let weft = (std::f32::consts::PI * uy).sin();
    let over = (cx + cy).rem_euclid(2) == 0;
    let jitter = noise(7, cx as usize & 0xffff, cy as usize & 0xffff) * 0.3;
    let base = if over {
        warp * (0.6 + 0.4 * weft)
    } else {
        weft * (0.6 + 0.4 * warp)
    };
    base + jitter + 0.15 * noise(3, x, y)
}

/// `count` slices of `size × size` linear RGB.
pub fn woven_slices(size: usize, count: usize) -> Vec<Vec<[f32; 3]>> {
    let heights: Vec<f32> = (0..size * size)
        .map(|i| height(i % size, i / size))
        .collect();
    let albedo: Vec<[f32; 3]> = (0..size * size)
        .map(|i| {
            let n = noise(11, i % size, i / size);
            [0.55 + 0.2 * n, 0.35 + 0.1 * n, 0.2 + 0.05 * n]
        })
        .collect();
    (0..count)
        .map(|k| {
            // Directions spread over the hemisphere (golden-angle spiral, θ ≤ 75°).
            let dir = |s: f32, offset: f32| {
                let theta = (s * 75.0f32).to_radians();
                let phi = offset + 2.399963 * k as f32;
                [
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ]
            };
            let l = dir((k as f32 + 0.5) / count as f32, 0.0);
            let v = dir(((k * 7 % count) as f32 + 0.5) / count as f32, 1.3);
            let hv = {
                let s = [l[0] + v[0], l[1] + v[1], l[2] + v[2]];
                let n = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
                [s[0] / n, s[1] / n, s[2] / n]
            };
            (0..size * size)
                .map(|i| {
                    let (x, y) = (i % size, i / size);
                    let hx = heights[y * size + (x + 1) % size]
                        - heights[y * size + (x + size - 1) % size];
                    let hy = heights[((y + 1) % size) * size + x]
                        - heights[((y + size - 1) % size) * size + x];
                    let nn = [-hx, -hy, 1.0f32];
                    let len = (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]).sqrt();
                    let n = [nn[0] / len, nn[1] / len, nn[2] / len];
                    let ndl = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
                    let ndh = (n[0] * hv[0] + n[1] * hv[1] + n[2] * hv[2]).max(0.0);
                    let spec = 0.3 * ndh.powi(20);
                    let a = albedo[i];
                    [a[0] * ndl + spec, a[1] * ndl + spec, a[2] * ndl + spec]
                })
                .collect()
        })
        .collect()
}
