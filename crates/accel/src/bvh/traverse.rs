//! BVH traversal: front to back by the sign of the ray direction on each node's split
//! axis, with an explicit stack, shrinking t_max at every hit (pbrt-v4 §7.3.5).

use super::Bvh;
use crate::counters::Counter;
use crate::packed::{any_in, closest_in};
use crate::primitive::{Hit, RayQuery};
use whitted_geom::Ray;

/// Deep enough for any tree the builder makes: it stops splitting at depth 64, and a
/// path of depth d leaves at most d nodes on the stack.
const STACK: usize = super::MAX_DEPTH + 1;

impl Bvh {
    pub(crate) fn closest<C: Counter>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if !ray.is_valid() || self.nodes.is_empty() {
            return None;
        }
        let q = RayQuery::new(ray, self.test);
        let mut t_max = ray.t_max;
        let mut best = None;
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut index = 0u32;
        loop {
            let node = &self.nodes[index as usize];
            c.node();
            if q.boxes.entry(&node.bounds, t_max) < f32::INFINITY {
                if node.is_leaf() {
                    let first = node.offset() as usize;
                    closest_in(
                        &self.prims[first..first + node.count() as usize],
                        &q,
                        &mut t_max,
                        &mut best,
                        c,
                    );
                } else {
                    // Visit first the child on the side the ray comes from.
                    let (near, far) = if q.boxes.dir_is_neg[node.axis()] == 1 {
                        (node.offset(), index + 1)
                    } else {
                        (index + 1, node.offset())
                    };
                    stack[sp] = far;
                    sp += 1;
                    index = near;
                    continue;
                }
            }
            if sp == 0 {
                return best;
            }
            sp -= 1;
            index = stack[sp];
        }
    }

    pub(crate) fn any<C: Counter>(&self, ray: &Ray, c: &mut C) -> bool {
        if !ray.is_valid() || self.nodes.is_empty() {
            return false;
        }
        let q = RayQuery::new(ray, self.test);
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut index = 0u32;
        loop {
            let node = &self.nodes[index as usize];
            c.node();
            if q.boxes.entry(&node.bounds, ray.t_max) < f32::INFINITY {
                if node.is_leaf() {
                    let first = node.offset() as usize;
                    if any_in(&self.prims[first..first + node.count() as usize], &q, ray.t_max, c) {
                        return true;
                    }
                } else {
                    let (near, far) = if q.boxes.dir_is_neg[node.axis()] == 1 {
                        (node.offset(), index + 1)
                    } else {
                        (index + 1, node.offset())
                    };
                    stack[sp] = far;
                    sp += 1;
                    index = near;
                    continue;
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            index = stack[sp];
        }
    }
}
