//! The Bump node: the shading normal tilted by the slope of a height the graph computes.
//!
//! The height's operations run again at two points beside the shading point, one step along
//! each of two orthogonal directions of the geometric tangent plane (the first along ∂p/∂u),
//! with the uv moved by the same step through the surface's parametrization. The slopes are
//! the forward differences, and the normal is Cycles' (`svm_node_set_bump`, documented in the
//! Blender manual, "Bump Node"): n′ = normalize(|det| N − d sign(det) (h₁ R₁ + h₂ R₂)) with
//! R₁ = e₂ × N, R₂ = N × e₁, det = e₁ · R₁ and d the distance (negated by `invert`), then
//! normalize(s n′ + (1 − s) N) for the strength s. N is the node's normal input.
//!
//! Prefiltered (docs/pattern_graph.md, "Bump"): over a footprint the height is the filtered
//! one, so the differences give the mean slope over the footprint (filtering commutes with
//! differentiation), and the step is a quarter of the footprint's standard deviation along
//! each direction, where the filtered height is smooth; the differences, their centre included,
//! read the noise by its octave regression alone (no unscented stencil: a fifth of the work, and
//! both ends the same estimate). The slope of the detail the footprint
//! averaged away is not lost: the height's variance and slope ratio ([`Reg::rho`]) give its
//! per-axis slope variance, d² s² ρ Var / tr Σ (Σ the footprint on the tangent plane, the
//! map from surface to texture space taken as a similarity), which the output carries as the
//! normal's covariance and the material turns into lobe width, as LEAN mapping does (Olano &
//! Baker 2010). Without a footprint the step is the smallest that f32 positions resolve and
//! the normal is the point one, as Cycles computes it.

use super::{MAX_REGS, Op, PatternCtx, Program, Reg};
use covray_math::{Vec2, Vec3A};

/// The smallest step, per unit of the point's largest coordinate plus one (world units):
/// enough f32 digits survive in the position and the height difference.
const MIN_STEP: f32 = 1e-4;

/// The step against the footprint's standard deviation along it.
const STEP_OF_SIGMA: f32 = 0.25;

fn unit(v: Vec3A) -> Option<Vec3A> {
    let n = v.normalize_or_zero();
    (n != Vec3A::ZERO && n.is_finite()).then_some(n)
}

/// A unit tangent of the plane of normal `ng`: ∂p/∂u's projection, or any.
fn tangent(ng: Vec3A, dpdu: Vec3A) -> Vec3A {
    unit(dpdu - ng * ng.dot(dpdu)).unwrap_or_else(|| ng.any_orthonormal_vector())
}

/// The uv change per unit move along `e` (least squares through ∂p/∂u, ∂p/∂v; zero without
/// a parametrization).
fn uv_along(ctx: &PatternCtx, e: Vec3A) -> Vec2 {
    let (a, b, c) = (ctx.dpdu.dot(ctx.dpdu), ctx.dpdu.dot(ctx.dpdv), ctx.dpdv.dot(ctx.dpdv));
    let det = a * c - b * b;
    if !(det > 1e-12 * a * c) || !det.is_finite() {
        return Vec2::ZERO;
    }
    let (r0, r1) = (ctx.dpdu.dot(e), ctx.dpdv.dot(e));
    Vec2::new((c * r0 - b * r1) / det, (a * r1 - b * r0) / det)
}

/// eᵀ Σ e for the symmetric 3×3 `s`.
fn along(s: &[f32; 6], e: Vec3A) -> f32 {
    let [xx, xy, xz, yy, yz, zz] = *s;
    e.x * e.x * xx
        + e.y * e.y * yy
        + e.z * e.z * zz
        + 2.0 * (e.x * e.y * xy + e.x * e.z * xz + e.y * e.z * yz)
}

/// Runs the Bump `op` of program `p` at `ctx` (module docs).
pub(super) fn exec(p: &Program, op: &Op, ctx: &PatternCtx, r: &mut [Reg]) {
    let Op::Bump { deps, height, strength, distance, normal, invert, out } = op else {
        return;
    };
    let n_reg = r[*normal as usize];
    let n_in = unit(Vec3A::from(n_reg.m)).or_else(|| unit(ctx.n)).unwrap_or(Vec3A::Z);
    let ng = unit(ctx.ng).unwrap_or(n_in);
    let e1 = tangent(ng, ctx.dpdu);
    let e2 = ng.cross(e1);
    let h = r[*height as usize];
    let min_step = MIN_STEP * (1.0 + ctx.p.abs().max_element().min(1e30));
    let n = p.len();
    let mut file = [Reg::default(); MAX_REGS];
    let scratch = &mut file[..n.min(r.len())];
    // The differences read the height without the noise's unscented stencil (its regression
    // alone: a fifth of the work on partly resolved octaves), the centre included, so that
    // both ends of a difference are the same estimate of the filtered height.
    let footprint = ctx.p_cov != [0.0; 6];
    let run = |at: &PatternCtx, scratch: &mut [Reg]| {
        scratch.copy_from_slice(&r[..scratch.len()]);
        for &i in deps.iter() {
            p.step(&p.ops[i as usize], at, scratch);
        }
        scratch[*height as usize].m[0]
    };
    let quick = PatternCtx { stencil: false, ..*ctx };
    let h0 = if footprint { run(&quick, scratch) } else { h.m[0] };
    let mut slope = [0.0f32; 2];
    for (k, e) in [e1, e2].into_iter().enumerate() {
        let step = (STEP_OF_SIGMA * along(&ctx.p_cov, e).max(0.0).sqrt()).max(min_step);
        let beside = PatternCtx { uv: ctx.uv + step * uv_along(ctx, e), p: ctx.p + step * e, ..quick };
        slope[k] = (run(&beside, scratch) - h0) / step;
    }
    let s = r[*strength as usize].m[0].max(0.0);
    let d = if *invert { -r[*distance as usize].m[0] } else { r[*distance as usize].m[0] };
    let (r1, r2) = (e2.cross(n_in), n_in.cross(e1));
    let det = e1.dot(r1);
    let grad = slope[0] * r1 + slope[1] * r2;
    let tilted = unit(det.abs() * n_in - d * det.signum() * grad);
    let m = match tilted {
        Some(t) => unit(s * t + (1.0 - s) * n_in).unwrap_or(n_in),
        None => n_in,
    };
    // The averaged-away slopes as the normal's covariance on its tangent plane (module docs).
    let tr = ctx.p_cov[0] + ctx.p_cov[3] + ctx.p_cov[5];
    let var = (d * s) * (d * s) * h.rho * h.c[0] / tr;
    let var = if var > 0.0 && var.is_finite() { var } else { 0.0 };
    let mut c = n_reg.c;
    let proj = [1.0 - m.x * m.x, -m.x * m.y, -m.x * m.z, 1.0 - m.y * m.y, -m.y * m.z, 1.0 - m.z * m.z];
    for (ck, pk) in c.iter_mut().zip(proj) {
        *ck += var * pk;
    }
    r[*out as usize] = Reg { m: m.to_array(), c, rho: 0.0 };
}

#[cfg(test)]
mod tests {
    use super::super::{Program, compile};
    use super::*;
    use covray_math::rng::Pcg32;
    use covray_scene::graph::{LinkDesc, NodeDesc, SocketType};

    fn program(v: serde_json::Value) -> Program {
        let nodes: Vec<NodeDesc> = serde_json::from_value(v).expect("nodes");
        let link = LinkDesc { node: "b".into(), output: None };
        compile(&nodes, &[(link, SocketType::Vector)], &super::super::TextureIndex::none()).expect("compiles")
    }

    fn run(p: &Program, ctx: &PatternCtx) -> Reg {
        let mut regs = vec![Reg::default(); p.len()];
        p.run(ctx, &mut regs);
        regs[p.outputs[0] as usize]
    }

    fn close(a: Vec3A, b: Vec3A, tol: f32) -> bool {
        (a - b).length() < tol
    }

    /// h = 0.3 x − 0.5 y + 0.2 z from the position; the bump's normal is N − d ∇ₛh normalized,
    /// ∇ₛh the gradient's projection on the tangent plane.
    #[test]
    fn a_linear_height_tilts_the_normal_by_its_surface_gradient() {
        let p = program(serde_json::json!([
            {"id": "tc", "type": "texture_coordinate"},
            {"id": "xyz", "type": "separate_xyz", "inputs": {"vector": {"node": "tc", "output": "position"}}},
            {"id": "ax", "type": "math", "inputs": {"a": {"node": "xyz", "output": "x"}, "b": 0.3}, "params": {"operation": "multiply"}},
            {"id": "by", "type": "math", "inputs": {"a": {"node": "xyz", "output": "y"}, "b": -0.5, "c": {"node": "ax"}}, "params": {"operation": "multiply_add"}},
            {"id": "h", "type": "math", "inputs": {"a": {"node": "xyz", "output": "z"}, "b": 0.2, "c": {"node": "by"}}, "params": {"operation": "multiply_add"}},
            {"id": "b", "type": "bump", "inputs": {"height": {"node": "h"}, "distance": 2.0}}
        ]));
        let n = Vec3A::new(0.3, -0.2, 1.0).normalize();
        let mut ctx = PatternCtx::point(Vec2::ZERO, Vec3A::new(0.4, 1.1, -0.3), n);
        ctx.dpdu = Vec3A::new(1.0, 0.0, -0.3);
        let g = Vec3A::new(0.3, -0.5, 0.2);
        let gs = g - n * n.dot(g);
        let want = (n - 2.0 * gs).normalize();
        let got = Vec3A::from(run(&p, &ctx).m);
        assert!(close(got, want, 1e-3), "{got} vs {want}");
        // invert tilts the other way; strength 0 keeps the normal; with no footprint the
        // point evaluation hands the lobe nothing.
        assert_eq!(run(&p, &ctx).c, [0.0; 6]);
        let inv = program(serde_json::json!([
            {"id": "tc", "type": "texture_coordinate"},
            {"id": "xyz", "type": "separate_xyz", "inputs": {"vector": {"node": "tc", "output": "position"}}},
            {"id": "b", "type": "bump", "inputs": {"height": {"node": "xyz", "output": "x"}, "strength": 0.0}}
        ]));
        assert!(close(Vec3A::from(run(&inv, &ctx).m), n, 1e-6));
    }

    /// A height of the uv: h = 3 u on a parametrized plane whose ∂p/∂u, ∂p/∂v are skewed, so
    /// that ∇ₛu is the dual basis vector, not ∂p/∂u.
    #[test]
    fn a_uv_height_steps_through_the_parametrization() {
        let p = program(serde_json::json!([
            {"id": "tc", "type": "texture_coordinate"},
            {"id": "uv", "type": "separate_xyz", "inputs": {"vector": {"node": "tc", "output": "uv"}}},
            {"id": "h", "type": "math", "inputs": {"a": {"node": "uv", "output": "x"}, "b": 3.0}, "params": {"operation": "multiply"}},
            {"id": "b", "type": "bump", "inputs": {"height": {"node": "h"}}, "params": {"invert": true}}
        ]));
        let mut ctx = PatternCtx::point(Vec2::new(0.2, 0.7), Vec3A::new(1.0, 2.0, 0.0), Vec3A::Z);
        ctx.dpdu = Vec3A::new(2.0, 0.5, 0.0);
        ctx.dpdv = Vec3A::new(0.0, 1.0, 0.0);
        // ∇u: the vector g in the plane with g·dpdu = 1, g·dpdv = 0: g = (0.5, 0, 0).
        let want = (Vec3A::Z + 3.0 * Vec3A::new(0.5, 0.0, 0.0)).normalize(); // inverted
        let got = Vec3A::from(run(&p, &ctx).m);
        assert!(close(got, want, 1e-3), "{got} vs {want}");
    }

    #[test]
    fn a_constant_height_passes_the_normal_through() {
        let p = program(serde_json::json!([
            {"id": "b", "type": "bump", "inputs": {"height": 0.4, "normal": [0.0, 0.6, 0.8]}}
        ]));
        assert!(p.ops.is_empty(), "{:?}", p.ops);
        let got = run(&p, &PatternCtx::point(Vec2::ZERO, Vec3A::ZERO, Vec3A::Z));
        assert_eq!(got.m, [0.0, 0.6, 0.8]);
    }

    /// Over a footprint many noise cells wide, the bumped normal is nearly the surface's and
    /// the slope variance it hands the lobe is the variance of the point bump's slopes over
    /// that footprint (Monte Carlo), within the approximations of the slope ratio.
    #[test]
    fn a_footprint_turns_fine_bumps_into_slope_variance() {
        let p = program(serde_json::json!([
            {"id": "tc", "type": "texture_coordinate"},
            {"id": "n", "type": "noise", "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 40.0, "detail": 4.0}},
            {"id": "b", "type": "bump", "inputs": {"height": {"node": "n"}, "distance": 0.02}}
        ]));
        let sigma = 0.2f32; // 8 noise cells
        let mut ctx = PatternCtx::point(Vec2::ZERO, Vec3A::new(0.31, -0.47, 0.0), Vec3A::Z);
        ctx.dpdu = Vec3A::X;
        ctx.dpdv = Vec3A::Y;
        let filtered = PatternCtx { p_cov: [sigma * sigma, 0.0, 0.0, sigma * sigma, 0.0, 0.0], ..ctx };
        let f = run(&p, &filtered);
        let predicted = 0.5 * (f.c[0] + f.c[3]);
        let (mut sx, mut sy, mut sxx, mut syy) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut rng = Pcg32::new(5, 1);
        let k = 4000;
        let gauss = |rng: &mut Pcg32| {
            let (u1, u2) = (rng.next_f32().max(1e-7), rng.next_f32());
            (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
        };
        for _ in 0..k {
            let q = ctx.p + sigma * Vec3A::new(gauss(&mut rng), gauss(&mut rng), 0.0);
            let m = Vec3A::from(run(&p, &PatternCtx { p: q, ..ctx }).m);
            let (x, y) = ((m.x / m.z) as f64, (m.y / m.z) as f64);
            sx += x;
            sy += y;
            sxx += x * x;
            syy += y * y;
        }
        let kf = k as f64;
        let measured = 0.5 * ((sxx / kf - (sx / kf).powi(2)) + (syy / kf - (sy / kf).powi(2)));
        let ratio = predicted as f64 / measured;
        assert!((0.6..1.6).contains(&ratio), "slope variance {predicted} vs Monte Carlo {measured}");
        let m = Vec3A::from(f.m);
        assert!(m.z > 0.99, "the filtered normal stays near the surface's: {m}");
        assert!(f.m.iter().all(|x| x.is_finite()));
    }
}
