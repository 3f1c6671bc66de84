//! The obvhs CWBVH (f32, 8-wide, compressed) used as a conservative
//! candidate filter in front of the exact f64 tests.
//!
//! f32 safety: coordinates are taken relative to the scene centre and
//! scaled by a power of two near 1 / scene size, every primitive box is
//! enlarged by `margin` (1e-5 of the scene size, far above the f32 rounding
//! of the traversal), rays are clipped in f64 to the scene box and
//! restarted just outside it with a unit direction, and every f32 `tmax` is
//! enlarged. obvhs clamps node entry to t ≥ 1e-4 (absolute, in the scaled
//! frame), so the f32 ray starts `back` before the first parameter of
//! interest.
//!
//! The scaling is what keeps obvhs's builder sound at any scene size: it
//! computes box surface areas in f32, which overflow to infinity once the
//! scene spans about 1e20 (a polygon placed at x = 1e30 beside a unit box
//! made `bvh2_to_cwbvh` index out of bounds, found by the `script_api`
//! fuzz target), and underflow to zero for scenes smaller than about 1e-19.
//!
//! Build pitfall (CRATES.md): obvhs's Morton codes wrap for centres on the
//! maximum face of the build bounds, which every wall of a closed room has.
//! Two padding boxes outside the scene box keep all real centres strictly
//! inside.

use glam::{UVec2, Vec3A};
use obvhs::aabb::Aabb as Aabb32;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::cwbvh::node::{CwBvhNode, extract_byte64};
use obvhs::ploc::PlocBuilder;
use obvhs::ray::Ray;
use obvhs::{BvhBuildParams, traverse};

use crate::geom::{Aabb, DVec3};

/// The f32 tree plus the frame its coordinates live in.
#[derive(Clone, Debug)]
pub(crate) struct Bvh {
    pub tree: CwBvh,
    /// Origin of the f32 coordinates.
    pub center: DVec3,
    /// Box enlargement (absolute, world units).
    pub margin: f64,
    /// f32 coordinates are (world − `center`) · `scale`; a power of two, so
    /// the scaling itself rounds nothing.
    pub scale: f64,
    /// Scene box enlarged by a few margins, f64 world coordinates.
    pub lo: DVec3,
    pub hi: DVec3,
}

/// An f32 ray and the affine map from f64 ray parameters to its parameter.
pub(crate) struct Ray32 {
    pub ray: Ray,
    /// The f32 ray starts `back` (a scaled-frame distance) before f64
    /// parameter `t0` and runs along the unit direction, so
    /// t32(t) = (t − t0)·len + back, `len` being |dir| · [`Bvh::scale`].
    pub t0: f64,
    pub len: f64,
    pub back: f64,
}

impl Ray32 {
    /// The (enlarged) f32 parameter of f64 parameter `t`.
    #[inline]
    pub fn to_f32(&self, t: f64) -> f32 {
        (((t - self.t0) * self.len + self.back) * (1.0 + 1e-5) + self.back) as f32
    }
}

impl Bvh {
    /// Builds over `boxes` (f64 world boxes, one per primitive); returns the
    /// tree whose leaves index `0..boxes.len() + 2` (the last two are padding).
    pub fn build(boxes: &[Aabb], scene: Aabb, size: f64) -> Bvh {
        let center = (scene.min + scene.max) * 0.5;
        let margin = 1e-5 * size;
        let scale = frame_scale(size);
        let to32 = |b: &Aabb| {
            Aabb32::new(
                ((b.min - center - margin) * scale).as_vec3a(),
                ((b.max - center + margin) * scale).as_vec3a(),
            )
        };
        let mut aabbs: Vec<Aabb32> = boxes.iter().map(to32).collect();
        let pad = 0.01 * size + 4.0 * margin;
        let p_lo = scene.min - pad;
        let p_hi = scene.max + pad;
        aabbs.push(to32(&Aabb {
            min: p_lo,
            max: p_lo,
        }));
        aabbs.push(to32(&Aabb {
            min: p_hi,
            max: p_hi,
        }));

        let params = BvhBuildParams::medium_build();
        let mut bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
            params.ploc_search_distance,
            &aabbs,
            (0..aabbs.len() as u32).collect(),
            params.sort_precision,
            params.search_depth_threshold,
        );
        ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
        let tree = bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false);
        let grow = 4.0 * margin;
        Bvh {
            tree,
            center,
            margin,
            scale,
            lo: scene.min - grow,
            hi: scene.max + grow,
        }
    }

    /// The f32 ray covering parameters (t_min, t_max) of `origin + t·dir`,
    /// or `None` when that part of the ray misses the scene box.
    pub fn ray(&self, origin: DVec3, dir: DVec3, t_min: f64, t_max: f64) -> Option<Ray32> {
        if !origin.is_finite() || !dir.is_finite() {
            return None;
        }
        let len = dir.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let (mut t_lo, mut t_hi) = (t_min, t_max);
        for ax in 0..3 {
            let (o, d) = (origin[ax], dir[ax]);
            if d == 0.0 {
                if o < self.lo[ax] || o > self.hi[ax] {
                    return None;
                }
                continue;
            }
            let ta = (self.lo[ax] - o) / d;
            let tb = (self.hi[ax] - o) / d;
            t_lo = t_lo.max(ta.min(tb));
            t_hi = t_hi.min(ta.max(tb));
        }
        if t_lo.is_nan() || t_hi.is_nan() || t_lo > t_hi {
            return None;
        }
        let unit = dir / len;
        let s = self.scale;
        // `back` and the f32 parameters are scaled-frame distances.
        let back = 2e-4 + 2.0 * self.margin * s;
        let start = (origin + dir * t_lo - self.center) * s - unit * back;
        let len = len * s;
        let span = (t_hi - t_lo) * len;
        let tmax = ((span + back) * (1.0 + 1e-5) + back) as f32;
        Some(Ray32 {
            // `+ 0.0` turns −0.0 into +0.0: obvhs picks the near slab by
            // `direction < 0` but inverts −0.0 to −1/ε, which would swap the
            // slabs and miss every box (axis-aligned rays like −y).
            ray: Ray::new(start.as_vec3a(), unit.as_vec3a() + Vec3A::ZERO, 0.0, tmax),
            t0: t_lo,
            len,
            back,
        })
    }

    /// Calls `visit(k)` for each leaf primitive index whose box may meet
    /// the world box `[min, max]` and pass `keep` (a test on f64 world
    /// child boxes, already enlarged). Stops when `visit` returns false.
    pub fn boxes(&self, keep: impl Fn(DVec3, DVec3) -> bool, mut visit: impl FnMut(usize) -> bool) {
        if self.tree.nodes.is_empty() {
            return;
        }
        let mut state = self.tree.new_traversal(Vec3A::ONE);
        let mut node: &CwBvhNode;
        let center = self.center;
        let m = self.margin;
        let inv = 1.0 / self.scale;
        let child_keep = |b: &Aabb32| {
            let min = b.min.as_dvec3() * inv + center - m;
            let max = b.max.as_dvec3() * inv + center + m;
            keep(min, max)
        };
        traverse!(
            self.tree,
            node,
            state,
            child_mask(node, state.oct_inv4, &child_keep),
            {
                if !visit(state.primitive_id as usize) {
                    // The macro's `break` only leaves the loop over this
                    // leaf's primitives; emptying the pending groups and
                    // the stack ends the traversal itself.
                    state.current_group = UVec2::ZERO;
                    state.stack.clear();
                    break;
                }
            }
        );
    }

    /// Approximate heap size in bytes.
    pub fn bytes(&self) -> usize {
        self.tree.nodes.len() * std::mem::size_of::<CwBvhNode>()
            + self.tree.primitive_indices.len() * 4
    }
}

/// The power of two nearest 1 / `size` (1 for a size that is zero or not
/// finite): it brings the scene to about unit size in the f32 frame.
fn frame_scale(size: f64) -> f64 {
    if !(size > 0.0 && size.is_finite()) {
        return 1.0;
    }
    let e = (-size.log2().round()).clamp(-1000.0, 1000.0) as i32;
    2f64.powi(e)
}

/// The traversal hit mask of the children of `node` that pass `keep`.
#[inline]
fn child_mask(node: &CwBvhNode, oct_inv4: u32, keep: &impl Fn(&Aabb32) -> bool) -> u32 {
    let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
    let mut mask = 0;
    for c in 0..8 {
        if node.is_child_empty(c) {
            continue;
        }
        if keep(&node.child_aabb(c)) {
            mask |= extract_byte64(child_bits8, c) << extract_byte64(bit_index8, c);
        }
    }
    mask
}
