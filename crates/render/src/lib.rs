//! The renderer of whitted: the scene model, the camera, lights and materials, Whitted's
//! recursive integrator, the film and parallel tiled rendering.
//!
//! Data flows one way: a [`SceneBuilder`] (filled by hand or by `whitted-formats`) makes
//! a [`Scene`]; an acceleration structure from `whitted-accel` is built over its
//! primitives; [`render`] traces the image into a [`Film`], which the writers in
//! `whitted-formats` store.
//!
//! ```
//! use whitted_render::{render, Light, Material, RenderOptions, SceneBuilder};
//! use whitted_accel::{build, AccelKind, BuildParams};
//! use whitted_geom::{Sphere, Vec3};
//!
//! let mut b = SceneBuilder::new();
//! b.film.width = 32;
//! b.film.height = 24;
//! let red = b.add_material(Material::matte("red", Vec3::new(0.8, 0.1, 0.1)));
//! b.add_sphere(Sphere::new(Vec3::ZERO, 1.0), red).unwrap();
//! b.add_light(Light::Point { position: Vec3::new(2.0, 3.0, 5.0), intensity: Vec3::splat(60.0) }).unwrap();
//! let scene = b.build().unwrap();
//! let accel = build(AccelKind::Brute, scene.primitives().clone(), &BuildParams::default());
//! let (film, stats) = render(&scene, accel.as_ref(), &RenderOptions::default(), &|_| {}).unwrap();
//! assert!(film.pixel(16, 12).x > film.pixel(16, 12).y);
//! assert!(stats.rays.shadow > 0);
//! ```

#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod aov;
mod bump;
pub mod camera;
pub mod crop_grid;
pub mod emitter;
pub mod environment;
pub mod equal_area;
pub mod error;
pub mod film;
pub mod instance;
mod instance_bvh;
pub mod integrator;
pub mod light;
pub mod material;
pub mod mesh;
pub mod metal_rough;
pub mod normal_map;
pub mod optics;
pub mod sampling;
pub mod scene;
pub mod self_hits;
mod surface;
mod tangents;
pub mod texture;
pub mod tiles;

pub use aov::{Aov, AovData, AovImage, AovLayers, render_aov, render_aovs};
pub use camera::{Camera, FilmRays, Projection, ThinLens};
pub use crop_grid::{grid_for_count, grid_tiles};
pub use emitter::TriangleEmitter;
pub use environment::{EnvLayout, Environment};
pub use error::SceneError;
pub use film::{CropWindow, Film, FilmSettings, Filter, FilterSampler};
pub use instance::TwoLevel;
pub use integrator::{CountedQueries, PlainQueries, Queries, RayCounts, Whitted};
pub use light::{Light, PreparedLight};
pub use material::{
    AlphaMask, Dielectric, EmissionMap, Material, MaterialId, MirrorFresnel, Mix, Roughness,
    roughness_exponent,
};
pub use mesh::Mesh;
pub use metal_rough::MetalRough;
pub use normal_map::{Bitangent, NormalMap};
pub use scene::{Overrides, PrototypeId, RenderSettings, Scene, SceneBuilder, SurfaceInteraction};
pub use texture::{CheckerSpace, Image, Texture};
pub use tiles::{RenderOptions, RenderStats, render, render_pixels, render_tiles};
