//! covray-scene: the scene description IR.
//!
//! A [`SceneDesc`] is plain data (arrays and records, no behaviour). Every front end — JSON
//! files, the Python API, the Blender exporter, the USD reader — produces one; the renderer
//! builds from it. Validation happens once, here, and every message names the offending
//! element by its JSON pointer and, where it has one, its name.

mod desc;
pub mod graph;
mod graph_check;
mod io;
mod validate;

pub use desc::*;
pub use graph_check::validate_nodes;
pub use io::{LoadError, from_json_str, load_json, to_json_string};
pub use validate::{
    Diagnostic, MAX_COORDINATE, MAX_RADIANCE, Report, Severity, degenerate_triangles, is_degenerate, validate,
};
