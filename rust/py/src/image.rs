//! Developed films as numpy arrays (`float32`, shape `(H, W, C)`, row 0 at the top), and
//! writing them to files.

use crate::errors::{guarded, internal_error, output_error, run_caught};
use crate::scene::c_order_vec;
use covray_core::film::Layer;
use covray_core::film_io::{self, Part};
use covray_core::output::{
    DEFAULT_LAYER, ExrLayer, ExrOptions, MAX_CHANNELS, check_exr_layers, default_channels, write_exr,
    write_exr_layers, write_png_preview,
};
use covray_core::render::RenderStats;
use numpy::ndarray::Array3;
use numpy::prelude::*;
use numpy::{PyArray3, PyArrayDyn};
use pyo3::exceptions::{PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use std::path::PathBuf;

/// A layer's name, channel names and pixels.
type NamedArray = (&'static str, &'static [&'static str], Py<PyArray3<f32>>);

/// The developed layers of one render and its statistics.
#[pyclass(module = "covray", name = "RenderResult", frozen)]
pub struct RenderResult {
    width: u32,
    height: u32,
    /// Name, channel names and pixels of each layer, in the core's order.
    layers: Vec<NamedArray>,
    pub(crate) stats: RenderStats,
    /// The sums, kept by renders of a sample range so that they can merge and travel.
    part: Option<Box<Part>>,
}

impl RenderResult {
    /// Moves the developed layers into numpy arrays (no copy).
    pub fn new(
        py: Python<'_>,
        width: u32,
        height: u32,
        layers: Vec<Layer>,
        stats: RenderStats,
    ) -> PyResult<Self> {
        let (w, h) = (width as usize, height as usize);
        let mut out = Vec::with_capacity(layers.len());
        for l in layers {
            let shape = (h, w, l.channels.len());
            let a = Array3::from_shape_vec(shape, l.data)
                .map_err(|e| internal_error(&format!("layer {} does not fit {shape:?}: {e}", l.name)))?;
            out.push((l.name, l.channels, a.into_pyarray(py).unbind()));
        }
        Ok(RenderResult { width, height, layers: out, stats, part: None })
    }

    /// Attaches the sums a sample-range render kept.
    pub fn with_part(mut self, part: Option<Box<Part>>) -> Self {
        self.part = part;
        self
    }

    /// A result developed from `part` (its sums kept).
    fn from_part(py: Python<'_>, part: Part) -> PyResult<Self> {
        let (w, h) = (part.film.width, part.film.height);
        let layers = py.detach(|| part.film.develop());
        Ok(RenderResult::new(py, w, h, layers, part.stats.clone())?.with_part(Some(Box::new(part))))
    }

    fn part(&self) -> PyResult<&Part> {
        self.part.as_deref().ok_or_else(|| {
            PyValueError::new_err(
                "this result holds developed layers only; render with samples=(first, count) to keep the \
                 sums that merge",
            )
        })
    }

    /// The layers' current contents (a caller may have edited the arrays) as core layers.
    fn core_layers(&self, py: Python<'_>, only: Option<&str>) -> PyResult<Vec<Layer>> {
        let mut out = Vec::new();
        for (name, channels, array) in &self.layers {
            if only.is_some_and(|o| o != *name) {
                continue;
            }
            let a = array.bind(py);
            let want = [self.height as usize, self.width as usize, channels.len()];
            if a.shape() != want {
                return Err(PyValueError::new_err(format!(
                    "layer {name} has been reshaped to {:?}; expected {want:?}",
                    a.shape()
                )));
            }
            let ro = a
                .cast::<PyArrayDyn<f32>>()
                .map_err(|e| PyValueError::new_err(format!("layer {name}: {e}")))?;
            let data = c_order_vec(&ro.readonly());
            out.push(Layer { name, channels, data });
        }
        Ok(out)
    }
}

/// The stats of a render as a dict.
pub fn stats_dict<'py>(py: Python<'py>, s: &RenderStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("seconds", s.seconds)?;
    d.set_item("samples", s.samples)?;
    d.set_item("samples_per_second", s.samples_per_second())?;
    d.set_item("threads", s.threads)?;
    d.set_item("cancelled", s.cancelled)?;
    d.set_item("camera_rays", s.counters.camera_rays)?;
    d.set_item("extension_rays", s.counters.extension_rays)?;
    d.set_item("shadow_rays", s.counters.shadow_rays)?;
    d.set_item("rejected", s.counters.rejected)?;
    d.set_item("refiltered_connections", s.counters.refiltered)?;
    d.set_item("psd_repairs", s.counters.psd_repairs)?;
    d.set_item("clamped_covariances", s.counters.clamped)?;
    let l = &s.counters.lookups;
    d.set_item("lookups_nearest", l.nearest)?;
    d.set_item("lookups_bilinear", l.bilinear)?;
    d.set_item("lookups_trilinear", l.trilinear)?;
    d.set_item("lookups_ewa", l.ewa)?;
    d.set_item("ewa_taps", l.ewa_taps)?;
    Ok(d)
}

#[pymethods]
impl RenderResult {
    /// Layer name → `float32` array of shape `(height, width, channels)`, row 0 at the top:
    /// `beauty` (RGBA), `albedo` (RGB), `normal` (XYZ), `depth` (Z), `variance` (RGB).
    /// The arrays are this result's own: edits show in later `write_exr`/`write_png` calls.
    #[getter]
    fn layers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, _, a) in &self.layers {
            d.set_item(*name, a.bind(py))?;
        }
        Ok(d)
    }

    /// Layer name → its channel names (`("R", "G", "B", "A")` for `beauty`, …).
    #[getter]
    fn channels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, channels, _) in &self.layers {
            d.set_item(*name, PyTuple::new(py, channels.iter())?)?;
        }
        Ok(d)
    }

    /// Sampling time and counts: `seconds`, `samples`, `samples_per_second`, `threads`,
    /// `cancelled`, `camera_rays`, `extension_rays`, `shadow_rays`, `rejected`,
    /// `refiltered_connections` (cbdpt), `psd_repairs` and `clamped_covariances` (covariance
    /// safeguards that fired), and texture lookups by the kind they ended up as:
    /// `lookups_nearest`, `lookups_bilinear`, `lookups_trilinear`, `lookups_ewa`, and
    /// `ewa_taps`, the texels the EWA lookups weighted.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        stats_dict(py, &self.stats)
    }

    /// Image width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.height
    }

    /// The named layer's array (as in `layers`).
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray3<f32>>> {
        self.layers
            .iter()
            .find(|(n, _, _)| *n == name)
            .map(|(_, _, a)| a.bind(py).clone())
            .ok_or_else(|| PyKeyError::new_err(name.to_string()))
    }

    /// Writes every layer to one multi-layer OpenEXR file (beauty as `R G B A`, the others as
    /// `<layer>.<channel>`, float32, ZIP).
    fn write_exr(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        guarded(|| {
            let layers = self.core_layers(py, None)?;
            let (w, h) = (self.width, self.height);
            match py.detach(|| run_caught(|| write_exr(&path, w, h, &layers))) {
                Ok(Ok(())) => Ok(()),
                Ok(Err(e)) => Err(output_error(py, &path, e.0)),
                Err(panic) => Err(internal_error(&panic)),
            }
        })
    }

    /// Writes the beauty layer as an 8-bit sRGB PNG, scaled by `exposure` and clamped.
    #[pyo3(signature = (path, exposure = 1.0))]
    fn write_png(&self, py: Python<'_>, path: PathBuf, exposure: f32) -> PyResult<()> {
        guarded(|| {
            let layers = self.core_layers(py, Some("beauty"))?;
            let (w, h) = (self.width, self.height);
            match py.detach(|| run_caught(|| write_png_preview(&path, w, h, &layers[0], exposure))) {
                Ok(Ok(())) => Ok(()),
                Ok(Err(e)) => Err(output_error(py, &path, e.0)),
                Err(panic) => Err(internal_error(&panic)),
            }
        })
    }

    /// The sample index ranges `[(first, count), ...]` this result sums, or `None` for a
    /// whole-frame render (which keeps no sums).
    #[getter]
    fn sample_ranges(&self) -> Option<Vec<(u32, u32)>> {
        self.part.as_ref().map(|p| p.ranges.clone())
    }

    /// The result of all of `parts` (results of disjoint sample ranges of one frame, rendered
    /// anywhere): their sums added in the order given, then developed. Raises `ValueError` if
    /// one keeps no sums, if they come from different frames (size, spp, seed, integrator), or
    /// if their sample ranges overlap.
    #[staticmethod]
    fn merged(py: Python<'_>, parts: Vec<PyRef<'_, RenderResult>>) -> PyResult<RenderResult> {
        guarded(|| {
            let Some((first, rest)) = parts.split_first() else {
                return Err(PyValueError::new_err("merged() needs at least one result"));
            };
            let mut acc = first.part()?.clone();
            for (k, r) in rest.iter().enumerate() {
                let p = r.part()?;
                py.detach(|| acc.merge(p))
                    .map_err(|e| PyValueError::new_err(format!("cannot merge result {}: {e}", k + 1)))?;
            }
            RenderResult::from_part(py, acc)
        })
    }

    /// The kept sums and statistics as bytes (what pickling sends), for `from_bytes` in another
    /// covray process of this version.
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let p = self.part()?;
        let bytes = py.detach(|| film_io::encode(p));
        Ok(PyBytes::new(py, &bytes))
    }

    /// A result from `to_bytes` output. Raises `ValueError` on bytes that are not one.
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &[u8]) -> PyResult<RenderResult> {
        guarded(|| {
            let part = py
                .detach(|| film_io::decode(data))
                .map_err(|e| PyValueError::new_err(format!("RenderResult.from_bytes: {e}")))?;
            RenderResult::from_part(py, part)
        })
    }

    /// Pickling (to ship a sample-range result between processes) carries the sums.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let bytes = slf.get().to_bytes(py).map_err(|_| {
            PyTypeError::new_err(
                "only results of a sample range (render(..., samples=(first, count))) can be pickled: \
                 a whole-frame result keeps no sums; write it with write_exr instead",
            )
        })?;
        Ok((slf.get_type().getattr("from_bytes")?, (bytes,)))
    }

    fn __repr__(&self) -> String {
        format!(
            "<covray.RenderResult {}x{}, {} samples in {:.3}s{}>",
            self.width,
            self.height,
            self.stats.samples,
            self.stats.seconds,
            if self.stats.cancelled { ", cancelled" } else { "" }
        )
    }
}

/// The Python type name of `o`, for messages.
fn py_type_name(o: &Bound<'_, PyAny>) -> String {
    o.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// An image given to [`write_exr_images`]: its name, channel names and interleaved values.
struct OwnedImage {
    name: String,
    channels: Vec<String>,
    data: Vec<f32>,
}

/// Writes named images to one multi-layer OpenEXR file.
///
/// `images` maps a layer name to an array of shape `(height, width)` or `(height, width, C)`
/// with C ≤ 4, row 0 at the top (any real dtype; stored as float32). Channel names come from
/// `channels[name]`, else from the pass (`beauty` R G B A, `normal` X Y Z, `footprint0` major
/// minor angle, …; docs/aovs.md), else `X`, `X Y`, `R G B`, `R G B A` by count. The layer
/// named `default_layer` is written with bare channel names (`R G B A`), every other as
/// `<layer>.<channel>`; `default_layer=None` prefixes them all. `metadata` (values turned into
/// strings) goes into the header beside the per-layer colour space and units.
#[pyfunction]
#[pyo3(name = "write_exr", signature = (path, images, metadata = None, *, channels = None, default_layer = Some(DEFAULT_LAYER.to_string())))]
pub fn write_exr_images(
    py: Python<'_>,
    path: PathBuf,
    images: &Bound<'_, PyDict>,
    metadata: Option<&Bound<'_, PyDict>>,
    channels: Option<&Bound<'_, PyDict>>,
    default_layer: Option<String>,
) -> PyResult<()> {
    guarded(|| {
        if images.is_empty() {
            return Err(PyValueError::new_err("write_exr: images is empty; give at least one layer"));
        }
        let np = py.import("numpy")?;
        let float32 = np.getattr("float32")?;
        let mut owned = Vec::with_capacity(images.len());
        let mut size: Option<(usize, usize, String)> = None;
        for (key, value) in images.iter() {
            let name: String = key.extract().map_err(|_| {
                PyTypeError::new_err(format!("image names are str, not {}", py_type_name(&key)))
            })?;
            let kw = PyDict::new(py);
            kw.set_item("dtype", &float32)?;
            let arr = np.getattr("asarray")?.call((&value,), Some(&kw)).map_err(|e| {
                PyTypeError::new_err(format!("image {name}: not convertible to a float32 array: {e}"))
            })?;
            let arr = arr
                .cast::<PyArrayDyn<f32>>()
                .map_err(|e| PyTypeError::new_err(format!("image {name}: {e}")))?
                .clone();
            let shape = arr.shape().to_vec();
            let (h, w, c) = match shape.as_slice() {
                [h, w] => (*h, *w, 1),
                [h, w, c] => (*h, *w, *c),
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "image {name} has shape {shape:?}; expected (height, width) or (height, width, channels)"
                    )));
                }
            };
            if c == 0 || c > MAX_CHANNELS {
                return Err(PyValueError::new_err(format!(
                    "image {name} has {c} channels; an EXR layer has 1 to {MAX_CHANNELS} (split it into several layers)"
                )));
            }
            match &size {
                Some((h0, w0, first)) if (*h0, *w0) != (h, w) => {
                    return Err(PyValueError::new_err(format!(
                        "image {name} is {w}x{h} but {first} is {w0}x{h0}; every layer of one file has the same size"
                    )));
                }
                None => size = Some((h, w, name.clone())),
                _ => {}
            }
            let names: Vec<String> = match channels.map(|d| d.get_item(&name)).transpose()?.flatten() {
                Some(list) => list.extract().map_err(|_| {
                    PyTypeError::new_err(format!("channels[{name:?}] must be a sequence of str"))
                })?,
                None => default_channels(&name, c)
                    .ok_or_else(|| {
                        PyValueError::new_err(format!(
                            "image {name} has {c} channels, more than the pass has; name them with channels={{{name:?}: [...]}}"
                        ))
                    })?
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
            };
            if names.len() != c {
                return Err(PyValueError::new_err(format!(
                    "image {name} has {c} channels but channels[{name:?}] names {}",
                    names.len()
                )));
            }
            let data = c_order_vec(&arr.readonly());
            owned.push(OwnedImage { name, channels: names, data });
        }
        let mut meta = Vec::new();
        if let Some(m) = metadata {
            for (k, v) in m.iter() {
                let k: String = k.extract().map_err(|_| {
                    PyTypeError::new_err(format!("metadata keys are str, not {}", py_type_name(&k)))
                })?;
                meta.push((k, v.str()?.to_string()));
            }
        }
        let (h, w) = size.map(|(h, w, _)| (h, w)).unwrap_or((0, 0));
        let (w, h) = (
            u32::try_from(w).map_err(|_| PyValueError::new_err("image too wide"))?,
            u32::try_from(h).map_err(|_| PyValueError::new_err("image too tall"))?,
        );
        let layers: Vec<ExrLayer<'_>> = owned
            .iter()
            .map(|o| ExrLayer {
                name: &o.name,
                channels: o.channels.iter().map(String::as_str).collect(),
                data: &o.data,
            })
            .collect();
        let opts = ExrOptions { default_layer: default_layer.as_deref(), metadata: &meta };
        check_exr_layers(w, h, &layers, &opts).map_err(PyValueError::new_err)?;
        match py.detach(|| run_caught(|| write_exr_layers(&path, w, h, &layers, &opts))) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(output_error(py, &path, e.0)),
            Err(panic) => Err(internal_error(&panic)),
        }
    })
}
