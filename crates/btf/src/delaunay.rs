//! Spherical Delaunay triangulation of a direction set that lies in an open hemisphere.
//!
//! For points on the unit sphere, a triangle is Delaunay exactly when every other point lies on the
//! origin's side of its plane (its circumscribed cap is empty). Those triangles are the faces of the convex
//! hull of the points plus the origin that do not touch the origin, so we build that 3-D hull
//! (incremental, O(n²): direction sets have at most a few hundred points) and drop the origin's faces.
//! Ties (four cocircular points, common in ring grids) are broken by a tiny deterministic jitter of the
//! points used for the combinatorics only; either diagonal of a cocircular quad is Delaunay.

use glam::DVec3;

/// One triangle of the hull, vertices counter-clockwise seen from outside.
#[derive(Clone, Copy)]
struct Face {
    v: [usize; 3],
    normal: DVec3,
    offset: f64,
    alive: bool,
}

/// Triangulates unit vectors `points` (all within an open hemisphere).
///
/// Returns triangles as index triples with det(a, b, c) > 0 (counter-clockwise seen from outside),
/// or `None` when the points span no spherical area (fewer than three, or all on one great circle) or do
/// not fit in an open hemisphere.
pub fn spherical_delaunay(points: &[DVec3]) -> Option<Vec<[u32; 3]>> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    // The points must span spherical area: not all on one plane through the origin.
    let a = points[0];
    let b = points.iter().copied().max_by(|x, y| {
        x.cross(a)
            .length_squared()
            .total_cmp(&y.cross(a).length_squared())
    })?;
    let plane = a.cross(b);
    if plane.length() < 1e-6
        || points
            .iter()
            .all(|p| p.dot(plane).abs() < 1e-6 * plane.length())
    {
        return None;
    }
    // Jittered copies for the combinatorics; a fixed LCG keeps the result reproducible.
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut pts: Vec<DVec3> = points
        .iter()
        .map(|p| (*p + DVec3::new(rnd(), rnd(), rnd()) * 2e-7).normalize())
        .collect();
    pts.push(DVec3::ZERO);
    let origin = n;
    let all = pts.len();

    // Initial tetrahedron from extreme points.
    let i0 = origin;
    let i1 = (0..n).max_by(|&a, &b| pts[a].length_squared().total_cmp(&pts[b].length_squared()))?;
    let line = pts[i1] - pts[i0];
    let dist_line = |i: usize| (pts[i] - pts[i0]).cross(line).length();
    let i2 = (0..n)
        .filter(|&i| i != i1)
        .max_by(|&a, &b| dist_line(a).total_cmp(&dist_line(b)))?;
    if dist_line(i2) < 1e-9 {
        return None;
    }
    let pn = line.cross(pts[i2] - pts[i0]).normalize();
    let dist_plane = |i: usize| (pts[i] - pts[i0]).dot(pn);
    let i3 = (0..n)
        .filter(|&i| i != i1 && i != i2)
        .max_by(|&a, &b| dist_plane(a).abs().total_cmp(&dist_plane(b).abs()))?;
    if dist_plane(i3).abs() < 1e-9 {
        return None;
    }
    let inside = (pts[i0] + pts[i1] + pts[i2] + pts[i3]) * 0.25;
    let make = |v: [usize; 3], pts: &[DVec3]| -> Face {
        let (a, b, c) = (pts[v[0]], pts[v[1]], pts[v[2]]);
        let mut normal = (b - a).cross(c - a);
        let len = normal.length();
        normal /= len.max(1e-300);
        let mut v = v;
        if normal.dot(inside - a) > 0.0 {
            normal = -normal;
            v.swap(1, 2);
        }
        Face {
            v,
            normal,
            offset: normal.dot(a),
            alive: true,
        }
    };
    let mut faces = vec![
        make([i0, i1, i2], &pts),
        make([i0, i1, i3], &pts),
        make([i0, i2, i3], &pts),
        make([i1, i2, i3], &pts),
    ];
    const EPS: f64 = 1e-13;
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for p in 0..all {
        if p == i0 || p == i1 || p == i2 || p == i3 {
            continue;
        }
        let q = pts[p];
        edges.clear();
        let mut any = false;
        for f in faces.iter_mut() {
            if f.alive && f.normal.dot(q) - f.offset > EPS {
                f.alive = false;
                any = true;
                edges.extend([(f.v[0], f.v[1]), (f.v[1], f.v[2]), (f.v[2], f.v[0])]);
            }
        }
        if !any {
            continue;
        }
        let horizon: Vec<(usize, usize)> = edges
            .iter()
            .copied()
            .filter(|&(a, b)| !edges.contains(&(b, a)))
            .collect();
        for (a, b) in horizon {
            faces.push(make([a, b, p], &pts));
        }
        faces.retain(|f| f.alive);
    }
    let mut tris = Vec::new();
    let mut used = vec![false; n];
    for f in faces.iter().filter(|f| f.alive && !f.v.contains(&origin)) {
        let [a, b, c] = f.v;
        let det = points[a].dot(points[b].cross(points[c]));
        let t = if det >= 0.0 { [a, b, c] } else { [a, c, b] };
        for &i in &t {
            used[i] = true;
        }
        tris.push([t[0] as u32, t[1] as u32, t[2] as u32]);
    }
    // The origin must be a hull vertex (points in an open hemisphere) and every direction a triangle corner.
    if tris.is_empty()
        || used.iter().any(|u| !u)
        || !faces.iter().any(|f| f.alive && f.v.contains(&origin))
    {
        return None;
    }
    Some(tris)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::directions::DirectionSet;
    use proptest::prelude::*;

    fn check_empty_circumcircles(pts: &[DVec3], tris: &[[u32; 3]]) {
        for t in tris {
            let (a, b, c) = (pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]);
            let nrm = (b - a).cross(c - a).normalize();
            let off = nrm.dot(a);
            for (i, p) in pts.iter().enumerate() {
                if t.contains(&(i as u32)) {
                    continue;
                }
                // Positive = inside the circumscribed cap (beyond the plane, away from the origin).
                assert!(
                    nrm.dot(*p) - off < 1e-9,
                    "point {i} inside circumcircle of {t:?}"
                );
            }
        }
    }

    fn total_solid_angle(pts: &[DVec3], tris: &[[u32; 3]]) -> f64 {
        // Van Oosterom–Strackee solid angle of each spherical triangle.
        tris.iter()
            .map(|t| {
                let (a, b, c) = (pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]);
                let num = a.dot(b.cross(c));
                let den = 1.0 + a.dot(b) + b.dot(c) + c.dot(a);
                2.0 * num.atan2(den)
            })
            .sum()
    }

    #[test]
    fn bonn_set_is_delaunay_and_covers_the_cap() {
        let set = DirectionSet::bonn();
        let pts: Vec<DVec3> = set
            .directions()
            .iter()
            .map(|d| d.as_dvec3().normalize())
            .collect();
        let tris = spherical_delaunay(&pts).expect("triangulation");
        check_empty_circumcircles(&pts, &tris);
        // A convex cap of 81 points with 24 on the rim: Euler gives 2n − h − 2 triangles.
        assert_eq!(tris.len(), 2 * 81 - 24 - 2);
        // The union is the spherical polygon of the 75° ring: cap solid angle 2π(1 − cos 75°) minus the
        // 24 thin lunes between the ring's chords (great arcs) and the small circle.
        let cap = 2.0 * std::f64::consts::PI * (1.0 - 75f64.to_radians().cos());
        let area = total_solid_angle(&pts, &tris);
        assert!(area < cap && area > 0.97 * cap, "area {area} cap {cap}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn random_hemisphere_sets_are_delaunay(seed in any::<u64>(), n in 3usize..60) {
            let mut s = seed | 1;
            let mut r = || { s ^= s << 13; s ^= s >> 7; s ^= s << 17; (s >> 11) as f64 / (1u64 << 53) as f64 };
            let pts: Vec<DVec3> = (0..n).map(|_| {
                let z = 0.1 + 0.9 * r();
                let ph = r() * std::f64::consts::TAU;
                let st = (1.0 - z * z).sqrt();
                DVec3::new(st * ph.cos(), st * ph.sin(), z)
            }).collect();
            let tris = spherical_delaunay(&pts).expect("random points span area");
            check_empty_circumcircles(&pts, &tris);
            for t in &tris {
                let d = pts[t[0] as usize].dot(pts[t[1] as usize].cross(pts[t[2] as usize]));
                prop_assert!(d > 0.0);
            }
        }
    }

    #[test]
    fn degenerate_sets_are_refused() {
        let z = DVec3::Z;
        assert!(spherical_delaunay(&[z]).is_none());
        let arc: Vec<DVec3> = (0..5)
            .map(|i| DVec3::new((i as f64 * 0.2).sin(), 0.0, (i as f64 * 0.2).cos()))
            .collect();
        assert!(spherical_delaunay(&arc).is_none());
    }
}
