//! Readers and writers of whitted: the TOML scene format, OBJ/MTL and PLY meshes
//! (optionally gzipped), and PNG, OpenEXR and PFM images.
//!
//! Every reader returns a typed [`FormatError`] that names the file, and the line and
//! column where there is one, with what was expected; none panics on bad input.
#![deny(missing_docs)]

pub mod error;
mod gltf_check;
pub mod gltf_scene;
pub mod heatmap;
pub mod image_io;
pub mod io;
pub mod mesh_file;
pub mod npy;
pub mod obj;
pub mod pbrt;
pub mod ply;
pub mod scene;

pub use error::{FormatError, Location, Warnings};
pub use image_io::{ImageFormat, write_image};
pub use mesh_file::{MeshGeometry, read_mesh_geometry};
pub use scene::{LoadedScene, load_input, load_scene, parse_scene, scene_for_mesh};
