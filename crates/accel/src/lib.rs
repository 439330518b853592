//! Ray queries over a set of primitives: the [`Accel`] interface, the primitive set it
//! answers for, and the brute-force implementation that every acceleration structure
//! must agree with, ray for ray.
//!
//! ```
//! use std::sync::Arc;
//! use whitted_accel::{build, AccelKind, BuildParams, PrimitiveSet};
//! use whitted_geom::{Ray, Sphere, Vec3};
//!
//! let mut prims = PrimitiveSet::default();
//! prims.add_mesh(&[Vec3::ZERO, Vec3::X, Vec3::Y], &[[0, 1, 2]]).unwrap();
//! prims.add_sphere(Sphere::new(Vec3::new(0.0, 0.0, 5.0), 1.0)).unwrap();
//! let accel = build(AccelKind::Brute, Arc::new(prims), &BuildParams::default());
//!
//! let ray = Ray::new(Vec3::new(0.2, 0.2, -1.0), Vec3::Z);
//! let hit = accel.closest_hit(&ray).unwrap();
//! assert_eq!((hit.prim, hit.t), (0, 1.0));
//! assert!(accel.occluded(&ray));
//! ```
#![deny(missing_docs)]
#![deny(unsafe_code)]

pub mod audit;
mod brute;
pub mod bvh;
mod counters;
pub mod grid;
pub mod kdtree;
pub mod packed;
mod pages;
mod param_list;
mod primitive;
mod stack;
mod stats;
mod structure;
mod validate;

pub use brute::BruteForce;
pub use bvh::{Bvh, BvhLayout, BvhParams, BvhSplit, Isa};
pub use counters::{Counter, NoCounter, TraversalCounters};
pub use grid::{Grid, GridParams};
pub use kdtree::{KdParams, KdTree};
use param_list::ParamValue;
pub use param_list::{PARAMS, ParamInfo, param_names};
pub use primitive::{Hit, LeafRay, Primitive, PrimitiveError, PrimitiveSet, RayQuery};
pub use stats::AccelStats;
pub use validate::ValidationError;

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;
use whitted_geom::Ray;

/// An acceleration structure: answers the two questions a ray asks of a scene.
///
/// Every implementation answers exactly as [`BruteForce`] does: the same closest
/// primitive (or, when two primitives tie, an equal t) and the same any-hit answer.
/// Queries on an invalid ray (see [`Ray::is_valid`]) report no hit.
pub trait Accel: Send + Sync {
    /// Which structure this is.
    fn kind(&self) -> AccelKind;

    /// The primitives the structure was built over.
    fn primitives(&self) -> &PrimitiveSet;

    /// The closest hit with t in [ray.t_min, ray.t_max], if any.
    fn closest_hit(&self, ray: &Ray) -> Option<Hit>;

    /// Whether anything is hit with t in [ray.t_min, ray.t_max]; returns at the first hit.
    fn occluded(&self, ray: &Ray) -> bool;

    /// [`Accel::closest_hit`] of each ray of `rays`, into `out`. Answers exactly as the
    /// one-ray query does, and writes every entry of `out`, hit or miss (callers hand in
    /// reused buffers); the BVH walks two rays at a time here, overlapping their memory
    /// loads.
    ///
    /// # Panics
    /// If `out` is not as long as `rays`.
    fn closest_hits(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        for (r, o) in rays.iter().zip(out) {
            *o = self.closest_hit(r);
        }
    }

    /// [`Accel::occluded`] of each ray of `rays`, into `out`, as [`Accel::closest_hits`].
    ///
    /// # Panics
    /// If `out` is not as long as `rays`.
    fn occluded_many(&self, rays: &[Ray], out: &mut [bool]) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        for (r, o) in rays.iter().zip(out) {
            *o = self.occluded(r);
        }
    }

    /// [`Accel::closest_hit`], also counting the traversal work into `counters`.
    fn closest_hit_counted(&self, ray: &Ray, counters: &mut TraversalCounters) -> Option<Hit>;

    /// [`Accel::occluded`], also counting the traversal work into `counters`.
    fn occluded_counted(&self, ray: &Ray, counters: &mut TraversalCounters) -> bool;

    /// Build and size statistics.
    fn stats(&self) -> &AccelStats;

    /// Checks every structural invariant; used after every build in tests.
    ///
    /// # Errors
    /// The first invariant found broken.
    fn validate(&self) -> Result<(), ValidationError>;
}

/// The acceleration structures whitted can build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AccelKind {
    /// Test every primitive: the oracle.
    Brute,
    /// A bounding volume hierarchy built with the binned SAH.
    Bvh,
    /// A KD-tree built with the SAH and an empty-space bonus.
    KdTree,
    /// A uniform grid walked by 3D-DDA.
    Grid,
}

impl AccelKind {
    /// Every kind, in the order reports list them.
    pub const ALL: [AccelKind; 4] = [AccelKind::Brute, AccelKind::Bvh, AccelKind::KdTree, AccelKind::Grid];

    /// The name used in scene files and on the command line.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Brute => "brute",
            Self::Bvh => "bvh",
            Self::KdTree => "kdtree",
            Self::Grid => "grid",
        }
    }

    /// The memory its build takes at its peak, per primitive, in bytes: the structure and
    /// the build's own arrays (references, the binary tree a wide BVH is collapsed from,
    /// the KD-tree's duplicated references). Measured as the peak resident memory of
    /// `whitted info dragon_vrip.ply.gz --accel KIND --threads 2` less that of `--accel
    /// brute` (the mesh alone), 871,414 triangles, 2026-12-15: BVH 276, KD-tree 320, grid
    /// 175; rounded up with room for meshes that build less evenly.
    #[must_use]
    pub const fn build_bytes_per_primitive(self) -> u64 {
        match self {
            Self::Brute => 8,
            Self::Bvh => 320,
            Self::KdTree => 480,
            Self::Grid => 240,
        }
    }

    /// The memory a build over `primitives` primitives is expected to take at its peak
    /// (see [`AccelKind::build_bytes_per_primitive`]), so that a caller can refuse a
    /// build that will not fit before it starts.
    #[must_use]
    pub const fn estimated_build_bytes(self, primitives: usize) -> u64 {
        (primitives as u64).saturating_mul(self.build_bytes_per_primitive())
    }
}

impl fmt::Display for AccelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name given is not an acceleration structure.
#[derive(Debug, Clone, thiserror::Error)]
#[error("unknown accelerator \"{0}\" (expected one of: {names})", names = AccelKind::ALL.map(AccelKind::name).join(", "))]
pub struct UnknownAccel(pub String);

impl FromStr for AccelKind {
    type Err = UnknownAccel;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| UnknownAccel(s.to_owned()))
    }
}

/// Build settings of every structure.
#[derive(Clone, Debug, Default)]
pub struct BuildParams {
    /// BVH settings.
    pub bvh: BvhParams,
    /// KD-tree settings.
    pub kdtree: KdParams,
    /// Grid settings.
    pub grid: GridParams,
}

/// Builds the structure `kind` over `prims`.
#[must_use]
pub fn build(kind: AccelKind, prims: Arc<PrimitiveSet>, params: &BuildParams) -> Box<dyn Accel> {
    match kind {
        AccelKind::Brute => Box::new(BruteForce::new(prims)),
        AccelKind::Bvh => Box::new(Bvh::new(prims, &params.bvh)),
        AccelKind::KdTree => Box::new(KdTree::new(prims, &params.kdtree)),
        AccelKind::Grid => Box::new(Grid::new(prims, &params.grid)),
    }
}

/// A build setting that cannot be set as asked.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ParamError(pub String);

impl BuildParams {
    /// Sets one setting from `name=value`, e.g. `bvh.leaf_size=4`, `bvh.split=middle`,
    /// `kdtree.t_isect=5`, `grid.density=3`. The names are the fields of [`BvhParams`],
    /// [`KdParams`] and [`GridParams`] under `bvh.`, `kdtree.` and `grid.`; [`PARAMS`]
    /// lists them with the values each takes.
    ///
    /// # Errors
    /// An unknown name or a value that does not parse or is out of range.
    pub fn set(&mut self, assignment: &str) -> Result<(), ParamError> {
        let (name, value) = assignment.split_once('=').ok_or_else(|| {
            ParamError(format!("expected NAME=VALUE such as bvh.leaf_size=4, found \"{assignment}\""))
        })?;
        let v = ParamValue::new(name.trim(), value.trim());
        let known = match v.structure() {
            "bvh" => self.bvh.set(&v)?,
            "kdtree" => self.kdtree.set(&v)?,
            "grid" => self.grid.set(&v)?,
            _ => false,
        };
        if !known {
            return Err(ParamError(format!(
                "unknown build setting \"{}\" (expected one of {}; `whitted info --params` lists them)",
                v.name(),
                param_names()
            )));
        }
        Ok(())
    }
}
