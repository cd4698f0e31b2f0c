//! Python scene descriptions to built scenes: JSON text, JSON files and dicts.
//!
//! A dict goes to JSON text through one walk in Rust (so every unsupported value is reported
//! with its JSON pointer) and is then parsed by `covray_scene::from_json_str` like a file.
//! The large arrays — mesh `positions`, `normals`, `uvs`, `tangents`, `indices`,
//! `face_materials` and inline texture `data` — bypass the JSON: a numpy array of the
//! schema's dtype (float32 or uint32) is copied once, straight into the `SceneDesc`; an array
//! of another numeric dtype is first converted by numpy (one more copy); a list or tuple is
//! read element by element. Arrays of any shape are read flat, in C order.

use crate::errors::{
    Finding, guarded, internal_error, io_error, run_caught, scene_error, serde_path_to_pointer,
    strip_position,
};
use covray_core::scene::{BuildError, Scene as CoreScene};
use covray_scene::{ImageSource, LoadError, SceneDesc, TextureDesc};
use numpy::prelude::*;
use numpy::{PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Number, Value};
use std::path::PathBuf;
use std::sync::Arc;

/// A built, render-ready scene (BVH, textures, lights). Immutable; share it freely between
/// threads and renders.
#[pyclass(module = "covray", name = "Scene", frozen)]
pub struct Scene {
    pub(crate) inner: Arc<CoreScene>,
}

#[pymethods]
impl Scene {
    /// Reads a scene JSON file and builds it (image paths are relative to the file's folder).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Scene> {
        load_scene(py, path)
    }

    /// Parses scene JSON text and builds it.
    #[staticmethod]
    fn from_json(py: Python<'_>, text: String) -> PyResult<Scene> {
        guarded(|| {
            let desc = py.detach(|| covray_scene::from_json_str(&text));
            build(py, desc.map_err(|e| load_error(py, e, false))?)
        })
    }

    /// Builds a scene from a dict of the JSON schema, where numpy arrays may stand for the
    /// large number lists (see the module notes in `covray`).
    #[staticmethod]
    fn from_dict(py: Python<'_>, desc: &Bound<'_, PyAny>) -> PyResult<Scene> {
        guarded(|| build(py, desc_from_dict(py, desc)?))
    }

    /// This scene through another camera and/or film (dicts of the scene schema's `camera` and
    /// `film`; `None` keeps the scene's), sharing everything built: no BVH, mesh, texture or
    /// light is rebuilt, so moving the camera or resizing a viewport costs microseconds. The
    /// integrator plan stays the build's. `resolution=(width, height)` keeps the film's other
    /// settings (its crop window scaled to the new size). Raises `SceneError` naming the bad
    /// field.
    #[pyo3(signature = (camera = None, film = None, *, resolution = None))]
    fn with_view(
        &self,
        py: Python<'_>,
        camera: Option<&Bound<'_, PyAny>>,
        film: Option<&Bound<'_, PyAny>>,
        resolution: Option<(u32, u32)>,
    ) -> PyResult<Scene> {
        guarded(|| {
            // Each part is read as the field of a scene (so errors carry its pointer); `camera`
            // is the one field a scene cannot omit.
            let part = |key: &str, value: &Bound<'_, PyAny>| -> PyResult<SceneDesc> {
                let d = PyDict::new(py);
                d.set_item("camera", PyDict::new(py))?;
                d.set_item(key, value)?;
                desc_from_dict(py, d.as_any())
            };
            let camera = match camera {
                Some(c) => part("camera", c)?.camera,
                None => self.inner.camera_desc.clone(),
            };
            let mut film = match film {
                Some(f) => part("film", f)?.film,
                None => self.inner.film.clone(),
            };
            if let Some((w, h)) = resolution {
                film.crop = film.crop.map(|[x0, y0, x1, y1]| {
                    let (sx, sy) = (w as f64 / film.width as f64, h as f64 / film.height as f64);
                    // Rounded, not widened: resizing back and forth keeps the window.
                    let lo = |v: u32, s: f64| (v as f64 * s).round() as u32;
                    let hi = |v: u32, s: f64, n: u32| ((v as f64 * s).round() as u32).clamp(1, n.max(1));
                    let (x1, y1) = (hi(x1, sx, w), hi(y1, sy, h));
                    [lo(x0, sx).min(x1 - 1), lo(y0, sy).min(y1 - 1), x1, y1]
                });
                film.width = w;
                film.height = h;
            }
            let inner = Arc::clone(&self.inner);
            built(py, py.detach(move || run_caught(move || inner.with_view(&camera, &film))))
        })
    }

    /// What the build dropped or fixed, each naming its source.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    /// Build statistics: triangles, instances, lights, textures, build time, and the
    /// integrator that will run with the reason it was chosen.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.inner.stats;
        let d = PyDict::new(py);
        d.set_item("unique_triangles", s.unique_triangles)?;
        d.set_item("placed_triangles", s.placed_triangles)?;
        d.set_item("shared_instances", s.shared_instances)?;
        d.set_item("dropped_triangles", s.dropped_triangles)?;
        d.set_item("textures_loaded", s.textures_loaded)?;
        d.set_item("textures_cached", s.textures_cached)?;
        d.set_item("area_lights", s.area_lights)?;
        d.set_item("lights", self.inner.lights.len())?;
        d.set_item("build_seconds", s.build_seconds)?;
        d.set_item("filterable_materials", s.filterable_materials)?;
        d.set_item("integrator", self.inner.plan.kind.name())?;
        d.set_item("integrator_reason", self.inner.plan.reason.as_str())?;
        Ok(d)
    }

    /// Image width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.inner.film.width
    }

    /// Image height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.inner.film.height
    }

    /// The scene's samples per pixel (a render's `spp` overrides it).
    #[getter]
    fn spp(&self) -> u32 {
        self.inner.sampler.spp
    }

    fn __repr__(&self) -> String {
        let s = &self.inner.stats;
        format!(
            "<covray.Scene {}x{}, {} triangles, {} lights, {} spp>",
            self.inner.film.width,
            self.inner.film.height,
            s.placed_triangles,
            self.inner.lights.len(),
            self.inner.sampler.spp
        )
    }
}

/// Reads a scene JSON file and builds it (image paths are relative to the file's folder).
#[pyfunction]
pub fn load_scene(py: Python<'_>, path: PathBuf) -> PyResult<Scene> {
    guarded(|| {
        let desc = py.detach(|| covray_scene::load_json(&path));
        build(py, desc.map_err(|e| load_error(py, e, false))?)
    })
}

/// Validates and builds without the GIL.
fn build(py: Python<'_>, desc: SceneDesc) -> PyResult<Scene> {
    built(py, py.detach(|| run_caught(|| CoreScene::build(&desc))))
}

/// A build's (or a new view's) outcome as a Python scene or exception: validation errors become
/// one `SceneError` listing them, a panic an `InternalError`.
fn built(py: Python<'_>, outcome: Result<Result<CoreScene, BuildError>, String>) -> PyResult<Scene> {
    match outcome {
        Ok(Ok(scene)) => Ok(Scene { inner: Arc::new(scene) }),
        Ok(Err(BuildError::Invalid(report))) => {
            let findings: Vec<Finding> = report.errors().map(|d| Finding::new(&d.at, &d.message)).collect();
            Err(scene_error(py, &findings))
        }
        Err(panic) => Err(internal_error(&panic)),
    }
}

fn load_error(py: Python<'_>, e: LoadError, generated: bool) -> PyErr {
    match e {
        LoadError::Io { path, source } => io_error(&path, &source),
        LoadError::Parse { at, message } => {
            let message = if generated { strip_position(&message) } else { &message };
            scene_error(py, &[Finding::new(serde_path_to_pointer(&at), message)])
        }
    }
}

/// The element type of a field that bypasses the JSON.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Elem {
    F32,
    U32,
}

/// An array read straight into the description.
enum Bulk {
    F32(Vec<f32>),
    U32(Vec<u32>),
}

/// A bulk field of a mesh.
#[derive(Clone, Copy, Debug)]
enum MeshField {
    Positions,
    Normals,
    Uvs,
    Tangents,
    Indices,
    FaceMaterials,
}

impl MeshField {
    fn from_name(name: &str) -> Option<MeshField> {
        Some(match name {
            "positions" => MeshField::Positions,
            "normals" => MeshField::Normals,
            "uvs" => MeshField::Uvs,
            "tangents" => MeshField::Tangents,
            "indices" => MeshField::Indices,
            "face_materials" => MeshField::FaceMaterials,
            _ => return None,
        })
    }

    fn elem(self) -> Elem {
        match self {
            MeshField::Indices | MeshField::FaceMaterials => Elem::U32,
            _ => Elem::F32,
        }
    }
}

/// Where a bulk array goes.
#[derive(Clone, Copy, Debug)]
enum Slot {
    Mesh(usize, MeshField),
    TextureData(usize),
    /// A UDIM set's tile: (texture, tile).
    TileData(usize, usize),
}

impl Slot {
    fn elem(self) -> Elem {
        match self {
            Slot::Mesh(_, f) => f.elem(),
            Slot::TextureData(_) | Slot::TileData(..) => Elem::F32,
        }
    }
}

/// One segment of the path being walked.
#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Index(usize),
}

fn pointer(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        s.push('/');
        match seg {
            Seg::Key(k) => s.push_str(&k.replace('~', "~0").replace('/', "~1")),
            Seg::Index(i) => s.push_str(&i.to_string()),
        }
    }
    s
}

/// The bulk field at `path`, if it is one.
fn bulk_slot(path: &[Seg]) -> Option<Slot> {
    match path {
        [Seg::Key(top), Seg::Index(i), Seg::Key(field)] if top == "meshes" => {
            MeshField::from_name(field).map(|f| Slot::Mesh(*i, f))
        }
        [Seg::Key(top), Seg::Index(i), Seg::Key(src), Seg::Key(inline), Seg::Key(data)]
            if top == "textures" && src == "source" && inline == "inline" && data == "data" =>
        {
            Some(Slot::TextureData(*i))
        }
        [
            Seg::Key(top),
            Seg::Index(i),
            Seg::Key(tiles),
            Seg::Index(k),
            Seg::Key(src),
            Seg::Key(inline),
            Seg::Key(data),
        ] if top == "textures"
            && tiles == "tiles"
            && src == "source"
            && inline == "inline"
            && data == "data" =>
        {
            Some(Slot::TileData(*i, *k))
        }
        _ => None,
    }
}

/// Reports at most this many conversion errors (a bad million-element list says enough).
const MAX_FINDINGS: usize = 50;

/// Deeper than any scene (the schema nests about 6 levels); stops self-containing lists.
const MAX_DEPTH: usize = 64;

struct Walker {
    path: Vec<Seg>,
    findings: Vec<Finding>,
    bulk: Vec<(Slot, Bulk)>,
}

impl Walker {
    fn fail(&mut self, message: impl Into<String>) -> Value {
        self.fail_at(pointer(&self.path), message)
    }

    fn fail_at(&mut self, at: String, message: impl Into<String>) -> Value {
        if self.findings.len() < MAX_FINDINGS {
            self.findings.push(Finding::new(at, message));
        }
        Value::Null
    }

    fn value(&mut self, o: &Bound<'_, PyAny>) -> PyResult<Value> {
        self.walk(o, true)
    }

    /// Converts `o`; `convert` allows one step through `ravel().tolist()`, `os.fspath` or
    /// `tolist()` (so an object converting to itself cannot loop).
    fn walk(&mut self, o: &Bound<'_, PyAny>, convert: bool) -> PyResult<Value> {
        if self.path.len() > MAX_DEPTH {
            return Ok(self.fail("nested too deeply (a list that contains itself?)"));
        }
        if let Some(slot) = bulk_slot(&self.path)
            && !o.is_none()
        {
            let at = pointer(&self.path);
            match read_bulk(o, slot.elem(), &at)? {
                Ok(b) => self.bulk.push((slot, b)),
                Err(f) => {
                    self.fail_at(f.at, f.message);
                }
            }
            // A placeholder the bulk array replaces after parsing.
            return Ok(Value::Array(Vec::new()));
        }
        if o.is_none() {
            Ok(Value::Null)
        } else if let Ok(b) = o.cast::<PyBool>() {
            Ok(Value::Bool(b.is_true()))
        } else if let Ok(i) = o.cast::<PyInt>() {
            if let Ok(v) = i.extract::<i64>() {
                Ok(Value::Number(v.into()))
            } else if let Ok(v) = i.extract::<u64>() {
                Ok(Value::Number(v.into()))
            } else {
                Ok(self.fail(format!("integer {i} is out of range")))
            }
        } else if let Ok(f) = o.cast::<PyFloat>() {
            let v = f.value();
            Ok(match Number::from_f64(v) {
                Some(n) => Value::Number(n),
                None => self.fail(format!("{v} is not a JSON number (must be finite)")),
            })
        } else if let Ok(s) = o.cast::<PyString>() {
            Ok(Value::String(s.to_str()?.to_owned()))
        } else if let Ok(d) = o.cast::<PyDict>() {
            let mut map = Map::new();
            for (k, v) in d.iter() {
                let Ok(key) = k.cast::<PyString>() else {
                    self.fail(format!("dict keys must be str, not {}", type_name(&k)));
                    continue;
                };
                let key = key.to_str()?.to_owned();
                self.path.push(Seg::Key(key.clone()));
                let value = self.value(&v);
                self.path.pop();
                map.insert(key, value?);
            }
            Ok(Value::Object(map))
        } else if o.is_instance_of::<PyList>() || o.is_instance_of::<PyTuple>() {
            let mut items = Vec::with_capacity(o.len()?);
            for (k, item) in o.try_iter()?.enumerate() {
                self.path.push(Seg::Index(k));
                let value = self.value(&item?);
                self.path.pop();
                items.push(value?);
            }
            Ok(Value::Array(items))
        } else if !convert {
            Ok(self.fail(format!("a {} is not a scene value", type_name(o))))
        } else if let Ok(a) = o.cast::<PyUntypedArray>() {
            // Matrices and vectors as numpy arrays: flat, in C order, like the schema's lists.
            self.walk(&a.call_method0("ravel")?.call_method0("tolist")?, false)
        } else if o.hasattr("__fspath__")? {
            let os = o.py().import("os")?;
            self.walk(&os.call_method1("fspath", (o,))?, false)
        } else if o.hasattr("tolist")? {
            // numpy scalars, array.array, memoryview.
            self.walk(&o.call_method0("tolist")?, false)
        } else {
            Ok(self.fail(format!("a {} is not a scene value", type_name(o))))
        }
    }
}

fn type_name(o: &Bound<'_, PyAny>) -> String {
    o.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// Reads a bulk field: `Ok(Err(finding))` when the value is not a suitable array.
fn read_bulk(o: &Bound<'_, PyAny>, elem: Elem, at: &str) -> PyResult<Result<Bulk, Finding>> {
    if let Ok(a) = o.cast::<PyUntypedArray>() {
        return match elem {
            Elem::F32 => f32_array(a, at).map(|r| r.map(Bulk::F32)),
            Elem::U32 => u32_array(a, at).map(|r| r.map(Bulk::U32)),
        };
    }
    let items = if o.is_instance_of::<PyList>() || o.is_instance_of::<PyTuple>() {
        o.clone()
    } else if o.hasattr("tolist")? && !o.is_instance_of::<PyString>() {
        o.call_method0("tolist")?
    } else {
        let what = if elem == Elem::F32 { "numbers" } else { "integers" };
        return Ok(Err(Finding::new(
            at,
            format!("expected a list or array of {what}, got {}", type_name(o)),
        )));
    };
    let n = items.len()?;
    Ok(match elem {
        Elem::F32 => {
            let mut v = Vec::with_capacity(n);
            for (k, item) in items.try_iter()?.enumerate() {
                let item = item?;
                match item.extract::<f32>() {
                    Ok(x) if !item.is_instance_of::<PyBool>() => v.push(x),
                    _ => {
                        let msg = format!("expected a number, got {}", type_name(&item));
                        return Ok(Err(Finding::new(format!("{at}/{k}"), msg)));
                    }
                }
            }
            Ok(Bulk::F32(v))
        }
        Elem::U32 => {
            let mut v = Vec::with_capacity(n);
            for (k, item) in items.try_iter()?.enumerate() {
                let item = item?;
                match item.extract::<u32>() {
                    Ok(x) if !item.is_instance_of::<PyBool>() => v.push(x),
                    _ => {
                        let msg = format!("expected an integer in [0, 2^32), got {}", item.repr()?);
                        return Ok(Err(Finding::new(format!("{at}/{k}"), msg)));
                    }
                }
            }
            Ok(Bulk::U32(v))
        }
    })
}

/// Copies a float32 array (any shape, any strides) into a Vec, in C order.
fn f32_array(a: &Bound<'_, PyUntypedArray>, at: &str) -> PyResult<Result<Vec<f32>, Finding>> {
    let converted;
    let a: &Bound<'_, PyAny> = if a.cast::<PyArrayDyn<f32>>().is_ok() {
        a.as_any()
    } else {
        let kind = a.dtype().kind();
        if !matches!(kind, b'f' | b'i' | b'u') {
            let msg = format!("expected a float32 array, got dtype {}", a.dtype());
            return Ok(Err(Finding::new(at, msg)));
        }
        converted = a.call_method1("astype", ("float32",))?;
        &converted
    };
    let ro = a.cast::<PyArrayDyn<f32>>()?.readonly();
    Ok(Ok(c_order_vec(&ro)))
}

/// Copies a uint32 array into a Vec, in C order; other integer dtypes are range-checked first.
fn u32_array(a: &Bound<'_, PyUntypedArray>, at: &str) -> PyResult<Result<Vec<u32>, Finding>> {
    let converted;
    let a: &Bound<'_, PyAny> = if a.cast::<PyArrayDyn<u32>>().is_ok() {
        a.as_any()
    } else {
        let kind = a.dtype().kind();
        if !matches!(kind, b'i' | b'u') {
            let msg = format!("expected a uint32 array, got dtype {}", a.dtype());
            return Ok(Err(Finding::new(at, msg)));
        }
        if a.len() > 0 {
            let flat = a.call_method0("ravel")?;
            let lo: i128 = flat.call_method0("min")?.extract()?;
            let hi: i128 = flat.call_method0("max")?.extract()?;
            for (bad, value, which) in [(lo < 0, lo, "argmin"), (hi > u32::MAX as i128, hi, "argmax")] {
                if bad {
                    let k: usize = flat.call_method0(which)?.extract()?;
                    let msg = format!("{value} is not an index in [0, 2^32)");
                    return Ok(Err(Finding::new(format!("{at}/{k}"), msg)));
                }
            }
        }
        converted = a.call_method1("astype", ("uint32",))?;
        &converted
    };
    let ro = a.cast::<PyArrayDyn<u32>>()?.readonly();
    Ok(Ok(c_order_vec(&ro)))
}

/// The elements of an array in C (row-major) order, whatever its memory layout: one copy.
pub(crate) fn c_order_vec<T: numpy::Element + Copy>(ro: &PyReadonlyArrayDyn<'_, T>) -> Vec<T> {
    // `as_slice` also accepts Fortran-contiguous arrays, whose memory order is not C order.
    match ro.as_slice() {
        Ok(s) if ro.is_c_contiguous() => s.to_vec(),
        _ => ro.as_array().iter().copied().collect(),
    }
}

/// A dict (JSON schema, numpy arrays allowed for the bulk fields) as a `SceneDesc`.
pub fn desc_from_dict(py: Python<'_>, desc: &Bound<'_, PyAny>) -> PyResult<SceneDesc> {
    if !desc.is_instance_of::<PyDict>() {
        return Err(PyTypeError::new_err(format!("a scene description is a dict, not {}", type_name(desc))));
    }
    let mut w = Walker { path: Vec::new(), findings: Vec::new(), bulk: Vec::new() };
    let value = w.value(desc)?;
    if !w.findings.is_empty() {
        return Err(scene_error(py, &w.findings));
    }
    let bulk = std::mem::take(&mut w.bulk);
    let parsed = py.detach(move || {
        let text = serde_json::to_string(&value).map_err(|e| (String::new(), e.to_string()))?;
        drop(value);
        let mut desc = covray_scene::from_json_str(&text).map_err(|e| match e {
            LoadError::Parse { at, message } => (at, message),
            other => (String::new(), other.to_string()),
        })?;
        fill_bulk(&mut desc, bulk);
        Ok(desc)
    });
    parsed.map_err(|(at, message): (String, String)| {
        scene_error(py, &[Finding::new(serde_path_to_pointer(&at), strip_position(&message))])
    })
}

fn fill_bulk(desc: &mut SceneDesc, bulk: Vec<(Slot, Bulk)>) {
    for (slot, data) in bulk {
        match (slot, data) {
            (Slot::Mesh(i, field), Bulk::F32(v)) => {
                let m = &mut desc.meshes[i];
                match field {
                    MeshField::Positions => m.positions = v,
                    MeshField::Normals => m.normals = Some(v),
                    MeshField::Uvs => m.uvs = Some(v),
                    MeshField::Tangents => m.tangents = Some(v),
                    MeshField::Indices | MeshField::FaceMaterials => unreachable!("{field:?} read as floats"),
                }
            }
            (Slot::Mesh(i, field), Bulk::U32(v)) => {
                let m = &mut desc.meshes[i];
                match field {
                    MeshField::Indices => m.indices = v,
                    MeshField::FaceMaterials => m.face_materials = Some(v),
                    _ => unreachable!("{field:?} read as integers"),
                }
            }
            (Slot::TextureData(i), Bulk::F32(v)) => {
                if let TextureDesc::Image { source: ImageSource::Inline { data, .. }, .. } =
                    &mut desc.textures[i]
                {
                    *data = v;
                }
            }
            (Slot::TileData(i, k), Bulk::F32(v)) => {
                if let TextureDesc::Udim { tiles, .. } = &mut desc.textures[i]
                    && let Some(ImageSource::Inline { data, .. }) = tiles.get_mut(k).map(|t| &mut t.source)
                {
                    *data = v;
                }
            }
            (Slot::TextureData(_) | Slot::TileData(..), Bulk::U32(_)) => {
                unreachable!("texture data read as integers")
            }
        }
    }
}

/// The process's texture cache: `max_bytes` sets its budget (0 turns it off and empties it;
/// `None` leaves it). Returns `max_bytes`, `bytes`, `entries`, `hits` and `loads`. With the
/// cache on, scenes built one after another in this process share the images (and pyramids)
/// of unchanged files: a render-farm worker loads each texture once (docs/cluster.md).
#[pyfunction]
#[pyo3(signature = (max_bytes = None))]
pub fn texture_cache<'py>(py: Python<'py>, max_bytes: Option<usize>) -> PyResult<Bound<'py, PyDict>> {
    use covray_core::texture::cache;
    let s = match max_bytes {
        Some(b) => cache::set_budget(b),
        None => cache::stats(),
    };
    let d = PyDict::new(py);
    d.set_item("max_bytes", s.max_bytes)?;
    d.set_item("bytes", s.bytes)?;
    d.set_item("entries", s.entries)?;
    d.set_item("hits", s.hits)?;
    d.set_item("loads", s.loads)?;
    Ok(d)
}
