//! The native part of the `whitted` Python package (`whitted._whitted`): scenes built from
//! NumPy arrays or scene files, batched ray queries that release the GIL and run on a rayon
//! pool, and renders returned as arrays. The package's Python layer (`python/whitted/`)
//! converts and validates the caller's arrays and shapes the answers; this module only
//! takes C-contiguous float32 arrays, reads them in place and never panics across the
//! boundary (`errors::guard`).

mod errors;
mod pools;
mod query;
mod rays;
mod recycle;
mod render;
mod scene;
mod tiles;

use pyo3::prelude::*;

/// The extension module `whitted._whitted`.
#[pymodule]
fn _whitted(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<scene::NativeScene>()?;
    m.add_function(wrap_pyfunction!(query::intersect, m)?)?;
    m.add_function(wrap_pyfunction!(query::intersect_into, m)?)?;
    m.add_function(wrap_pyfunction!(query::occluded, m)?)?;
    m.add_function(wrap_pyfunction!(query::intersect_all, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(scene::param_names, m)?)?;
    m.add_function(wrap_pyfunction!(tiles::scene_inputs, m)?)?;
    m.add_function(wrap_pyfunction!(tiles::tile_grid, m)?)?;
    m.add_function(wrap_pyfunction!(tiles::grid_for_count, m)?)?;
    m.add("WhittedError", m.py().get_type::<errors::WhittedError>())?;
    m.add("InternalError", m.py().get_type::<errors::InternalError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
