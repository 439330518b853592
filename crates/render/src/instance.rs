//! Object instancing (pbrt-v4 §7.1.4, `TransformedPrimitive`): an object's meshes are
//! held once, in object space, with one acceleration structure of their own, and each
//! instance places them by a transform. [`TwoLevel`] answers a ray for the whole scene:
//! the world's own primitives, then a BVH over the instances' world-space boxes
//! (`instance_bvh.rs`) whose leaves carry the ray into object space and ask the
//! object's structure. The ray's direction is transformed without normalising, so t is
//! the same in both spaces; every triangle of one instance is tested against the same
//! transformed ray, so the watertight test stays watertight across an instance's edges.
//!
//! Primitive ids: the world's primitives keep theirs (0 .. n); instance k's triangles
//! follow, from `first_prim` of instance k on, in the order the instances were added.

use crate::instance_bvh::InstanceBvh;
use crate::surface::{MeshSet, SurfaceInteraction};
use glam::{Affine3A, Mat3, Vec3};
use std::sync::Arc;
use std::time::Instant;
use whitted_accel::{
    Accel, AccelKind, AccelStats, BuildParams, Counter, Hit, NoCounter, PrimitiveSet, TraversalCounters,
    ValidationError, build,
};
use whitted_geom::float::gamma;
use whitted_geom::{Aabb, BoxRay, Ray};

/// An object: meshes in object space and the primitive set over them.
#[derive(Clone, Debug)]
pub(crate) struct Prototype {
    pub(crate) meshes: MeshSet,
    pub(crate) prims: Arc<PrimitiveSet>,
    /// The box of its finite primitives, in object space.
    bounds: Aabb,
}

impl Prototype {
    pub(crate) fn new(meshes: MeshSet, prims: PrimitiveSet) -> Self {
        Self { bounds: prims.finite_bounds(), meshes, prims: Arc::new(prims) }
    }
}

/// One placement of a prototype.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Instance {
    world_from_object: Affine3A,
    object_from_world: Affine3A,
    /// The inverse transpose of the linear part: object normals to world normals.
    normal_to_world: Mat3,
    pub(crate) prototype: u32,
    /// The id of the instance's first triangle.
    pub(crate) first_prim: u32,
}

impl Instance {
    /// `None` when the transform is not finite or not invertible.
    pub(crate) fn new(world_from_object: Affine3A, prototype: u32, first_prim: u32) -> Option<Self> {
        let object_from_world = world_from_object.inverse();
        let finite = world_from_object.is_finite() && object_from_world.is_finite();
        let invertible = world_from_object.matrix3.determinant() != 0.0;
        (finite && invertible).then(|| Self {
            world_from_object,
            object_from_world,
            normal_to_world: Mat3::from(object_from_world.matrix3).transpose(),
            prototype,
            first_prim,
        })
    }

    /// The ray in object space, over the same interval.
    fn object_ray(&self, ray: &Ray) -> Ray {
        Ray::with_interval(
            self.object_from_world.transform_point3(ray.origin),
            self.object_from_world.transform_vector3(ray.dir),
            ray.t_min,
            ray.t_max,
        )
    }

    /// The world box of the object box `b`, padded for the rounding of the transform and
    /// of the object-space ray (pbrt-v4 §6.8.6: a transformed point's error is below
    /// γ₃ times the sum of the magnitudes of its products; γ₈ covers both transforms).
    fn world_box(&self, b: &Aabb) -> Aabb {
        if !b.is_finite() {
            return Aabb::EMPTY;
        }
        let corners = (0..8).map(|k| {
            let pick = |bit: usize, axis: usize| if k & bit == 0 { b.min[axis] } else { b.max[axis] };
            self.world_from_object.transform_point3(Vec3::new(pick(1, 0), pick(2, 1), pick(4, 2)))
        });
        let w = Aabb::from_points(corners);
        let scale = w.min.abs().max(w.max.abs()).max_element()
            + Vec3::from(self.world_from_object.translation).abs().max_element();
        let pad = Vec3::splat(gamma(8) * scale);
        Aabb::new(w.min - pad, w.max + pad)
    }
}

/// The instances of a scene: the shared prototypes and their placements.
#[derive(Clone, Debug, Default)]
pub(crate) struct Instances {
    pub(crate) prototypes: Vec<Prototype>,
    pub(crate) instances: Vec<Instance>,
}

impl Instances {
    /// The instance that `prim` (an id at or past the world's primitives) belongs to, and
    /// the triangle's id within its prototype.
    pub(crate) fn locate(&self, prim: u32) -> Option<(usize, u32)> {
        let k = self.instances.partition_point(|i| i.first_prim <= prim).checked_sub(1)?;
        let inst = &self.instances[k];
        let local = prim - inst.first_prim;
        let count = self.prototypes[inst.prototype as usize].prims.len() as u32;
        (local < count).then_some((k, local))
    }

    /// The surface data for `hit` of the world-space `ray`, on instance `k`'s triangle
    /// `local`: computed in object space, then carried to world space.
    pub(crate) fn interaction(&self, ray: &Ray, hit: &Hit, k: usize, local: u32) -> SurfaceInteraction {
        let inst = &self.instances[k];
        let proto = &self.prototypes[inst.prototype as usize];
        let object_ray = inst.object_ray(ray);
        let si = proto.meshes.interaction(&object_ray, &Hit { prim: local, ..*hit });
        let ns = (inst.normal_to_world * si.ns).normalize_or_zero();
        let mut ng = (inst.normal_to_world * si.ng).normalize_or_zero();
        if ng.dot(ns) < 0.0 {
            ng = -ng;
        }
        SurfaceInteraction { p: inst.world_from_object.transform_point3(si.p), ng, ns, prim: hit.prim, ..si }
    }

    /// ∂p/∂u and ∂p/∂v in world space of instance `k`'s triangle `local`, whose
    /// world-space geometric normal is `ng`, for its first coordinate set or its second
    /// (`second_set`): the object's, carried by the instance's transformation.
    pub(crate) fn derivatives(&self, k: usize, local: u32, ng: Vec3, second_set: bool) -> [Vec3; 2] {
        let inst = &self.instances[k];
        let proto = &self.prototypes[inst.prototype as usize];
        let object_ng = inst.world_from_object.matrix3.transpose() * glam::Vec3A::from(ng);
        let object_ng = Vec3::from(object_ng).normalize_or(Vec3::Z);
        proto
            .meshes
            .derivatives(local, object_ng, second_set)
            .map(|d| inst.world_from_object.transform_vector3(d))
    }

    /// Instance `k`'s triangle `local`'s own tangent at barycentrics (`u`, `v`) in world
    /// space, and its bitangent sign (flipped by a mirroring transformation, as
    /// `Mesh::transform` flips it); `None` for a mesh without tangents.
    pub(crate) fn tangent(&self, k: usize, local: u32, u: f32, v: f32) -> Option<(Vec3, f32)> {
        let inst = &self.instances[k];
        let proto = &self.prototypes[inst.prototype as usize];
        let (t, sign) = proto.meshes.tangent(local, u, v)?;
        let flip = if inst.world_from_object.matrix3.determinant() < 0.0 { -sign } else { sign };
        Some((inst.world_from_object.transform_vector3(t), flip))
    }

    /// The world-space box of every instance.
    pub(crate) fn bounds(&self) -> Aabb {
        self.instances
            .iter()
            .map(|i| i.world_box(&self.prototypes[i.prototype as usize].bounds))
            .fold(Aabb::EMPTY, Aabb::union)
    }

    /// Triangles over all instances (what flattening would hold).
    pub(crate) fn instanced_primitives(&self) -> u64 {
        self.instances.iter().map(|i| self.prototypes[i.prototype as usize].prims.len() as u64).sum()
    }
}

/// The two-level structure: one of `kind` over the world's own primitives and one per
/// prototype, under a BVH over the instances.
pub struct TwoLevel {
    world: Box<dyn Accel>,
    prototypes: Vec<Box<dyn Accel>>,
    instances: Arc<Instances>,
    boxes: Vec<Aabb>,
    top: InstanceBvh,
    stats: AccelStats,
}

impl TwoLevel {
    /// Builds the bottom levels (each with `params`, in the caller's rayon pool) and the top.
    pub(crate) fn new(
        kind: AccelKind,
        world: Arc<PrimitiveSet>,
        instances: Arc<Instances>,
        params: &BuildParams,
    ) -> Self {
        let start = Instant::now();
        let world = build(kind, world, params);
        let prototypes: Vec<Box<dyn Accel>> =
            instances.prototypes.iter().map(|p| build(kind, Arc::clone(&p.prims), params)).collect();
        let boxes: Vec<Aabb> = instances
            .instances
            .iter()
            .map(|i| i.world_box(&instances.prototypes[i.prototype as usize].bounds))
            .collect();
        let top = InstanceBvh::new(&boxes);
        let mut stats = combined_stats(world.stats(), &prototypes, &top);
        stats.memory_bytes +=
            instances.instances.len() * size_of::<Instance>() + boxes.len() * size_of::<Aabb>();
        stats.build_time = start.elapsed();
        Self { world, prototypes, instances, boxes, top, stats }
    }

    /// The closest hit: the world's, then each instance's the ray reaches before it, ties
    /// going to the lower id as everywhere else.
    fn closest<C: Counter>(
        &self,
        ray: &Ray,
        c: &mut C,
        bottom: impl Fn(&dyn Accel, &Ray, &mut C) -> Option<Hit>,
    ) -> Option<Hit> {
        let mut best = bottom(self.world.as_ref(), ray, c);
        let t_max = best.map_or(ray.t_max, |h| h.t);
        let boxes = BoxRay::new(ray);
        self.top.walk(&boxes, t_max, c, |k, c| {
            let inst = &self.instances.instances[k as usize];
            let mut r = inst.object_ray(ray);
            r.t_max = best.map_or(ray.t_max, |h| h.t);
            if let Some(h) = bottom(self.prototypes[inst.prototype as usize].as_ref(), &r, c) {
                let h = Hit { prim: inst.first_prim + h.prim, ..h };
                if best.is_none_or(|b| (h.t, h.prim) < (b.t, b.prim)) {
                    best = Some(h);
                }
            }
            Some(best.map_or(ray.t_max, |h| h.t))
        });
        best
    }

    /// Whether anything is hit: the world, then the instances, stopping at the first.
    fn any<C: Counter>(
        &self,
        ray: &Ray,
        c: &mut C,
        bottom: impl Fn(&dyn Accel, &Ray, &mut C) -> bool,
    ) -> bool {
        if bottom(self.world.as_ref(), ray, c) {
            return true;
        }
        let mut found = false;
        self.top.walk(&BoxRay::new(ray), ray.t_max, c, |k, c| {
            let inst = &self.instances.instances[k as usize];
            found = bottom(self.prototypes[inst.prototype as usize].as_ref(), &inst.object_ray(ray), c);
            (!found).then_some(ray.t_max)
        });
        found
    }
}

/// The bottom levels' statistics summed (each prototype once, however many instances
/// place it), with the top level's nodes; the depth is the top's plus the deepest
/// prototype's. The SAH cost is the world level's alone: the instance levels' costs are
/// over boxes in other spaces and do not add up to one.
fn combined_stats(world: &AccelStats, prototypes: &[Box<dyn Accel>], top: &InstanceBvh) -> AccelStats {
    let (nodes, leaves, depth) = top.shape();
    let mut s = AccelStats { nodes, leaves, depth, memory_bytes: top.memory_bytes(), ..world.clone() };
    s.nodes += world.nodes;
    s.leaves += world.leaves;
    s.memory_bytes += world.memory_bytes;
    let deepest = prototypes.iter().map(|p| p.stats().depth).max().unwrap_or(0);
    s.depth = world.depth.max(depth + deepest);
    for p in prototypes {
        let ps = p.stats();
        s.primitives += ps.primitives;
        s.dropped_primitives += ps.dropped_primitives;
        s.nodes += ps.nodes;
        s.leaves += ps.leaves;
        s.primitive_references += ps.primitive_references;
        s.max_leaf_primitives = s.max_leaf_primitives.max(ps.max_leaf_primitives);
        s.memory_bytes += ps.memory_bytes;
    }
    s
}

impl Accel for TwoLevel {
    fn kind(&self) -> AccelKind {
        self.world.kind()
    }
    fn primitives(&self) -> &PrimitiveSet {
        self.world.primitives()
    }
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        self.closest(ray, &mut NoCounter, |a, r, _| a.closest_hit(r))
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.any(ray, &mut NoCounter, |a, r, _| a.occluded(r))
    }
    fn closest_hit_counted(&self, ray: &Ray, counters: &mut TraversalCounters) -> Option<Hit> {
        self.closest(ray, counters, |a, r, c| a.closest_hit_counted(r, c))
    }
    fn occluded_counted(&self, ray: &Ray, counters: &mut TraversalCounters) -> bool {
        self.any(ray, counters, |a, r, c| a.occluded_counted(r, c))
    }
    fn stats(&self) -> &AccelStats {
        &self.stats
    }
    fn validate(&self) -> Result<(), ValidationError> {
        self.world.validate()?;
        for p in &self.prototypes {
            p.validate()?;
        }
        self.top.validate(&self.boxes)
    }
}
