//! The uniform grid: space cut into equal cells, each listing the primitives that overlap
//! it, walked cell by cell along the ray with 3D-DDA (Amanatides & Woo 1987).

mod occupancy;
mod overlap;
mod traverse;
mod two_level;

use crate::packed::PackedPrim;
use crate::param_list::ParamValue;
use crate::primitive::PrimitiveSet;
use crate::stats::AccelStats;
use crate::validate::ValidationError;
use crate::{AccelKind, ParamError};
use occupancy::Occupancy;
use rayon::prelude::*;
use std::sync::Arc;
use std::time::Instant;
use whitted_geom::{Aabb, TriangleTest, Vec3};

/// Grid build settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridParams {
    /// λ: cells per primitive. The grid has about λ·N cells of near-cubic shape.
    pub density: f32,
    /// The most cells along one axis.
    pub max_resolution: u32,
    /// The most cells in all.
    pub max_cells: usize,
    /// The most primitive references, as a multiple of the primitive count (plus a
    /// million); the resolution is lowered until the references fit.
    pub max_references_per_primitive: usize,
    /// 1: one uniform grid; 2: a sparse top grid whose cells hold their own grids
    /// (Kalojanov et al. 2011; `two_level.rs`).
    pub levels: u32,
}

impl Default for GridParams {
    /// λ = 2 (see `docs/accel.md` for the measurement), at most 512 cells per axis and
    /// 2²⁴ cells (64 MiB of offsets), 64 references per primitive.
    fn default() -> Self {
        Self {
            density: 2.0,
            max_resolution: 512,
            max_cells: 1 << 24,
            max_references_per_primitive: 64,
            levels: 2,
        }
    }
}

impl GridParams {
    /// Sets field `v.field()` from its value; `false` for a name that is none of the
    /// fields (see [`crate::BuildParams::set`]).
    pub(crate) fn set(&mut self, v: &ParamValue<'_>) -> Result<bool, ParamError> {
        match v.field() {
            "density" => self.density = v.float(1e-3)?,
            "max_resolution" => self.max_resolution = v.int(1, 4096)? as u32,
            "max_cells" => self.max_cells = v.int(1, 1 << 30)?,
            "max_references_per_primitive" => self.max_references_per_primitive = v.int(1, 4096)?,
            "levels" => self.levels = v.int(1, 2)? as u32,
            _ => return Ok(false),
        }
        Ok(true)
    }
}

/// A uniform grid over a primitive set.
#[derive(Debug)]
pub struct Grid {
    source: Arc<PrimitiveSet>,
    bounds: Aabb,
    resolution: [u32; 3],
    cell_size: Vec3,
    /// `cell_prims[offsets[c] .. offsets[c + 1]]` are the primitives of cell c (x fastest);
    /// with two levels, the cells are those of the sub-grids, sub-grid after sub-grid.
    offsets: Vec<u32>,
    /// Whether each cell of `offsets` lists primitives.
    occupied: Occupancy,
    /// With two levels, each top cell's own grid; empty with one.
    subs: Vec<two_level::Sub>,
    /// With two levels, whether each top cell's sub-grid holds primitives.
    top_occupied: Occupancy,
    cell_prims: Vec<u32>,
    /// The finite primitives, indexed by `cell_prims`.
    prims: Vec<PackedPrim>,
    test: TriangleTest,
    stats: AccelStats,
}

/// The resolution for `n` primitives in `bounds`: about λ·n cells whose sides are as equal
/// as the box allows (pbrt-v1's grid heuristic, with λ the cells per primitive); axes of
/// zero extent get one cell.
fn resolution(bounds: &Aabb, n: usize, p: &GridParams) -> [u32; 3] {
    let d = bounds.diagonal();
    let max_extent = d.max_element();
    if max_extent.is_nan() || max_extent <= 0.0 || n == 0 {
        return [1, 1, 1];
    }
    // Ignore axes far thinner than the largest (a flat scene is a 2D grid).
    let thin = |x: f32| x <= max_extent * 1e-6;
    let dims: Vec<f32> = (0..3).map(|a| d[a]).filter(|&x| !thin(x)).collect();
    let measure: f64 = dims.iter().map(|&x| f64::from(x)).product();
    let cells = (f64::from(p.density.max(1e-6)) * n as f64).max(1.0);
    let side = (measure / cells).powf(1.0 / dims.len() as f64);
    let mut res = [1u32; 3];
    for a in 0..3 {
        if !thin(d[a]) {
            res[a] = ((f64::from(d[a]) / side).round() as u32).clamp(1, p.max_resolution.max(1));
        }
    }
    res
}

impl Grid {
    /// Builds a grid over the finite primitives of `prims`.
    #[must_use]
    pub fn new(prims: Arc<PrimitiveSet>, params: &GridParams) -> Self {
        let start = Instant::now();
        let (ids, prim_bounds): (Vec<u32>, Vec<Aabb>) =
            (0..prims.len() as u32).filter_map(|id| prims.finite_bounds_of(id).map(|b| (id, b))).unzip();
        let packed: Vec<PackedPrim> = ids.iter().map(|&id| PackedPrim::new(&prims, id)).collect();
        let bounds = prim_bounds.iter().fold(Aabb::EMPTY, |a, b| a.union(*b));
        let n = packed.len();
        let top_params = if params.levels >= 2 {
            GridParams { density: params.density / two_level::TOP_SPARSITY, ..*params }
        } else {
            *params
        };
        let max_refs = params.max_references_per_primitive.max(1) * n + (1 << 20);
        let res = fit(bounds, resolution(&bounds, n, &top_params), params.max_cells, max_refs, || {
            prim_bounds.iter()
        });
        let layout = Layout::new(bounds, res);
        let cells_of_prims: Vec<Vec<u32>> =
            packed.par_iter().zip(&prim_bounds).map(|(p, b)| layout.cells_of(p, b)).collect();
        let (mut offsets, mut cell_prims) = layout.bucket(&cells_of_prims);
        drop(cells_of_prims);
        let mut subs = Vec::new();
        if params.levels >= 2 && n > 0 {
            let two =
                two_level::build(&layout, max_refs, &offsets, &cell_prims, &packed, &prim_bounds, params);
            (offsets, cell_prims, subs) = (two.offsets, two.cell_prims, two.subs);
        }
        let packed = renumber_in_cell_order(packed, &mut cell_prims);
        let occupied = Occupancy::new(offsets.len() - 1, |c| offsets[c + 1] > offsets[c]);
        let top_occupied = Occupancy::new(subs.len(), |c| !subs[c].bounds.is_empty());
        let mut grid = Self {
            source: prims,
            bounds,
            resolution: res,
            cell_size: layout.cell_size,
            offsets,
            occupied,
            subs,
            top_occupied,
            cell_prims,
            prims: packed,
            test: TriangleTest::Watertight,
            stats: AccelStats::default(),
        };
        grid.test = grid.source.triangle_test();
        grid.stats = grid.compute_stats(start);
        grid
    }

    /// Cells along x, y and z.
    #[must_use]
    pub fn resolution(&self) -> [u32; 3] {
        self.resolution
    }

    fn cell_count(&self) -> usize {
        self.resolution.iter().map(|&r| r as usize).product()
    }

    fn cell_bounds(&self, x: u32, y: u32, z: u32) -> Aabb {
        Layout { min: self.bounds.min, cell_size: self.cell_size, res: self.resolution }.cell_box(x, y, z)
    }

    /// Calls `f(c, cell box)` for every cell that lists primitives, `c` indexing
    /// `offsets`: the grid's cells, or with two levels those of every sub-grid.
    fn for_each_cell(&self, mut f: impl FnMut(usize, Aabb)) {
        if self.subs.is_empty() {
            let top = Layout { min: self.bounds.min, cell_size: self.cell_size, res: self.resolution };
            for c in 0..top.cells() {
                let [x, y, z] = top.unindex(c);
                f(c, top.cell_box(x, y, z));
            }
            return;
        }
        for sub in self.subs.iter().filter(|s| !s.bounds.is_empty()) {
            for c in 0..sub.layout.cells() {
                let [x, y, z] = sub.layout.unindex(c);
                f(sub.base as usize + c, sub.layout.cell_box(x, y, z));
            }
        }
    }

    fn compute_stats(&self, start: Instant) -> AccelStats {
        let cells = self.offsets.len() - 1;
        let non_empty = self.offsets.windows(2).filter(|w| w[1] > w[0]).count();
        let max_leaf = self.offsets.windows(2).map(|w| (w[1] - w[0]) as usize).max().unwrap_or(0);
        // With the SAH's measure, the expected cost of a random ray is
        // Σ_cells S(cell)/S(grid)·(1 + N_cell), plus Σ S(top cell)/S(grid) for the top level
        // of a two-level grid.
        let grid_area = f64::from(self.bounds.surface_area());
        let p = |b: &Aabb| if grid_area > 0.0 { f64::from(b.surface_area()) / grid_area } else { 1.0 };
        let mut sah_cost = 0.0;
        self.for_each_cell(|c, b| {
            sah_cost += p(&b) * f64::from(1 + self.offsets[c + 1] - self.offsets[c]);
        });
        if !self.subs.is_empty() {
            sah_cost += self.cell_count() as f64 * p(&self.cell_bounds(0, 0, 0));
        }
        AccelStats {
            build_time: start.elapsed(),
            primitives: self.source.len(),
            dropped_primitives: self.source.len() - self.prims.len(),
            nodes: cells + if self.subs.is_empty() { 0 } else { self.cell_count() },
            leaves: non_empty,
            depth: usize::from(!self.subs.is_empty()),
            primitive_references: self.cell_prims.len(),
            max_leaf_primitives: max_leaf,
            memory_bytes: self.offsets.len() * size_of::<u32>()
                + self.cell_prims.len() * size_of::<u32>()
                + self.subs.len() * size_of::<two_level::Sub>()
                + self.occupied.bytes()
                + self.top_occupied.bytes()
                + self.prims.len() * size_of::<PackedPrim>(),
            sah_cost,
        }
    }
}

/// The primitives in the order the cells first list them, with `cell_prims` renumbered to
/// match: the triangles of a cell and of the cells after it along x then sit side by side
/// in memory, where the mesh's own order scattered them (a leaf's primitives are laid out
/// together in the BVH and the KD-tree in the same way). The lists keep their order, so
/// every cell tests the same triangles in the same order and every hit is unchanged.
/// Primitives no cell lists (none, as the cells cover every box) follow in their order.
fn renumber_in_cell_order(packed: Vec<PackedPrim>, cell_prims: &mut [u32]) -> Vec<PackedPrim> {
    let mut new_index = vec![u32::MAX; packed.len()];
    let mut order = Vec::with_capacity(packed.len());
    for r in cell_prims.iter_mut() {
        let k = &mut new_index[*r as usize];
        if *k == u32::MAX {
            *k = order.len() as u32;
            order.push(*r);
        }
        *r = *k;
    }
    order.extend((0..packed.len() as u32).filter(|&i| new_index[i as usize] == u32::MAX));
    order.into_iter().map(|i| packed[i as usize]).collect()
}

/// The resolution `res`, lowered until the grid has at most `max_cells` cells and the
/// references would fit in `max_refs` even if every primitive overlapped every cell its
/// box covers (an upper bound that costs O(N) to evaluate; the exact overlap tests then
/// run once). `boxes` gives the primitives' boxes.
fn fit<'a, I: Iterator<Item = &'a Aabb>>(
    bounds: Aabb,
    mut res: [u32; 3],
    max_cells: usize,
    max_refs: usize,
    boxes: impl Fn() -> I,
) -> [u32; 3] {
    loop {
        let cells = res.iter().map(|&r| r as usize).product::<usize>();
        let grid = Layout::new(bounds, res);
        let covered = || boxes().map(|b| grid.box_cells(b)).sum::<usize>();
        if res != [1, 1, 1] && (cells > max_cells || covered() > max_refs) {
            res = shrink(res);
        } else {
            return res;
        }
    }
}

/// Lowers every axis' resolution by a fifth.
fn shrink(res: [u32; 3]) -> [u32; 3] {
    res.map(|r| (r * 4 / 5).max(1))
}

/// The cell geometry of a grid.
#[derive(Clone, Copy, Debug)]
struct Layout {
    min: Vec3,
    cell_size: Vec3,
    res: [u32; 3],
}

impl Layout {
    fn new(bounds: Aabb, res: [u32; 3]) -> Self {
        let d = bounds.diagonal();
        let cell_size = Vec3::new(d.x / res[0] as f32, d.y / res[1] as f32, d.z / res[2] as f32);
        Self { min: bounds.min, cell_size, res }
    }

    /// The cell index along `axis` of coordinate `x`, clamped into the grid.
    fn coord(&self, x: f32, axis: usize) -> u32 {
        let cs = self.cell_size[axis];
        if cs.is_nan() || cs <= 0.0 {
            return 0;
        }
        // For c ≥ 0, `as` truncates, which is the floor; NaN and c < 0 are cell 0. (`floor`
        // is a call into libm on x86-64 without SSE4.1, at every sub-grid the walk enters.)
        let c = (x - self.min[axis]) / cs;
        if c >= 0.0 { (c as u32).min(self.res[axis] - 1) } else { 0 }
    }

    fn cell_box(&self, x: u32, y: u32, z: u32) -> Aabb {
        let lo = self.min + self.cell_size * Vec3::new(x as f32, y as f32, z as f32);
        let hi = self.min + self.cell_size * Vec3::new((x + 1) as f32, (y + 1) as f32, (z + 1) as f32);
        // Rounding must never drop a primitive from a cell the ray may find it in: test
        // overlap against the cell widened by a little more than the rounding error.
        let pad = self.pad(lo.abs().max(hi.abs()));
        Aabb::new(lo - pad, hi + pad)
    }

    /// How far cells reach past their planes, at coordinates of magnitude `m`: 10⁻⁴ of a
    /// cell plus 4 ULPs, more than the walk's rounding (the ray's position at a boundary,
    /// computed in `f64` from `f32` planes, is off by at most an ULP of the coordinates).
    fn pad(&self, m: Vec3) -> Vec3 {
        self.cell_size * 1e-4 + m * (4.0 * f32::EPSILON)
    }

    /// The range of cells along each axis that the box `b`, padded as the cells are, may
    /// overlap: a primitive just outside a cell is listed in it too.
    fn cell_range(&self, b: &Aabb) -> ([u32; 3], [u32; 3]) {
        let pad = self.pad(b.min.abs().max(b.max.abs()));
        let (lo, hi) = (b.min - pad, b.max + pad);
        ([0, 1, 2].map(|a| self.coord(lo[a], a)), [0, 1, 2].map(|a| self.coord(hi[a], a)))
    }

    fn index(&self, x: u32, y: u32, z: u32) -> usize {
        (z as usize * self.res[1] as usize + y as usize) * self.res[0] as usize + x as usize
    }

    /// The (x, y, z) of cell `c`.
    fn unindex(&self, c: usize) -> [u32; 3] {
        let (rx, ry) = (self.res[0] as usize, self.res[1] as usize);
        [(c % rx) as u32, ((c / rx) % ry) as u32, (c / (rx * ry)) as u32]
    }

    fn cells(&self) -> usize {
        self.res.iter().map(|&r| r as usize).product()
    }

    /// How many cells the box `b` covers.
    fn box_cells(&self, b: &Aabb) -> usize {
        let (lo, hi) = self.cell_range(b);
        (0..3).map(|a| (hi[a] - lo[a]) as usize + 1).product()
    }

    /// The cells primitive `p` (box `b`) overlaps: every cell its padded box covers, kept
    /// when the exact overlap test against the padded cell says so. (The cell range was
    /// once taken from the unpadded box, so the padding of the cells never reached a
    /// primitive lying just outside one: rays the walk saw in that cell leaked.)
    fn cells_of(&self, p: &PackedPrim, b: &Aabb) -> Vec<u32> {
        let (lo, hi) = self.cell_range(b);
        let mut out = Vec::new();
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let single = lo == hi;
                    let cell = self.cell_box(x, y, z);
                    let overlaps = single
                        || match p {
                            PackedPrim::Triangle(t, _) => overlap::triangle_box(t, &cell),
                            PackedPrim::Sphere(s, _) => overlap::sphere_box(s, &cell),
                        };
                    if overlaps {
                        out.push(self.index(x, y, z) as u32);
                    }
                }
            }
        }
        out
    }

    /// Counting sort of (cell, primitive) pairs into per-cell lists, primitives in index
    /// order within each cell.
    fn bucket(&self, cells_of_prim: &[Vec<u32>]) -> (Vec<u32>, Vec<u32>) {
        let cells = self.res.iter().map(|&r| r as usize).product::<usize>();
        let mut offsets = vec![0u32; cells + 1];
        for cs in cells_of_prim {
            for &c in cs {
                offsets[c as usize + 1] += 1;
            }
        }
        for i in 0..cells {
            offsets[i + 1] += offsets[i];
        }
        let mut next = offsets.clone();
        let mut cell_prims = vec![0u32; offsets[cells] as usize];
        for (prim, cs) in cells_of_prim.iter().enumerate() {
            for &c in cs {
                let slot = &mut next[c as usize];
                cell_prims[*slot as usize] = prim as u32;
                *slot += 1;
            }
        }
        (offsets, cell_prims)
    }
}

impl crate::structure::Structure for Grid {
    const KIND: AccelKind = AccelKind::Grid;
    fn source(&self) -> &crate::PrimitiveSet {
        &self.source
    }
    fn build_stats(&self) -> &crate::AccelStats {
        &self.stats
    }
    fn closest_walk<C: crate::Counter>(&self, ray: &whitted_geom::Ray, c: &mut C) -> Option<crate::Hit> {
        self.closest(ray, c)
    }
    fn any_walk<C: crate::Counter>(&self, ray: &whitted_geom::Ray, c: &mut C) -> bool {
        self.any(ray, c)
    }
    fn check_invariants(&self) -> Result<(), crate::ValidationError> {
        self.check()
    }
}

impl Grid {
    /// Checks every structural invariant (see [`Accel::validate`]).
    fn check(&self) -> Result<(), ValidationError> {
        let cells = if self.subs.is_empty() {
            self.cell_count()
        } else {
            if self.subs.len() != self.cell_count() {
                return Err(ValidationError::Structure("not one sub-grid per top cell".into()));
            }
            self.subs.iter().filter(|s| !s.bounds.is_empty()).map(|s| s.layout.cells()).sum::<usize>()
                + self.subs.iter().filter(|s| s.bounds.is_empty()).count()
        };
        if self.offsets.len() != cells + 1 || self.offsets.windows(2).any(|w| w[1] < w[0]) {
            return Err(ValidationError::Structure(
                "cell offsets are not a prefix sum over the cells".into(),
            ));
        }
        if (0..cells).any(|c| self.occupied.has(c) != (self.offsets[c + 1] > self.offsets[c]))
            || (0..self.subs.len()).any(|c| self.top_occupied.has(c) == self.subs[c].bounds.is_empty())
        {
            return Err(ValidationError::Structure("a cell's occupancy bit is wrong".into()));
        }
        if self.offsets.last().copied().unwrap_or(0) as usize != self.cell_prims.len() {
            return Err(ValidationError::Structure("the last offset is not the reference count".into()));
        }
        let mut referenced = vec![false; self.prims.len()];
        let mut result = Ok(());
        self.for_each_cell(|c, cell| {
            for &k in &self.cell_prims[self.offsets[c] as usize..self.offsets[c + 1] as usize] {
                let Some(p) = self.prims.get(k as usize) else {
                    result = Err(ValidationError::OutOfRange { prim: k, len: self.prims.len() });
                    return;
                };
                referenced[k as usize] = true;
                if self.source.bounds(p.id()).intersection(cell).is_empty() {
                    result = Err(ValidationError::Bounds {
                        node: c,
                        what: format!("primitive {} listed in a cell it does not reach", p.id()),
                    });
                }
            }
        });
        result?;
        if let Some(k) = referenced.iter().position(|r| !r) {
            return Err(ValidationError::Unreferenced(self.prims[k].id()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use whitted_geom::TriangleTest;

    #[test]
    fn coord_is_the_floor_clamped_into_the_grid() {
        // `coord` truncates instead of calling `floor`: the same cells for every input.
        let layout = Layout::new(Aabb::new(Vec3::splat(-1.0), Vec3::splat(3.0)), [4, 4, 4]);
        let floor = |x: f32| {
            let c = ((x + 1.0) / 1.0).floor();
            if c.is_nan() || c < 0.0 { 0 } else { (c as u32).min(3) }
        };
        for x in [-5.0, -1.5, -1.0, -0.999, -0.0, 0.0, 0.5, 1.0, 1.999_999, 2.0, 3.0, 9.0, f32::NAN] {
            assert_eq!(layout.coord(x, 0), floor(x), "x = {x}");
        }
        for x in [f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(layout.coord(x, 1), floor(x), "x = {x}");
        }
    }

    #[test]
    fn primitives_are_renumbered_in_the_order_the_cells_list_them() {
        // Five triangles, ids 10..15; the cells list 3, 1, 3, 4, 1, 0; triangle 2 is in no
        // cell. Every list must name the same triangles afterwards, in the same order.
        let tri = |k: u32| PackedPrim::Triangle([Vec3::splat(k as f32); 3], 10 + k);
        let packed: Vec<PackedPrim> = (0..5).map(tri).collect();
        let before = [3u32, 1, 3, 4, 1, 0];
        let mut lists = before;
        let renumbered = renumber_in_cell_order(packed.clone(), &mut lists);
        assert_eq!(lists, [0, 1, 0, 2, 1, 3]);
        let ids = |l: &[u32], p: &[PackedPrim]| l.iter().map(|&i| p[i as usize].id()).collect::<Vec<_>>();
        assert_eq!(ids(&lists, &renumbered), ids(&before, &packed));
        assert_eq!(renumbered.iter().map(PackedPrim::id).collect::<Vec<_>>(), [13, 11, 14, 10, 12]);
    }

    #[test]
    fn a_primitive_just_outside_a_cell_is_listed_in_it() {
        // Regression: the cells a primitive was tested against came from its unpadded box,
        // so the cells' padding never reached a primitive just past a plane. Two triangles
        // make a 2×1×1 grid with its plane at x = 1; the second lies 1e-6 past it.
        let mut prims = PrimitiveSet::new(TriangleTest::Watertight);
        let b = 1.0 + 1e-6;
        let v = [
            [Vec3::ZERO, Vec3::new(0.999, 0.0, 1.0), Vec3::new(0.5, 1.0, 0.5)],
            [Vec3::new(b, 0.0, 0.0), Vec3::new(2.0, 0.0, 1.0), Vec3::new(1.5, 1.0, 0.5)],
        ]
        .concat();
        prims.add_mesh(&v, &[[0, 1, 2], [3, 4, 5]]).unwrap();
        let grid = Grid::new(Arc::new(prims), &GridParams { density: 1.0, ..GridParams::default() });
        assert_eq!(grid.resolution(), [2, 1, 1]);
        let plane = Layout::new(grid.bounds, grid.resolution).cell_box(1, 0, 0).min.x;
        assert!(plane < 1.0 && b - plane < 2e-4, "the second triangle starts within the pad: {plane}");
        let cell0 = &grid.cell_prims[grid.offsets[0] as usize..grid.offsets[1] as usize];
        assert_eq!(cell0, &[0, 1], "the second triangle is within the padding of cell 0");
    }
}
