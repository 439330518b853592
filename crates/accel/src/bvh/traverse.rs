//! BVH traversal: front to back by the sign of the ray direction on each node's split
//! axis (pbrt-v4 §7.3.5), with an explicit stack, shrinking t_max at every hit.
//!
//! Both children's boxes are tested at their parent, so the two box loads overlap in
//! memory and a child the ray misses is never pushed or fetched again; the stack keeps
//! each pushed child's entry distance, so a child beyond a hit found meanwhile is skipped
//! when popped.

use super::{Bvh, BvhLayout, block, wide};
use crate::counters::Counter;
use crate::packed::{any_in, closest_in};
use crate::primitive::{Hit, RayQuery};
use crate::stack::Stack;
use whitted_geom::Ray;

/// Deep enough for any tree the builder makes: it stops splitting at depth 64, and a
/// path of depth d leaves at most d nodes on the stack.
const STACK: usize = super::MAX_DEPTH + 1;

/// How a leaf's primitives are tested: returns true to stop the walk.
trait LeafVisitor<C: Counter> {
    fn leaf(&mut self, bvh: &Bvh, first: usize, count: usize, q: &RayQuery, c: &mut C) -> bool;
    fn t_max(&self) -> f32;
}

struct Closest {
    best: Option<Hit>,
    t_max: f32,
}

impl<C: Counter> LeafVisitor<C> for Closest {
    #[inline(always)]
    fn leaf(&mut self, bvh: &Bvh, first: usize, count: usize, q: &RayQuery, c: &mut C) -> bool {
        closest_in(&bvh.prims[first..first + count], q, &mut self.t_max, &mut self.best, c);
        false
    }
    #[inline(always)]
    fn t_max(&self) -> f32 {
        self.t_max
    }
}

struct Any {
    t_max: f32,
}

impl<C: Counter> LeafVisitor<C> for Any {
    #[inline(always)]
    fn leaf(&mut self, bvh: &Bvh, first: usize, count: usize, q: &RayQuery, c: &mut C) -> bool {
        any_in(&bvh.prims[first..first + count], q, self.t_max, c)
    }
    #[inline(always)]
    fn t_max(&self) -> f32 {
        self.t_max
    }
}

impl Bvh {
    /// The walk shared by both queries; returns whether the visitor stopped it.
    #[inline(always)]
    fn walk<C: Counter, V: LeafVisitor<C>>(&self, q: &RayQuery, v: &mut V, c: &mut C) -> bool {
        let Some(root) = self.nodes.first() else { return false };
        c.node();
        if q.boxes.entry(&root.bounds, v.t_max()) == f32::INFINITY {
            return false;
        }
        let mut stack: Stack<(u32, f32), STACK> = Stack::new();
        let mut index = 0usize;
        loop {
            let node = &self.nodes[index];
            if node.is_leaf() {
                if v.leaf(self, node.offset() as usize, node.count() as usize, q, c) {
                    return true;
                }
            } else {
                let (left, right) = (index + 1, node.offset() as usize);
                let t_max = v.t_max();
                let t_left = q.boxes.entry(&self.nodes[left].bounds, t_max);
                let t_right = q.boxes.entry(&self.nodes[right].bounds, t_max);
                let (hit_left, hit_right) = (t_left < f32::INFINITY, t_right < f32::INFINITY);
                if hit_left && hit_right {
                    // The child on the side the ray comes from first.
                    let (near, far, t_far) = if q.boxes.dir_is_neg[node.axis()] == 1 {
                        (right, left, t_left)
                    } else {
                        (left, right, t_right)
                    };
                    stack.push((far as u32, t_far));
                    index = near;
                    c.node();
                    continue;
                } else if hit_left || hit_right {
                    index = if hit_left { left } else { right };
                    c.node();
                    continue;
                }
            }
            // Pop the next child still in front of the closest hit so far.
            loop {
                let Some((next, t_entry)) = stack.pop() else { return false };
                if t_entry <= v.t_max() {
                    index = next as usize;
                    c.node();
                    break;
                }
            }
        }
    }

    pub(crate) fn closest<C: Counter>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        match self.params.layout {
            BvhLayout::Wide8 => {
                // The 8-wide walks check and prepare the ray themselves.
                let mut v = block::Closest { best: None, t_max: ray.t_max };
                self.kernel.walk::<C, _, true, true>(&self.wide8, &self.blocks, ray, self.test, &mut v, c);
                v.best
            }
            BvhLayout::Wide4 | BvhLayout::Binary => self.closest_narrow(ray, c),
        }
    }

    pub(crate) fn any<C: Counter>(&self, ray: &Ray, c: &mut C) -> bool {
        match self.params.layout {
            BvhLayout::Wide8 => {
                let mut v = block::Any { t_max: ray.t_max, found: false };
                let (nodes, blocks) = (&self.wide8, &self.blocks);
                if near_first(ray) {
                    self.kernel.walk::<C, _, false, true>(nodes, blocks, ray, self.test, &mut v, c);
                } else {
                    self.kernel.walk::<C, _, false, false>(nodes, blocks, ray, self.test, &mut v, c);
                }
                v.found
            }
            BvhLayout::Wide4 | BvhLayout::Binary => self.any_narrow(ray, c),
        }
    }

    /// The closest hit of each ray into `out`: the 8-wide layout walks the rays as a
    /// batch (two in flight where the CPU has AVX2), the others one by one.
    pub(crate) fn closest_many<C: Counter>(&self, rays: &[Ray], out: &mut [Option<Hit>], c: &mut C) {
        debug_assert_eq!(rays.len(), out.len());
        if self.params.layout != BvhLayout::Wide8 {
            for (r, o) in rays.iter().zip(out) {
                *o = self.closest_narrow(r, c);
            }
            return;
        }
        let make = |r: &Ray| block::Closest { best: None, t_max: r.t_max };
        let done = |i: usize, v: &block::Closest| {
            if let Some(o) = out.get_mut(i) {
                *o = v.best;
            }
        };
        self.kernel.batch::<C, _, true, true>(&self.wide8, &self.blocks, rays, self.test, make, done, c);
    }

    /// Whether each ray hits anything, into `out`, as [`Bvh::closest_many`].
    pub(crate) fn any_many<C: Counter>(&self, rays: &[Ray], out: &mut [bool], c: &mut C) {
        debug_assert_eq!(rays.len(), out.len());
        if self.params.layout != BvhLayout::Wide8 {
            for (r, o) in rays.iter().zip(out) {
                *o = self.any_narrow(r, c);
            }
            return;
        }
        let make = |r: &Ray| block::Any { t_max: r.t_max, found: false };
        let done = |i: usize, v: &block::Any| {
            if let Some(o) = out.get_mut(i) {
                *o = v.found;
            }
        };
        // One order for the batch (a choice per ray at every node cost the shadow rays 1.5
        // to 3 %): near first only if every ray wants it.
        let (nodes, blocks) = (&self.wide8, &self.blocks);
        if rays.iter().all(near_first) {
            self.kernel.batch::<C, _, false, true>(nodes, blocks, rays, self.test, make, done, c);
        } else {
            self.kernel.batch::<C, _, false, false>(nodes, blocks, rays, self.test, make, done, c);
        }
    }

    /// The closest hit in the binary or 4-wide layout. Out of line: inlined, its stack
    /// (4 KiB, probed) and saved registers were paid by every 8-wide query too.
    #[inline(never)]
    fn closest_narrow<C: Counter>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if !ray.is_valid() {
            return None;
        }
        let q = RayQuery::new(ray, self.test);
        if self.params.layout == BvhLayout::Wide4 {
            let mut v = block::Closest { best: None, t_max: ray.t_max };
            wide::walk(&self.wide, &self.blocks, &q, &mut v, c);
            v.best
        } else {
            let mut v = Closest { best: None, t_max: ray.t_max };
            self.walk(&q, &mut v, c);
            v.best
        }
    }

    /// Whether anything is hit, in the binary or 4-wide layout (out of line, as above).
    #[inline(never)]
    fn any_narrow<C: Counter>(&self, ray: &Ray, c: &mut C) -> bool {
        if !ray.is_valid() {
            return false;
        }
        let q = RayQuery::new(ray, self.test);
        if self.params.layout == BvhLayout::Wide4 {
            let mut v = block::Any { t_max: ray.t_max, found: false };
            wide::walk(&self.wide, &self.blocks, &q, &mut v, c);
            v.found
        } else {
            self.walk(&q, &mut Any { t_max: ray.t_max }, c)
        }
    }
}

/// Whether the 8-wide any-hit walk takes `ray`'s children near to far (by the node's order
/// for the ray's octant, as the closest-hit walk does) rather than in slot order. A ray
/// without an end (t_max = ∞: the visibility of a direction, a point-in-mesh test, a
/// camera ray) nearly always hits something in a closed scene, and near first finds a hit
/// in fewer nodes: on the bunny's primary and incoherent rays 2.4 → 2.2 and 4.8 → 4.4
/// nodes and 2.0 → 1.8 and 5.6 → 5.2 primitives a ray, +5 % and +7 % Mrays/s (six
/// alternating timed runs; the dragon's primary rays +2 to +3 %, its incoherent within
/// noise). A ray with an end, a shadow ray toward a light, mostly reaches it: then every
/// node it crosses is visited in any order, and slot order with the two-children step
/// (`wide8_x86.rs`) is the cheaper walk.
#[inline(always)]
fn near_first(ray: &Ray) -> bool {
    ray.t_max == f32::INFINITY
}
