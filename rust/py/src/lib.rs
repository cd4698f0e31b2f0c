//! covray-py: the `covray._native` extension module.
//!
//! Conversions only — Python scene descriptions to [`covray_scene::SceneDesc`], films to numpy
//! arrays, core errors to Python exceptions — around covray-core, which does all the work
//! without the GIL. The public Python API is `python/covray/__init__.py`; its stubs are
//! `python/covray/_native.pyi`, kept in step with this crate by `tests/python/test_package.py`.

mod errors;
mod image;
mod pattern;
mod scene;
mod session;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<image::RenderResult>()?;
    m.add_class::<session::RenderSession>()?;
    m.add_function(wrap_pyfunction!(scene::load_scene, m)?)?;
    m.add_function(wrap_pyfunction!(session::render, m)?)?;
    m.add_function(wrap_pyfunction!(scene::texture_cache, m)?)?;
    m.add_function(wrap_pyfunction!(image::write_exr_images, m)?)?;
    m.add_function(wrap_pyfunction!(session::_test_panic, m)?)?;
    m.add_function(wrap_pyfunction!(pattern::_evaluate_pattern, m)?)?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    m.add("FileError", py.get_type::<errors::FileError>())?;
    m.add("RenderError", py.get_type::<errors::RenderError>())?;
    m.add("InternalError", py.get_type::<errors::InternalError>())?;
    Ok(())
}
