//! `covray._native._evaluate_pattern`: a material's pattern graph evaluated at given points,
//! outside any render (for look development and for tests against other implementations).

use crate::errors::{SceneError, guarded};
use covray_core::pattern::{MAX_OUTPUTS, PatternCtx, Reg, compile};
use covray_math::{Vec2, Vec3A};
use covray_scene::graph::{LinkDesc, NodeDesc, node_spec};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

fn rows<'a>(
    a: &'a Option<PyReadonlyArray2<'a, f32>>,
    width: usize,
    n: usize,
    what: &str,
) -> PyResult<Option<numpy::ndarray::ArrayView2<'a, f32>>> {
    let Some(a) = a else { return Ok(None) };
    let v = a.as_array();
    if v.ncols() != width || v.nrows() != n {
        return Err(PyValueError::new_err(format!(
            "{what} must have shape ({n}, {width}), not {:?}",
            v.shape()
        )));
    }
    Ok(Some(v))
}

/// The mean and per-component variance arrays of an evaluation.
type MeanAndVariance<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<f32>>);

/// Evaluates output `output_json` (a link, JSON) of the nodes `nodes_json` (JSON) at `n`
/// points; returns the mean and the per-component variance, each `(n, 1)` for a float output
/// and `(n, 3)` otherwise. Absent arrays are zero (a point evaluation without footprints);
/// the normal defaults to +z and is also the geometric normal; `dpdu`, `dpdv` are the surface
/// derivatives a Bump steps along (absent: no parametrization); `textures_json` the scene
/// textures `texture` nodes read (JSON list).
#[pyfunction]
#[pyo3(signature = (nodes_json, output_json, n, uv=None, position=None, normal=None, uv_cov=None, position_cov=None, dpdu=None, dpdv=None, textures_json=None))]
#[allow(clippy::too_many_arguments)]
pub fn _evaluate_pattern<'py>(
    py: Python<'py>,
    nodes_json: &str,
    output_json: &str,
    n: usize,
    uv: Option<PyReadonlyArray2<'py, f32>>,
    position: Option<PyReadonlyArray2<'py, f32>>,
    normal: Option<PyReadonlyArray2<'py, f32>>,
    uv_cov: Option<PyReadonlyArray2<'py, f32>>,
    position_cov: Option<PyReadonlyArray2<'py, f32>>,
    dpdu: Option<PyReadonlyArray2<'py, f32>>,
    dpdv: Option<PyReadonlyArray2<'py, f32>>,
    textures_json: Option<&str>,
) -> PyResult<MeanAndVariance<'py>> {
    guarded(|| {
        let nodes: Vec<NodeDesc> = serde_json::from_str(nodes_json)
            .map_err(|e| SceneError::new_err(format!("the nodes are not a list of pattern nodes: {e}")))?;
        let output: LinkDesc = serde_json::from_str(output_json)
            .map_err(|e| SceneError::new_err(format!("the output is not a link {{\"node\": id}}: {e}")))?;
        let report = covray_scene::validate_nodes(&nodes, &output);
        if report.has_errors() {
            let lines: Vec<String> = report.errors().map(|d| d.to_string()).collect();
            return Err(SceneError::new_err(lines.join("\n")));
        }
        let j = nodes.iter().position(|x| x.id == output.node).unwrap_or(0);
        let ty = node_spec(&nodes[j].kind)
            .and_then(|s| s.output(output.output.as_deref()))
            .map(|(_, t)| t)
            .ok_or_else(|| SceneError::new_err("unknown output"))?;
        let descs: Vec<covray_scene::TextureDesc> = match textures_json {
            Some(t) => serde_json::from_str(t).map_err(|e| {
                SceneError::new_err(format!("the textures are not a list of scene textures: {e}"))
            })?,
            None => Vec::new(),
        };
        let (textures, index, warnings) = covray_core::scene::pattern_textures(&descs, &nodes);
        if !warnings.is_empty() {
            return Err(SceneError::new_err(warnings.join("\n")));
        }
        let program = compile(&nodes, &[(output, ty)], &index.index())
            .map_err(|e| SceneError::new_err(format!("node `{}`: {}", e.node, e.message)))?;
        let (uv, position, normal) =
            (rows(&uv, 2, n, "uv")?, rows(&position, 3, n, "position")?, rows(&normal, 3, n, "normal")?);
        let (uv_cov, position_cov) =
            (rows(&uv_cov, 3, n, "uv_cov")?, rows(&position_cov, 6, n, "position_cov")?);
        let (dpdu, dpdv) = (rows(&dpdu, 3, n, "dpdu")?, rows(&dpdv, 3, n, "dpdv")?);
        let width = ty.width();
        let (mut mean, mut var) = (Array2::<f32>::zeros((n, width)), Array2::<f32>::zeros((n, width)));
        let mut out = [Reg::default(); MAX_OUTPUTS];
        for i in 0..n {
            let get3 = |a: &Option<numpy::ndarray::ArrayView2<'_, f32>>, d: [f32; 3]| {
                a.as_ref().map_or(d, |a| [a[[i, 0]], a[[i, 1]], a[[i, 2]]])
            };
            let n_i = Vec3A::from(get3(&normal, [0.0, 0.0, 1.0]));
            let ctx = PatternCtx {
                uv: uv.as_ref().map_or(Vec2::ZERO, |a| Vec2::new(a[[i, 0]], a[[i, 1]])),
                uv_cov: uv_cov.as_ref().map_or([0.0; 3], |a| [a[[i, 0]], a[[i, 1]], a[[i, 2]]]),
                p: Vec3A::from(get3(&position, [0.0; 3])),
                p_cov: position_cov.as_ref().map_or([0.0; 6], |a| std::array::from_fn(|k| a[[i, k]])),
                n: n_i,
                ng: n_i,
                dpdu: Vec3A::from(get3(&dpdu, [0.0; 3])),
                dpdv: Vec3A::from(get3(&dpdv, [0.0; 3])),
                tangent: Vec3A::ZERO,
                textures: &textures,
                stencil: true,
                attrs: Default::default(),
            };
            program.run_outputs(&ctx, &mut out);
            for k in 0..width {
                mean[[i, k]] = out[0].m[k];
                var[[i, k]] = out[0].c[[0, 3, 5][k]];
            }
        }
        Ok((mean.into_pyarray(py), var.into_pyarray(py)))
    })
}
