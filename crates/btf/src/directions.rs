//! Measured direction sets and interpolation between them (paper §3.1, DESIGN.md §5).
//!
//! A [`DirectionSet`] holds unit vectors in the *dataset's* frame (its own azimuth convention), read from
//! the dataset's files. A [`DirectionInterpolator`] turns a query direction into three (index, weight)
//! pairs with the paper's tetrahedron-volume weights w_k ∝ |det(P, P_k+1, P_k+2)|, on the triangle of a
//! spherical Delaunay triangulation that contains P (default) or on the three nearest directions
//! (`nearest3`, the paper's rule). Queries beyond the outermost ring are projected onto the rim: they take
//! the weights of the closest boundary edge (or vertex), which continues the in-triangle weights
//! continuously. Lookup is O(1): a grid over the hemisphere's orthographic projection lists, per cell, a
//! conservative set of candidate triangles (or candidate points for `nearest3`).

use crate::delaunay::spherical_delaunay;
use glam::{DVec3, Vec3};

/// Measured directions (unit vectors in the dataset frame) with their angles in degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionSet {
    angles: Vec<(f32, f32)>,
    dirs: Vec<Vec3>,
}

impl DirectionSet {
    /// A set from (θ, φ) in degrees, in the given order (φ is wrapped to [0, 360)).
    pub fn from_degrees(angles: impl IntoIterator<Item = (f32, f32)>) -> DirectionSet {
        let angles: Vec<(f32, f32)> = angles
            .into_iter()
            .map(|(t, p)| {
                (
                    t,
                    if t == 0.0 {
                        0.0
                    } else {
                        crate::frame::wrap_deg(p)
                    },
                )
            })
            .collect();
        let dirs = angles
            .iter()
            .map(|&(t, p)| crate::frame::Spherical::from_degrees(t, p).to_local())
            .collect();
        DirectionSet { angles, dirs }
    }

    /// Rings of directions: for each (θ, count), `count` azimuths from 0 in equal steps; angles are
    /// rounded to integer degrees, as UBO2003 file names store them.
    pub fn rings(rings: &[(u32, u32)]) -> DirectionSet {
        let mut a = Vec::new();
        for &(theta, count) in rings {
            let count = if theta == 0 { 1 } else { count.max(1) };
            for k in 0..count {
                a.push((
                    theta as f32,
                    (360.0 * k as f32 / count as f32).round() % 360.0,
                ));
            }
        }
        DirectionSet::from_degrees(a)
    }

    /// The Bonn UBO2003 sampling (81 directions). Used to *generate* datasets; readers take their
    /// directions from the files.
    pub fn bonn() -> DirectionSet {
        DirectionSet::rings(&[(0, 1), (15, 6), (30, 12), (45, 18), (60, 20), (75, 24)])
    }

    /// Number of directions.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// True for an empty set.
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }

    /// The unit vectors, dataset frame.
    pub fn directions(&self) -> &[Vec3] {
        &self.dirs
    }

    /// (θ, φ) in degrees of every direction.
    pub fn angles_deg(&self) -> &[(f32, f32)] {
        &self.angles
    }

    /// The index of the direction with these angles (within 0.01°), if measured.
    pub fn index_of(&self, theta_deg: f32, phi_deg: f32) -> Option<usize> {
        let p = crate::frame::wrap_deg(phi_deg);
        self.angles.iter().position(|&(t, q)| {
            let d = (q - p).abs();
            (t - theta_deg).abs() < 0.01 && (t == 0.0 || d.min(360.0 - d) < 0.01)
        })
    }

    /// The index of the direction closest to the normal (largest cos θ).
    pub fn most_frontal(&self) -> usize {
        let mut best = 0;
        for (i, d) in self.dirs.iter().enumerate() {
            if d.z > self.dirs[best].z {
                best = i;
            }
        }
        best
    }

    /// The set grouped into rings of equal θ: (θ, azimuths in degrees), θ ascending.
    pub fn ring_summary(&self) -> Vec<(f32, Vec<f32>)> {
        let mut rings: Vec<(f32, Vec<f32>)> = Vec::new();
        for &(t, p) in &self.angles {
            match rings.iter_mut().find(|r| (r.0 - t).abs() < 1e-3) {
                Some(r) => r.1.push(p),
                None => rings.push((t, vec![p])),
            }
        }
        rings.sort_by(|a, b| a.0.total_cmp(&b.0));
        for r in &mut rings {
            r.1.sort_by(f32::total_cmp);
        }
        rings
    }
}

/// How query directions are mapped to measured ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// The triangle of a spherical Delaunay triangulation containing the query (continuous weights).
    #[default]
    Delaunay,
    /// The paper's rule: the three closest measured directions (weights jump when the set changes).
    Nearest3,
}

impl std::str::FromStr for Interpolation {
    type Err = crate::BtfError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "delaunay" => Ok(Interpolation::Delaunay),
            "nearest3" => Ok(Interpolation::Nearest3),
            _ => Err(crate::BtfError::Options(format!(
                "unknown interpolation `{s}`; use `delaunay` or `nearest3`"
            ))),
        }
    }
}

/// Three (direction index, weight) pairs; weights ≥ 0 and sum to 1; unused entries have weight 0.
pub type Weights3 = [(u32, f32); 3];

/// A triangle with its three edge-plane normals: `e[k]` is the normal of the plane through the origin and
/// the edge opposite vertex k, so P·e[k] = det(P, v_k+1, v_k+2) is both the inside test and the weight.
#[derive(Debug, Clone, Copy)]
struct Tri {
    v: [u32; 3],
    e: [Vec3; 3],
}

/// A boundary edge (a, b) of the triangulation with the unit normal m of the plane O-a-b, pointing inward.
#[derive(Debug, Clone, Copy)]
struct RimEdge {
    a: u32,
    b: u32,
    m: Vec3,
    /// Directions a and b, held here so that a rim query reads one record per candidate edge.
    pa: Vec3,
    pb: Vec3,
}

/// Cell → candidate list.
#[derive(Debug, Clone)]
struct Grid {
    n: usize,
    ranges: Vec<(u32, u32)>,
    items: Vec<u32>,
    /// Per cell its first two candidates, each [`NO_FIRST`] when absent (a list shorter than
    /// that, or an index that does not fit; the second also when the first is): a 4-byte table
    /// small enough to stay in L1, so that the usual query — answered by the cell's first
    /// triangle, or by the second in a cell straddling an edge — reads neither `ranges` nor
    /// `items`, whose cache misses dominated the lookup.
    first: Vec<[u16; 2]>,
    /// n / 2, for [`Grid::cell`].
    half: f32,
}

/// [`Grid::first`] of a cell whose list is empty or whose first item exceeds `u16`.
const NO_FIRST: u16 = u16::MAX;

impl Grid {
    fn new(n: usize, ranges: Vec<(u32, u32)>, items: Vec<u32>) -> Grid {
        let small = |k: usize, s: u32, l: u32| match k < l as usize {
            true => u16::try_from(items[s as usize + k])
                .ok()
                .filter(|&i| i != NO_FIRST)
                .unwrap_or(NO_FIRST),
            false => NO_FIRST,
        };
        let first = ranges
            .iter()
            .map(|&(s, l)| match small(0, s, l) {
                NO_FIRST => [NO_FIRST; 2],
                a => [a, small(1, s, l)],
            })
            .collect();
        Grid {
            n,
            ranges,
            items,
            first,
            half: n as f32 * 0.5,
        }
    }

    #[inline]
    fn cell(&self, p: Vec3) -> usize {
        // Through i32, not usize: the same cell for every input (both casts truncate and
        // saturate, NaN gives 0, and the clamp maps what lies outside to the edge cells),
        // without the unsigned 64-bit conversion's branches.
        let last = self.n as i32 - 1;
        let cx = (((p.x + 1.0) * self.half) as i32).clamp(0, last);
        let cy = (((p.y + 1.0) * self.half) as i32).clamp(0, last);
        cy as usize * self.n + cx as usize
    }

    #[inline]
    fn candidates(&self, p: Vec3) -> &[u32] {
        self.cell_items(self.cell(p))
    }

    #[inline]
    fn cell_items(&self, cell: usize) -> &[u32] {
        let (s, l) = self.ranges[cell];
        &self.items[s as usize..(s + l) as usize]
    }
}

/// Weights below this fraction are treated as exact zeros so that measured directions reproduce their slice
/// exactly despite rounding in the angle conversions.
const SNAP: f32 = 1e-5;

/// Score margin by which a rim edge's interior projection beats a vertex clamp (see `rim_weights`):
/// a few ulps of a cosine near 1, far below any real difference between rim edges.
const RIM_TIE: f32 = 1e-6;

/// Interpolation weights over one [`DirectionSet`], with an O(1) lookup grid.
#[derive(Debug, Clone)]
pub struct DirectionInterpolator {
    mode: Interpolation,
    dirs: Vec<Vec3>,
    tris: Vec<Tri>,
    rim: Vec<RimEdge>,
    grid: Grid,
    /// Per cell, the rim edges that can be nearest to a query in the cell.
    rim_grid: Grid,
    /// When the set spans no spherical area (one direction, or all on one great circle): nearest direction.
    degenerate: bool,
}

const GRID: usize = 64;

impl DirectionInterpolator {
    /// Builds the triangulation (for [`Interpolation::Delaunay`]) and the lookup grid.
    ///
    /// A set that spans no spherical area (a single direction, or all directions on one great circle)
    /// falls back to the nearest measured direction with weight 1.
    pub fn new(set: &DirectionSet, mode: Interpolation) -> DirectionInterpolator {
        let dirs: Vec<Vec3> = set.directions().to_vec();
        let dpts: Vec<DVec3> = dirs.iter().map(|d| d.as_dvec3().normalize()).collect();
        let tri_idx = if dirs.len() >= 3 {
            spherical_delaunay(&dpts)
        } else {
            None
        };
        let degenerate = tri_idx.is_none();
        let tris: Vec<Tri> = tri_idx
            .clone()
            .unwrap_or_default()
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| dpts[i as usize]);
                let e = [b.cross(c), c.cross(a), a.cross(b)].map(|v| v.as_vec3());
                Tri { v: *t, e }
            })
            .collect();
        let mut rim = Vec::new();
        if let Some(ti) = &tri_idx {
            let mut directed = Vec::new();
            for t in ti {
                directed.extend([(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]);
            }
            for &(a, b) in &directed {
                if !directed.contains(&(b, a)) {
                    // Triangles are counter-clockwise from outside, so a × b points into the triangulation.
                    let m = dpts[a as usize]
                        .cross(dpts[b as usize])
                        .normalize()
                        .as_vec3();
                    rim.push(RimEdge {
                        a,
                        b,
                        m,
                        pa: dirs[a as usize],
                        pb: dirs[b as usize],
                    });
                }
            }
        }
        let grid = Self::build_grid(&dirs, &tris, mode, degenerate, true);
        let rim_grid = Self::build_rim_grid(&rim);
        DirectionInterpolator {
            mode,
            dirs,
            tris,
            rim,
            grid,
            rim_grid,
            degenerate,
        }
    }

    /// The interpolation mode.
    pub fn mode(&self) -> Interpolation {
        self.mode
    }

    /// Triangles of the Delaunay triangulation (vertex indices, counter-clockwise from outside).
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        self.tris.iter().map(|t| t.v).collect()
    }

    /// Boundary edges (a, b) of the triangulation.
    pub fn rim_edges(&self) -> Vec<(u32, u32)> {
        self.rim.iter().map(|r| (r.a, r.b)).collect()
    }

    /// The number of measured directions.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// True when there are no directions.
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }

    /// The lookup grid; `prune` drops triangles that provably miss a cell ([`tri_misses_cap`]),
    /// which only tests compare against the unpruned lists.
    fn build_grid(
        dirs: &[Vec3],
        tris: &[Tri],
        mode: Interpolation,
        degenerate: bool,
        prune: bool,
    ) -> Grid {
        let n = GRID;
        let mut ranges = Vec::with_capacity(n * n);
        let mut items = Vec::new();
        // Circumscribed caps of the triangles: centre and angular radius.
        let caps: Vec<(Vec3, f32)> = tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.v.map(|i| dirs[i as usize].as_dvec3());
                let mut cen = (b - a).cross(c - a).normalize();
                if cen.dot(a) < 0.0 {
                    cen = -cen;
                }
                let r = cen.dot(a).clamp(-1.0, 1.0).acos();
                (cen.as_vec3(), r as f32)
            })
            .collect();
        for cy in 0..n {
            for cx in 0..n {
                let (cen, rad) = cell_cap(cx, cy, n);
                let start = items.len() as u32;
                if degenerate {
                    // Nothing to list: the nearest direction is found by scanning (sets of ≤ 2 or collinear).
                } else if mode == Interpolation::Delaunay {
                    let mut list: Vec<(f32, u32)> = caps
                        .iter()
                        .enumerate()
                        .filter(|(_, (c, r))| angle(cen, *c) <= rad + r + 1e-3)
                        .filter(|&(i, _)| !(prune && tri_misses_cap(&tris[i], cen, rad)))
                        .map(|(i, (c, _))| (angle(cen, *c), i as u32))
                        .collect();
                    list.sort_by(|a, b| a.0.total_cmp(&b.0));
                    // The triangle holding the cell's centre first: most queries of the cell stop at
                    // the first candidate.
                    if let Some(k) = list
                        .iter()
                        .position(|&(_, i)| tris[i as usize].e.iter().all(|e| e.dot(cen) >= 0.0))
                    {
                        list[..=k].rotate_right(1);
                    }
                    items.extend(list.iter().map(|x| x.1));
                } else {
                    // A query q in the cell has its 3 nearest within d3(centre) + rad, so they lie within
                    // d3(centre) + 2·rad of the centre.
                    let mut d: Vec<(f32, u32)> = dirs
                        .iter()
                        .enumerate()
                        .map(|(i, p)| (angle(cen, *p), i as u32))
                        .collect();
                    d.sort_by(|a, b| a.0.total_cmp(&b.0));
                    let d3 = d[2.min(d.len() - 1)].0;
                    items.extend(
                        d.iter()
                            .filter(|x| x.0 <= d3 + 2.0 * rad + 1e-3)
                            .map(|x| x.1),
                    );
                }
                ranges.push((start, items.len() as u32 - start));
            }
        }
        Grid::new(n, ranges, items)
    }

    /// Per cell, the rim edges within (distance of the nearest edge to the cell centre) + 2 · cell radius of
    /// the centre: by the triangle inequality every query in the cell finds its nearest edge among them.
    fn build_rim_grid(rim: &[RimEdge]) -> Grid {
        let n = GRID;
        let mut ranges = Vec::with_capacity(n * n);
        let mut items = Vec::new();
        for cy in 0..n {
            for cx in 0..n {
                let (cen, rad) = cell_cap(cx, cy, n);
                let start = items.len() as u32;
                let d: Vec<f32> = rim
                    .iter()
                    .map(|r| rim_projection(r, cen).0.clamp(-1.0, 1.0).acos())
                    .collect();
                let dmin = d.iter().copied().fold(f32::INFINITY, f32::min);
                items.extend(
                    (0..rim.len())
                        .filter(|&i| d[i] <= dmin + 2.0 * rad + 1e-3)
                        .map(|i| i as u32),
                );
                ranges.push((start, items.len() as u32 - start));
            }
        }
        Grid::new(n, ranges, items)
    }

    /// Interpolation weights for a unit query direction `p` in the dataset frame (z ≥ 0).
    ///
    /// Always three pairs; weights are ≥ 0 and sum to 1; at a measured direction the result is exactly
    /// that direction with weight 1.
    #[inline]
    pub fn weights(&self, p: Vec3) -> Weights3 {
        if self.degenerate {
            return [(self.nearest(p), 1.0), (0, 0.0), (0, 0.0)];
        }
        match self.mode {
            Interpolation::Delaunay => self.delaunay(p),
            Interpolation::Nearest3 => self.nearest3(p),
        }
    }

    fn nearest(&self, p: Vec3) -> u32 {
        let mut best = (f32::NEG_INFINITY, 0u32);
        for (i, d) in self.dirs.iter().enumerate() {
            let c = d.dot(p);
            if c > best.0 {
                best = (c, i as u32);
            }
        }
        best.1
    }

    #[inline]
    fn delaunay(&self, p: Vec3) -> Weights3 {
        let cell = self.grid.cell(p);
        let [first, second] = self.grid.first[cell];
        // The cell's first two candidates from the small table; the rest of the list only if
        // they miss. The same triangles in the same order as the plain scan of the list.
        let rest = if first != NO_FIRST {
            if let Some(w) = inside(&self.tris[first as usize], p) {
                return w;
            }
            if second != NO_FIRST {
                if let Some(w) = inside(&self.tris[second as usize], p) {
                    return w;
                }
                &self.grid.cell_items(cell)[2..]
            } else {
                &self.grid.cell_items(cell)[1..]
            }
        } else {
            self.grid.cell_items(cell)
        };
        for &ti in rest {
            if let Some(w) = inside(&self.tris[ti as usize], p) {
                return w;
            }
        }
        self.rim_weights(p)
    }

    /// The query is outside the triangulated cap: weights of its projection onto the closest boundary
    /// edge (or vertex). Continuous with the in-triangle weights on the boundary.
    fn rim_weights(&self, p: Vec3) -> Weights3 {
        // The best candidate's index is kept, not its weights, and its projection made again at
        // the end: a select of two words per candidate instead of a branch around a 28-byte copy
        // (which edge wins is data, so that branch mispredicted). The same edge, so the same
        // weights: the projection is a pure function of the edge and `p`.
        let mut best = (f32::NEG_INFINITY, None);
        for &i in self.rim_grid.candidates(p) {
            let (score, _, interior) = rim_projection(&self.rim[i as usize], p);
            // Near the wedge of a shared rim vertex, an edge's interior projection and the other
            // edge's clamp to that vertex differ in score by far less than f32 resolves, so a plain
            // comparison flipped between them and the weights jumped by ~2e-3. The interior one is
            // the true nearest point (never farther than the vertex): it wins such ties.
            let key = if interior { score + RIM_TIE } else { score };
            best = std::hint::select_unpredictable(key > best.0, (key, Some(i)), best);
        }
        finish(match best.1 {
            Some(i) => rim_projection(&self.rim[i as usize], p).1,
            None => [(0u32, 1.0f32), (0, 0.0), (0, 0.0)],
        })
    }

    #[inline]
    fn nearest3(&self, p: Vec3) -> Weights3 {
        let mut best = [(f32::NEG_INFINITY, 0u32); 3];
        for &i in self.grid.candidates(p) {
            let c = self.dirs[i as usize].dot(p);
            if c > best[2].0 {
                best[2] = (c, i);
                if best[2].0 > best[1].0 {
                    best.swap(1, 2);
                    if best[1].0 > best[0].0 {
                        best.swap(0, 1);
                    }
                }
            }
        }
        let [p1, p2, p3] = best.map(|b| self.dirs[b.1 as usize]);
        let w = [
            p.dot(p2.cross(p3)).abs(),
            p.dot(p3.cross(p1)).abs(),
            p.dot(p1.cross(p2)).abs(),
        ];
        if w[0] + w[1] + w[2] <= 1e-12 {
            return [(best[0].1, 1.0), (best[1].1, 0.0), (best[2].1, 0.0)];
        }
        finish([(best[0].1, w[0]), (best[1].1, w[1]), (best[2].1, w[2])])
    }

    /// Reference Delaunay weights by scanning every triangle (no grid); for tests and checks.
    pub fn weights_scan(&self, p: Vec3) -> Weights3 {
        if self.degenerate {
            return [(self.nearest(p), 1.0), (0, 0.0), (0, 0.0)];
        }
        for t in &self.tris {
            if let Some(w) = inside(t, p) {
                return w;
            }
        }
        self.rim_weights(p)
    }
}

/// The weights of `p` in triangle `t`, if `p` is inside it (within a small tolerance).
#[inline(always)]
fn inside(t: &Tri, p: Vec3) -> Option<Weights3> {
    let w = [t.e[0].dot(p), t.e[1].dot(p), t.e[2].dot(p)];
    (w[0] >= -1e-7 && w[1] >= -1e-7 && w[2] >= -1e-7)
        .then(|| finish([(t.v[0], w[0]), (t.v[1], w[1]), (t.v[2], w[2])]))
}

/// The closest point of rim edge `r` to `p`: (cosine of the angle to it, its edge weights, whether
/// it lies inside the edge rather than at an end). Always inlined: [`DirectionInterpolator::rim_weights`]
/// scores every candidate with it (the weights unused there fold away) and weighs the winner.
#[inline(always)]
fn rim_projection(r: &RimEdge, p: Vec3) -> (f32, Weights3, bool) {
    let (a, b) = (r.pa, r.pb);
    let q = p - r.m * r.m.dot(p);
    let wa = q.cross(b).dot(r.m);
    let wb = a.cross(q).dot(r.m);
    if wa >= 0.0 && wb >= 0.0 && wa + wb > 0.0 {
        (q.length(), [(r.a, wa), (r.b, wb), (r.a, 0.0)], true)
    } else if a.dot(p) >= b.dot(p) {
        (a.dot(p), [(r.a, 1.0), (r.b, 0.0), (r.a, 0.0)], false)
    } else {
        (b.dot(p), [(r.b, 1.0), (r.a, 0.0), (r.b, 0.0)], false)
    }
}

/// Clamps, normalises and snaps negligible weights to zero.
#[inline]
fn finish(mut w: Weights3) -> Weights3 {
    let mut s = 0.0;
    for x in &mut w {
        x.1 = x.1.max(0.0);
        s += x.1;
    }
    if s <= 0.0 {
        return [(w[0].0, 1.0), (w[1].0, 0.0), (w[2].0, 0.0)];
    }
    let mut s2 = 0.0;
    let mut snapped = false;
    let inv = 1.0 / s;
    for x in &mut w {
        x.1 *= inv;
        if x.1 < SNAP && x.1 > 0.0 {
            x.1 = 0.0;
            snapped = true;
        }
        s2 += x.1;
    }
    // A second division only when snapping took weight away (queries at or near a measured
    // direction or edge); it makes a measured direction's weight exactly 1.
    if snapped {
        let inv2 = 1.0 / s2;
        for x in &mut w {
            x.1 *= inv2;
        }
    }
    // x · (1/x) can miss 1 by an ulp: a lone weight is set to exactly 1.
    if (w[0].1 > 0.0) as u8 + (w[1].1 > 0.0) as u8 + (w[2].1 > 0.0) as u8 == 1 {
        for x in &mut w {
            x.1 = if x.1 > 0.0 { 1.0 } else { 0.0 };
        }
    }
    // Dominant weight first, so a measured direction reads (i, 1), (_, 0), (_, 0). By selects,
    // not branches: which weight dominates is as good as random from one query to the next, and
    // these two swaps were the lookup's most mispredicted branches.
    let w = swap_if(w, 1, w[1].1 > w[0].1);
    swap_if(w, 2, w[2].1 > w[0].1)
}

/// `w` with entries 0 and `k` exchanged when `c` holds, by a select (no branch).
#[inline(always)]
fn swap_if(mut w: Weights3, k: usize, c: bool) -> Weights3 {
    let (a, b) = (w[0], w[k]);
    w[0] = std::hint::select_unpredictable(c, b, a);
    w[k] = std::hint::select_unpredictable(c, a, b);
    w
}

/// Whether triangle `t` provably holds no point of the cap (`cen`, `rad`), even with the inside
/// test's tolerance: the cap lies wholly beyond one edge's great circle. Dropping such triangles
/// from a cell's candidates leaves the first one that holds a query unchanged (so the weights are
/// the same), and cells outside the triangulated cap (queries beyond the outer ring) go straight to
/// the rim instead of testing every nearby triangle first.
fn tri_misses_cap(t: &Tri, cen: Vec3, rad: f32) -> bool {
    // 1e-3 rad covers the inside test's -1e-7 on unnormalised edge normals and f32 rounding.
    let reach = rad + 1e-3;
    if reach >= std::f32::consts::FRAC_PI_2 {
        return false;
    }
    let limit = -reach.sin();
    t.e.iter().any(|e| {
        let len = e.length();
        len > 1e-6 && e.dot(cen) / len < limit
    })
}

fn angle(a: Vec3, b: Vec3) -> f32 {
    a.dot(b).clamp(-1.0, 1.0).acos()
}

/// The lifted region of grid cell (cx, cy) on the upper hemisphere: centre direction and a conservative
/// angular radius (sampled maximum with a safety margin; the orthographic lift stretches toward the rim).
fn cell_cap(cx: usize, cy: usize, n: usize) -> (Vec3, f32) {
    const S: usize = 12;
    let lift = |x: f32, y: f32| {
        let r2 = x * x + y * y;
        if r2 >= 1.0 {
            let r = r2.sqrt();
            Vec3::new(x / r, y / r, 0.0)
        } else {
            Vec3::new(x, y, (1.0 - r2).sqrt())
        }
    };
    let h = 2.0 / n as f32;
    let (x0, y0) = (-1.0 + cx as f32 * h, -1.0 + cy as f32 * h);
    let mut pts = Vec::with_capacity((S + 1) * (S + 1));
    for j in 0..=S {
        for i in 0..=S {
            pts.push(lift(
                x0 + h * i as f32 / S as f32,
                y0 + h * j as f32 / S as f32,
            ));
        }
    }
    let cen = pts.iter().copied().sum::<Vec3>().normalize_or(Vec3::Z);
    let rad = pts.iter().map(|p| angle(cen, *p)).fold(0.0f32, f32::max);
    (cen, rad * 1.15 + 0.01)
}

/// Combines light and view weights into up to 9 (light, view, weight) triples (zero weights dropped).
#[inline]
pub fn combine(light: &Weights3, view: &Weights3) -> ([(u32, u32, f32); 9], usize) {
    let mut out = [(0u32, 0u32, 0.0f32); 9];
    let mut n = 0;
    for &(l, wl) in light {
        if wl <= 0.0 {
            continue;
        }
        for &(v, wv) in view {
            if wv <= 0.0 {
                continue;
            }
            out[n] = (l, v, wl * wv);
            n += 1;
        }
    }
    (out, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn dir(theta_deg: f32, phi_deg: f32) -> Vec3 {
        crate::frame::Spherical::from_degrees(theta_deg, phi_deg).to_local()
    }

    fn dense(w: &Weights3, n: usize) -> Vec<f32> {
        let mut v = vec![0.0; n];
        for &(i, x) in w {
            v[i as usize] += x;
        }
        v
    }

    /// Interpolators built once per test binary (building the grid takes milliseconds).
    fn interp(k: usize, mode: Interpolation) -> &'static DirectionInterpolator {
        static CELLS: std::sync::OnceLock<Vec<DirectionInterpolator>> = std::sync::OnceLock::new();
        let all = CELLS.get_or_init(|| {
            sets()
                .iter()
                .flat_map(|s| {
                    [
                        DirectionInterpolator::new(s, Interpolation::Delaunay),
                        DirectionInterpolator::new(s, Interpolation::Nearest3),
                    ]
                })
                .collect()
        });
        &all[2 * k + (mode == Interpolation::Nearest3) as usize]
    }

    fn sets() -> Vec<DirectionSet> {
        vec![
            DirectionSet::bonn(),
            DirectionSet::rings(&[(0, 1), (30, 6), (60, 12)]),
            // Irregular: no pole, offset ring.
            DirectionSet::from_degrees([
                (20.0, 10.0),
                (25.0, 130.0),
                (22.0, 250.0),
                (50.0, 70.0),
                (55.0, 190.0),
                (52.0, 310.0),
                (70.0, 0.0),
            ]),
        ]
    }

    /// The interpolator of set `k` with unpruned candidate lists, as before pruning.
    fn unpruned(k: usize) -> DirectionInterpolator {
        let mut it = DirectionInterpolator::new(&sets()[k], Interpolation::Delaunay);
        it.grid = DirectionInterpolator::build_grid(
            &it.dirs,
            &it.tris,
            Interpolation::Delaunay,
            it.degenerate,
            false,
        );
        it
    }

    /// Pruning shortens the candidate lists (the cells beyond the outer ring empty) and changes
    /// no weight by a single bit, on a dense sweep of the hemisphere down to the horizon.
    #[test]
    fn pruned_grid_gives_the_same_weights() {
        for k in 0..sets().len() {
            let (pruned, full) = (interp(k, Interpolation::Delaunay), unpruned(k));
            assert!(pruned.grid.items.len() < full.grid.items.len(), "set {k}");
            for i in 0..=400 {
                for j in 0..360 {
                    let th = 90.0 * i as f32 / 400.0;
                    let p = dir(th, j as f32 + 0.37 * i as f32);
                    let (a, b) = (pruned.weights(p), legacy_weights(&full, p));
                    let bits = |w: Weights3| w.map(|(i, x)| (i, x.to_bits()));
                    assert_eq!(bits(a), bits(b), "set {k}, θ {th}, φ {j}");
                }
            }
        }
    }

    /// The lookup as it was before the grid's shortcuts: every candidate of the unpruned cell in
    /// order, each through `inside`, else the rim edges of the rim grid's list, the best by the
    /// same key as `rim_weights`.
    fn legacy_weights(full: &DirectionInterpolator, p: Vec3) -> Weights3 {
        full.grid
            .candidates(p)
            .iter()
            .find_map(|&ti| inside(&full.tris[ti as usize], p))
            .unwrap_or_else(|| {
                let mut best = (f32::NEG_INFINITY, [(0u32, 1.0f32), (0, 0.0), (0, 0.0)]);
                for &i in full.rim_grid.candidates(p) {
                    let (score, w, interior) = rim_projection(&full.rim[i as usize], p);
                    let key = if interior { score + RIM_TIE } else { score };
                    if key > best.0 {
                        best = (key, w);
                    }
                }
                finish(best.1)
            })
    }

    proptest! {
        /// The lookup (the small table's candidates, then the pruned list) gives the legacy
        /// lookup's weights to the bit on fresh random directions: anywhere, beyond the outer
        /// ring (the rim) and on the horizon itself. A guard for changes to the grid.
        #[test]
        fn lookup_equals_legacy_to_the_bit(
            k in 0usize..3,
            th in prop_oneof![0.0f32..90.0, 70.0f32..90.0, Just(90.0f32)],
            ph in 0.0f32..360.0,
        ) {
            static FULL: std::sync::OnceLock<Vec<DirectionInterpolator>> = std::sync::OnceLock::new();
            let full = &FULL.get_or_init(|| (0..sets().len()).map(unpruned).collect())[k];
            let p = dir(th, ph);
            let bits = |w: Weights3| w.map(|(i, x)| (i, x.to_bits()));
            let it = interp(k, Interpolation::Delaunay);
            prop_assert_eq!(bits(it.weights(p)), bits(legacy_weights(full, p)));
        }
    }

    proptest! {
        /// The grid cell through i32 is the cell the usize casts gave, for any coordinates
        /// (beyond the disc, infinite and NaN included).
        #[test]
        fn grid_cell_as_through_usize(
            x in prop_oneof![-2.0f32..2.0, any::<f32>()],
            y in prop_oneof![-2.0f32..2.0, any::<f32>()],
        ) {
            let g = &interp(0, Interpolation::Delaunay).grid;
            let p = Vec3::new(x, y, 0.5);
            let f = g.n as f32 * 0.5;
            let cx = (((p.x + 1.0) * f) as usize).min(g.n - 1);
            let cy = (((p.y + 1.0) * f) as usize).min(g.n - 1);
            prop_assert_eq!(g.cell(p), cy * g.n + cx);
        }

        #[test]
        fn weights_nonnegative_sum_to_one(th in 0.0f32..90.0, ph in 0.0f32..360.0, k in 0usize..3, near in any::<bool>()) {
            let set = &sets()[k];
            let mode = if near { Interpolation::Nearest3 } else { Interpolation::Delaunay };
            let it = interp(k, mode);
            let w = it.weights(dir(th, ph));
            let s: f32 = w.iter().map(|x| x.1).sum();
            prop_assert!((s - 1.0).abs() < 1e-5);
            prop_assert!(w.iter().all(|x| x.1 >= 0.0 && (x.0 as usize) < set.len()));
        }

        #[test]
        fn measured_direction_returns_itself(k in 0usize..3, pick in any::<prop::sample::Index>(), near in any::<bool>()) {
            let set = &sets()[k];
            let mode = if near { Interpolation::Nearest3 } else { Interpolation::Delaunay };
            let it = interp(k, mode);
            let i = pick.index(set.len());
            let (t, p) = set.angles_deg()[i];
            // Through the angle conversion, as a renderer would produce it.
            let w = it.weights(dir(t, p));
            prop_assert_eq!(w[0], (i as u32, 1.0));
            prop_assert_eq!(w[1].1, 0.0);
            prop_assert_eq!(w[2].1, 0.0);
        }

        #[test]
        fn delaunay_weights_are_continuous(th in 0.0f32..89.0, ph in 0.0f32..360.0, dth in -1.0f32..1.0, dph in -1.0f32..1.0, k in 0usize..3) {
            let set = &sets()[k];
            let it = interp(k, Interpolation::Delaunay);
            let eps = 1e-3; // degrees
            let a = dense(&it.weights(dir(th, ph)), set.len());
            let b = dense(&it.weights(dir((th + dth * eps).max(0.0), ph + dph * eps)), set.len());
            let jump: f32 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
            // Lipschitz: a 1e-3° move changes weights by far less than the 1/(triangle size) bound allows.
            prop_assert!(jump < 2e-3, "jump {} at θ={} φ={}", jump, th, ph);
        }

        #[test]
        fn grid_agrees_with_scan(th in 0.0f32..90.0, ph in 0.0f32..360.0, k in 0usize..3) {
            let set = &sets()[k];
            let it = interp(k, Interpolation::Delaunay);
            let p = dir(th, ph);
            let a = dense(&it.weights(p), set.len());
            let b = dense(&it.weights_scan(p), set.len());
            let d: f32 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
            prop_assert!(d < 1e-4);
        }

        #[test]
        fn nearest3_picks_the_three_closest(th in 0.0f32..90.0, ph in 0.0f32..360.0) {
            let set = DirectionSet::bonn();
            let it = interp(0, Interpolation::Nearest3);
            let p = dir(th, ph);
            let w = it.weights(p);
            let mut all: Vec<f32> = set.directions().iter().map(|d| d.dot(p)).collect();
            all.sort_by(|a, b| b.total_cmp(a));
            let got: Vec<f32> = w.iter().map(|x| set.directions()[x.0 as usize].dot(p)).collect();
            for g in got {
                prop_assert!(g >= all[2] - 1e-6);
            }
        }
    }

    proptest! {
        #[test]
        fn rim_grid_finds_the_nearest_edge(th in 60.0f32..90.0, ph in 0.0f32..360.0, k in 0usize..3) {
            let it = interp(k, Interpolation::Delaunay);
            let p = dir(th, ph);
            let best = it.rim.iter().map(|r| rim_projection(r, p).0).fold(f32::NEG_INFINITY, f32::max);
            let got = it.rim_grid.candidates(p).iter().map(|&i| rim_projection(&it.rim[i as usize], p).0).fold(f32::NEG_INFINITY, f32::max);
            prop_assert!(got >= best - 1e-6);
        }
    }

    #[test]
    fn rim_projection_beyond_outer_ring_matches_the_edge() {
        let set = DirectionSet::bonn();
        let it = DirectionInterpolator::new(&set, Interpolation::Delaunay);
        // Halfway in azimuth between two rim directions (75°, 0°) and (75°, 15°), below the ring.
        let w = it.weights(dir(85.0, 7.5));
        let a = set.index_of(75.0, 0.0).unwrap() as u32;
        let b = set.index_of(75.0, 15.0).unwrap() as u32;
        let d = dense(&w, set.len());
        assert!(
            (d[a as usize] - 0.5).abs() < 1e-3 && (d[b as usize] - 0.5).abs() < 1e-3,
            "{w:?}"
        );
        // Straight below a rim direction: that direction alone.
        let w = it.weights(dir(89.0, 30.0));
        assert_eq!(w[0], (set.index_of(75.0, 30.0).unwrap() as u32, 1.0));
    }

    /// Found by `delaunay_weights_are_continuous`: beside a rim vertex, an edge's interior
    /// projection and the neighbouring edge's vertex clamp tied in f32 and the weights jumped.
    #[test]
    fn rim_weights_are_continuous_beside_a_rim_vertex() {
        let set = DirectionSet::bonn();
        let it = interp(0, Interpolation::Delaunay);
        let mut worst = 0.0f32;
        for a in 0..200 {
            for b in 0..200 {
                let (th, ph) = (84.0 + a as f32 * 1e-3, 359.57 + b as f32 * 1e-3);
                let x = dense(&it.weights(dir(th, ph)), set.len());
                for (dt, dp) in [(5e-4, 0.0), (0.0, 5e-4)] {
                    let y = dense(&it.weights(dir(th + dt, ph + dp)), set.len());
                    worst = worst.max(x.iter().zip(&y).map(|(p, q)| (p - q).abs()).sum());
                }
            }
        }
        // A 5e-4° step along a 15° rim edge moves its weights by ~1e-4.
        assert!(worst < 5e-4, "jump {worst}");
    }

    #[test]
    fn single_direction_set() {
        let set = DirectionSet::from_degrees([(0.0, 0.0)]);
        let it = DirectionInterpolator::new(&set, Interpolation::Delaunay);
        assert_eq!(it.weights(dir(40.0, 100.0)), [(0, 1.0), (0, 0.0), (0, 0.0)]);
    }

    #[test]
    fn combine_makes_products() {
        let l = [(1, 0.5), (2, 0.5), (3, 0.0)];
        let v = [(4, 0.25), (5, 0.75), (6, 0.0)];
        let (c, n) = combine(&l, &v);
        assert_eq!(n, 4);
        let s: f32 = c[..n].iter().map(|x| x.2).sum();
        assert!((s - 1.0).abs() < 1e-6);
        assert_eq!(c[1], (1, 5, 0.375));
    }
}
