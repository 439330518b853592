//! 3D-DDA through the grid (Amanatides & Woo 1987, "A Fast Voxel Traversal Algorithm for
//! Ray Tracing", §3): from the cell where the ray enters the grid, step to whichever
//! neighbour's boundary the ray reaches first.

use super::{Grid, Layout};
use crate::counters::Counter;
use crate::packed::{any_in, closest_in};
use crate::primitive::{Hit, RayQuery};
use whitted_geom::Ray;

impl Grid {
    /// Calls `cell(prims, t_exit)` for every cell the ray crosses, in order, until it
    /// returns true or the ray leaves the grid or its interval.
    #[inline(always)]
    fn walk<C: Counter>(&self, q: &RayQuery, c: &mut C, mut cell: impl FnMut(&[u32], f32, &mut C) -> bool) {
        let Some(span) = q.boxes.hit_interval(&self.bounds, q.ray.t_max) else { return };
        let (o, d, inv) = (q.ray.origin, q.ray.dir, q.boxes.inv_dir);
        let layout = Layout { min: self.bounds.min, cell_size: self.cell_size, res: self.resolution };
        // The entry cell (clamped: rounding may put the entry point a hair outside).
        let entry = o + d * span.lo;
        let mut xyz = [layout.coord(entry.x, 0), layout.coord(entry.y, 1), layout.coord(entry.z, 2)];
        let mut step = [0i32; 3];
        let mut t_next = [f32::INFINITY; 3];
        for a in 0..3 {
            if d[a] > 0.0 {
                step[a] = 1;
            } else if d[a] < 0.0 {
                step[a] = -1;
            }
        }
        // The t at which the ray crosses the next boundary along `a` from cell `i`.
        let boundary = |a: usize, i: u32, s: i32| {
            let plane = if s > 0 { i + 1 } else { i };
            (layout.min[a] + plane as f32 * layout.cell_size[a] - o[a]) * inv[a]
        };
        for a in 0..3 {
            if step[a] != 0 {
                t_next[a] = boundary(a, xyz[a], step[a]);
            }
        }
        let [rx, ry, rz] = self.resolution;
        loop {
            c.node();
            let index = layout.index(xyz[0], xyz[1], xyz[2]);
            let (lo, hi) = (self.offsets[index] as usize, self.offsets[index + 1] as usize);
            // The axis whose boundary comes first, and where this cell ends along the ray.
            let a = if t_next[0] <= t_next[1] && t_next[0] <= t_next[2] {
                0
            } else if t_next[1] <= t_next[2] {
                1
            } else {
                2
            };
            let t_exit = t_next[a].min(span.hi);
            if hi > lo && cell(&self.cell_prims[lo..hi], t_exit, c) {
                return;
            }
            if t_next[a].is_nan() || t_next[a] > span.hi {
                return;
            }
            let next = xyz[a] as i64 + i64::from(step[a]);
            let limit = [rx, ry, rz][a] as i64;
            if next < 0 || next >= limit {
                return;
            }
            xyz[a] = next as u32;
            t_next[a] = boundary(a, xyz[a], step[a]);
        }
    }

    pub(crate) fn closest<C: Counter>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if !ray.is_valid() || self.prims.is_empty() {
            return None;
        }
        let q = RayQuery::new(ray, self.test);
        let mut best: Option<Hit> = None;
        let mut t_best = ray.t_max;
        self.walk(&q, c, |ids, t_exit, c| {
            closest_in(ids.iter().map(|&i| &self.prims[i as usize]), &q, &mut t_best, &mut best, c);
            // A hit before this cell's exit is the closest: later cells are all farther. A
            // hit beyond it (a primitive reaching into later cells) is kept, but the walk goes
            // on. The margin keeps rounding in the two t's from ending the walk a cell early.
            best.is_some_and(|h| h.t < t_exit - 1e-6 * t_exit.abs())
        });
        best
    }

    pub(crate) fn any<C: Counter>(&self, ray: &Ray, c: &mut C) -> bool {
        if !ray.is_valid() || self.prims.is_empty() {
            return false;
        }
        let q = RayQuery::new(ray, self.test);
        let mut found = false;
        self.walk(&q, c, |ids, _t_exit, c| {
            found = any_in(ids.iter().map(|&i| &self.prims[i as usize]), &q, ray.t_max, c);
            found
        });
        found
    }
}
