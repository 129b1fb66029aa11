//! A BVH that follows moving triangles: the binary BVH an [`Accel`] was converted from is kept, so
//! that after a pose moves the vertices its boxes can be refitted bottom-up and converted again —
//! skipping the PLOC build and the reinsertion pass a rebuild repeats. The tree keeps the rest
//! pose's topology, so large motions make traversal slower than a fresh build would (the bench
//! `animation` in the cli crate measures both).

use crate::accel::Accel;
use glam::{Vec3, Vec3A};
use obvhs::{
    BvhBuildParams, aabb::Aabb, bvh2::Bvh2, bvh2::reinsertion::ReinsertionOptimizer,
    cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh, ploc::PlocBuilder, triangle::Triangle as ObTriangle,
};

/// The binary BVH behind an [`Accel`], for refitting.
pub struct RefitAccel {
    bvh2: Option<Bvh2>,
    count: usize,
}

impl std::fmt::Debug for RefitAccel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RefitAccel")
            .field("triangles", &self.count)
            .finish()
    }
}

fn params() -> BvhBuildParams {
    BvhBuildParams::medium_build()
}

fn ob_triangles(triangles: &[[Vec3; 3]]) -> Vec<ObTriangle> {
    triangles
        .iter()
        .map(|t| ObTriangle {
            v0: Vec3A::from(t[0]),
            v1: Vec3A::from(t[1]),
            v2: Vec3A::from(t[2]),
        })
        .collect()
}

fn scene_triangles(scene: &crate::scene::Scene) -> Vec<[Vec3; 3]> {
    scene
        .triangles
        .iter()
        .map(|t| t.v.map(|i| scene.vertices[i as usize].p))
        .collect()
}

impl RefitAccel {
    /// Builds the BVH as [`Accel::build`] does (PLOC, reinsertion, conversion to CWBVH), keeping
    /// the binary tree.
    pub fn build(triangles: &[[Vec3; 3]]) -> (RefitAccel, Accel) {
        let ob = ob_triangles(triangles);
        if ob.is_empty() {
            return (
                RefitAccel {
                    bvh2: None,
                    count: 0,
                },
                Accel::build(&[]),
            );
        }
        let p = params();
        let mut bvh2 = PlocBuilder::with_capacity(ob.len()).build(
            p.ploc_search_distance,
            &ob,
            (0..ob.len() as u32).collect::<Vec<_>>(),
            p.sort_precision,
            p.search_depth_threshold,
        );
        ReinsertionOptimizer::default().run(&mut bvh2, p.reinsertion_batch_ratio, None);
        let cw = bvh2_to_cwbvh(&bvh2, p.max_prims_per_leaf.clamp(1, 3), true, false);
        let accel = Accel::from_cwbvh(cw, &ob);
        (
            RefitAccel {
                bvh2: Some(bvh2),
                count: ob.len(),
            },
            accel,
        )
    }

    /// [`Self::build`] over a scene's triangles.
    pub fn from_scene(scene: &crate::scene::Scene) -> (RefitAccel, Accel) {
        RefitAccel::build(&scene_triangles(scene))
    }

    /// The BVH over `triangles` (the same triangles, in the same order, as built, moved):
    /// leaf boxes recomputed, inner boxes refitted, converted to CWBVH again. A different triangle
    /// count builds anew.
    pub fn refit(&mut self, triangles: &[[Vec3; 3]]) -> Accel {
        let ob = ob_triangles(triangles);
        let Some(bvh2) = self.bvh2.as_mut().filter(|_| ob.len() == self.count) else {
            let (fresh, accel) = RefitAccel::build(triangles);
            *self = fresh;
            return accel;
        };
        for node in bvh2.nodes.iter_mut() {
            if node.is_leaf() {
                let first = node.first_index as usize;
                let mut aabb = Aabb::empty();
                for &k in &bvh2.primitive_indices[first..first + node.prim_count as usize] {
                    aabb = aabb.union(&ob[k as usize].aabb());
                }
                node.set_aabb(aabb);
            }
        }
        bvh2.refit_all();
        let cw = bvh2_to_cwbvh(bvh2, params().max_prims_per_leaf.clamp(1, 3), true, false);
        Accel::from_cwbvh(cw, &ob)
    }

    /// [`Self::refit`] over a scene's triangles.
    pub fn refit_scene(&mut self, scene: &crate::scene::Scene) -> Accel {
        self.refit(&scene_triangles(scene))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use glam::{Mat4, Quat};

    /// After moving every triangle, the refitted BVH finds exactly the hits a fresh build finds.
    #[test]
    fn a_refitted_bvh_hits_what_a_rebuilt_one_hits() {
        let mut s = Sampler::new(5, 0, 0);
        let mut r3 = || Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE;
        let tris: Vec<[Vec3; 3]> = (0..400)
            .map(|_| {
                let c = r3();
                [c + r3() * 0.2, c + r3() * 0.2, c + r3() * 0.2]
            })
            .collect();
        let (mut refit, _) = RefitAccel::build(&tris);
        // Half the triangles move rigidly, the rest stay.
        let m =
            Mat4::from_rotation_translation(Quat::from_rotation_y(0.7), Vec3::new(0.5, -0.3, 0.2));
        let moved: Vec<[Vec3; 3]> = tris
            .iter()
            .enumerate()
            .map(|(i, t)| {
                if i % 2 == 0 {
                    t.map(|p| m.transform_point3(p))
                } else {
                    *t
                }
            })
            .collect();
        let a = refit.refit(&moved);
        let b = Accel::build(&moved);
        let mut hits = 0;
        for _ in 0..3000 {
            let o = r3() * 2.0;
            let d = r3().normalize();
            let (ha, hb) = (
                a.closest(o, d, 0.0, f32::INFINITY),
                b.closest(o, d, 0.0, f32::INFINITY),
            );
            assert_eq!(ha.map(|h| (h.triangle, h.t)), hb.map(|h| (h.triangle, h.t)));
            assert_eq!(a.occluded(o, d, 0.0, 1.0), b.occluded(o, d, 0.0, 1.0));
            hits += ha.is_some() as usize;
        }
        assert!(hits > 200, "{hits}");
        // A different triangle count builds anew.
        let c = refit.refit(&moved[..10]);
        assert_eq!(c.len(), 10);
    }
}
