//! The covariance operators, one function each (THEORY.md §3 steps 1–5, §4.2, §10).

use covray_math::DVec3;
use covray_math::sym::{Mat2d, Mat4d, Sym2, Sym4, mul, scale2};

/// |n·e_z| is clamped to at least this at grazing incidence (THEORY.md §10).
pub const COS_MIN: f64 = 1e-3;

/// Largest variance any entry may reach (in scene units² or rad²): a footprint wider than this
/// is meaningless and only invites overflow.
pub const VAR_MAX: f64 = 1e12;

thread_local! {
    /// (PSD repairs, clamped covariances) on this thread since the last [`take_events`].
    static EVENTS: std::cell::Cell<(u64, u64)> = const { std::cell::Cell::new((0, 0)) };
}

/// The numerical safeguards that fired on this thread since the last call (PSD repairs of a
/// covariance that rounding had made indefinite; covariances with non-finite or out-of-range
/// entries clamped), and resets them. The render loop adds them to its counters per tile.
pub fn take_events() -> (u64, u64) {
    EVENTS.with(|e| e.replace((0, 0)))
}

#[cold]
fn note(repair: bool, clamp: bool) {
    EVENTS.with(|e| {
        let (r, c) = e.get();
        e.set((r + repair as u64, c + clamp as u64));
    });
}

/// The primal covariance around a ray and the ray's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayCov {
    /// Covariance of (x, y, u, v).
    pub s: Sym4,
    /// e_x, e_y, e_z (unit, right-handed); e_z is the propagation direction.
    pub frame: [DVec3; 3],
}

/// A surface's local frame: tangents t₁, t₂ and normal n (unit, orthogonal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceFrame {
    /// First tangent.
    pub t1: DVec3,
    /// Second tangent.
    pub t2: DVec3,
    /// Normal.
    pub n: DVec3,
}

/// An orthonormal frame with `z` as e_z (Duff et al. 2017, as `Frame::from_z`).
pub fn ray_frame(z: DVec3) -> [DVec3; 3] {
    let sign = 1.0f64.copysign(z.z);
    let a = -1.0 / (sign + z.z);
    let b = z.x * z.y * a;
    let x = DVec3::new(1.0 + sign * z.x * z.x * a, sign * b, -sign * z.x);
    let y = DVec3::new(b, sign + z.y * z.y * a, -z.y);
    [x, y, z]
}

/// D(e) = diag(J_pos, J_dir): ray coordinates (x, y, u, v) in frame `e` → surface phase space
/// (p, a) (THEORY.md §3, "Jacobians from 3D vectors"); |det J_pos · det J_dir| = 1.
pub fn ray_to_surface_blocks(e: &[DVec3; 3], f: &SurfaceFrame) -> (Mat2d, Mat2d) {
    let t = [f.t1, f.t2];
    let mut nz = f.n.dot(e[2]);
    if nz.abs() < COS_MIN {
        nz = COS_MIN.copysign(if nz == 0.0 { 1.0 } else { nz });
    }
    let mut jp = [[0.0; 2]; 2];
    let mut jd = [[0.0; 2]; 2];
    for i in 0..2 {
        let tz = t[i].dot(e[2]) / nz;
        for j in 0..2 {
            let tij = t[i].dot(e[j]);
            jp[i][j] = tij - f.n.dot(e[j]) * tz;
            jd[i][j] = tij;
        }
    }
    (jp, jd)
}

/// [`ray_to_surface_blocks`] as one 4×4 matrix.
pub fn ray_to_surface(e: &[DVec3; 3], f: &SurfaceFrame) -> Mat4d {
    block_diag(ray_to_surface_blocks(e, f))
}

fn block_diag((p, q): (Mat2d, Mat2d)) -> Mat4d {
    let mut m = [[0.0; 4]; 4];
    for i in 0..2 {
        for j in 0..2 {
            m[i][j] = p[i][j];
            m[2 + i][2 + j] = q[i][j];
        }
    }
    m
}

fn inv2(a: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let inv = if det.abs() > 1e-300 { 1.0 / det } else { 0.0 };
    [[a[1][1] * inv, -a[0][1] * inv], [-a[1][0] * inv, a[0][0] * inv]]
}

/// D(e)⁻¹ as its two diagonal blocks, by closed-form 2×2 inverses.
pub fn surface_to_ray_blocks(e: &[DVec3; 3], f: &SurfaceFrame) -> (Mat2d, Mat2d) {
    let (jp, jd) = ray_to_surface_blocks(e, f);
    (inv2(jp), inv2(jd))
}

/// D(e)⁻¹ as one 4×4 matrix.
pub fn surface_to_ray(e: &[DVec3; 3], f: &SurfaceFrame) -> Mat4d {
    block_diag(surface_to_ray_blocks(e, f))
}

impl RayCov {
    /// Free-space travel by `d` (P §4.2): x ← x + d u, so S ← T S Tᵀ with T = [[I, dI], [0, I]].
    pub fn travel(&mut self, d: f64) {
        self.s = clamp_entries(self.s.congruence_travel(d));
    }

    /// Step 1: the covariance in the surface phase space of frame `f`.
    pub fn to_surface(&self, f: &SurfaceFrame) -> Sym4 {
        let (p, q) = ray_to_surface_blocks(&self.frame, f);
        clamp_entries(self.s.congruence_block_diag(&p, &q))
    }

    /// Step 5: back to ray coordinates around the outgoing direction `wo` (unit, propagation
    /// direction). The transverse frame around `wo` is arbitrary; footprints do not depend on it.
    pub fn from_surface(s_surf: &Sym4, f: &SurfaceFrame, wo: DVec3) -> RayCov {
        let frame = ray_frame(wo);
        let (p, q) = surface_to_ray_blocks(&frame, f);
        let s = clamp_entries(s_surf.congruence_block_diag(&p, &q));
        let (s, repaired) = s.psd_repair();
        if repaired {
            note(true, false);
        }
        RayCov { s, frame }
    }
}

/// The spatial footprint, in the surface frame `at` a distance `dist` along the unit
/// propagation direction `wo`, of the surface-phase-space covariance `s_surf` in frame `f`:
/// [`RayCov::from_surface`], [`RayCov::travel`], [`RayCov::to_surface`] and [`footprint`]
/// composed into one 2×4 map, J_pos(at) · [P, dist · Q] with (P, Q) the surface→ray blocks
/// around `wo`, so that only the 2×2 block the footprint needs is formed. Equal to the
/// three 4×4 congruences where those need no repair (they clamp entries and repair PSD-ness
/// of the intermediate 4×4 matrices; here the result is a congruence of `s_surf` itself).
pub fn footprint_along(s_surf: &Sym4, f: &SurfaceFrame, wo: DVec3, dist: f64, at: &SurfaceFrame) -> Sym2 {
    let frame = ray_frame(wo);
    let (p, q) = surface_to_ray_blocks(&frame, f);
    let (jp, _) = ray_to_surface_blocks(&frame, at);
    s_surf.project(&mul(&jp, &p), &scale2(&mul(&jp, &q), dist))
}

/// Step 2: the spatial footprint at the vertex, the primal 2×2 marginal S_s[p, p] in (t₁, t₂).
pub fn footprint(s_surf: &Sym4) -> Sym2 {
    s_surf.block(0)
}

/// Step 3: deterministic scattering a' = η a + g W p (mirror, refraction and curvature at once),
/// with g = (ω_o·n) − η (ω_i·n) for propagation directions ω_i (incoming) and ω_o (outgoing),
/// W = dn/dp the shape operator in (t₁, t₂), and η = η_i/η_t (1 for reflection).
pub fn scatter(s_surf: &Sym4, g: f64, w: [[f64; 2]; 2], eta: f64) -> Sym4 {
    let gw = [[g * w[0][0], g * w[0][1]], [g * w[1][0], g * w[1][1]]];
    clamp_entries(s_surf.congruence_shear_angles(&gw, eta))
}

/// Step 4: the BSDF lobe convolves the angular block: S_s[a, a] += S_lobe (P App. A in primal
/// form, THEORY.md §2.6).
pub fn add_lobe(s_surf: &Sym4, lobe: &Sym2) -> Sym4 {
    let mut s = *s_surf;
    s.set(2, 2, s.get(2, 2) + lobe.a);
    s.set(2, 3, s.get(2, 3) + lobe.b);
    s.set(3, 3, s.get(3, 3) + lobe.c);
    clamp_entries(s)
}

/// The a-space lobe of a GGX microfacet BSDF (THEORY.md §4.2): S_lobe = g_h² Σ_slope with the
/// peak-curvature-matched slope variance α²/4 per axis, g_h = |(ω_o·h) − η (ω_i·h)|
/// (2 |ω_i·h| for reflection).
pub fn ggx_lobe(alpha_x: f64, alpha_y: f64, g_h: f64) -> Sym2 {
    blended_lobe(alpha_x, alpha_y, 0.0, g_h)
}

/// [`ggx_lobe`] for a GGX–Beckmann blend of Beckmann share `b` (covray_bsdf::lobe), by the
/// same peak-curvature match: the blend's slope density (1 − b)(1 + p²/α²)⁻² + b e^{−p²/α²}
/// falls as 1 − (2 − b) p²/α² near its peak, the Gaussian of slope variance α²/(2(2 − b)):
/// α²/4 for GGX (b = 0), Beckmann's exact α²/2 for b = 1.
pub fn blended_lobe(alpha_x: f64, alpha_y: f64, b: f64, g_h: f64) -> Sym2 {
    let k = g_h * g_h / (2.0 * (2.0 - b.clamp(0.0, 1.0)));
    Sym2 { a: k * alpha_x * alpha_x, b: 0.0, c: k * alpha_y * alpha_y }
}

/// The Lambertian lobe: the cosine lobe is uniform on the unit disk of projected directions,
/// variance 1/4 per axis (THEORY.md §4.2).
pub fn lambert_lobe() -> Sym2 {
    Sym2 { a: 0.25, b: 0.0, c: 0.25 }
}

/// Largest principal curvature magnitude (1/scene units) the shape operator may carry: sliver
/// triangles with disagreeing vertex normals give absurd dn/dp (THEORY.md §10).
pub const KAPPA_MAX: f64 = 1e6;

/// The shape operator W = dn/dp in the tangent basis (t₁, t₂) of `f` (THEORY.md §2.4), from a
/// parameterization's ∂p/∂u, ∂p/∂v and the unit normal's ∂n/∂u, ∂n/∂v: with A = Tᵀ[∂p/∂u ∂p/∂v]
/// and B = Tᵀ[∂n/∂u ∂n/∂v], W = B A⁻¹, symmetrized, entries bounded by [`KAPPA_MAX`]. A
/// degenerate parameterization or flat shading gives W = 0.
pub fn shape_operator(f: &SurfaceFrame, dpdu: DVec3, dpdv: DVec3, dndu: DVec3, dndv: DVec3) -> [[f64; 2]; 2] {
    if dndu == DVec3::ZERO && dndv == DVec3::ZERO {
        return [[0.0; 2]; 2];
    }
    let a = [[f.t1.dot(dpdu), f.t1.dot(dpdv)], [f.t2.dot(dpdu), f.t2.dot(dpdv)]];
    let b = [[f.t1.dot(dndu), f.t1.dot(dndv)], [f.t2.dot(dndu), f.t2.dot(dndv)]];
    let ai = inv2(a);
    let mut w = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            w[i][j] = b[i][0] * ai[0][j] + b[i][1] * ai[1][j];
        }
    }
    let off = 0.5 * (w[0][1] + w[1][0]);
    let c = |v: f64| if v.is_finite() { v.clamp(-KAPPA_MAX, KAPPA_MAX) } else { 0.0 };
    [[c(w[0][0]), c(off)], [c(off), c(w[1][1])]]
}

/// R L Rᵀ for a 2×2 `r`: a lobe given in one tangent basis, seen in another (r[i][j] = tᵢ·t'ⱼ).
pub fn rotate2(l: &Sym2, r: [[f64; 2]; 2]) -> Sym2 {
    l.congruence(&r)
}

/// M v for a 4×4 `m`: the same linear maps applied to one ray offset (a ray differential)
/// instead of a covariance (Igehy 1999 is exactly this first-order transfer).
pub fn mat_vec(m: &Mat4d, v: [f64; 4]) -> [f64; 4] {
    let mut out = [0.0; 4];
    for i in 0..4 {
        out[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2] + m[i][3] * v[3];
    }
    out
}

/// The deterministic scattering matrix of [`scatter`], for ray differentials.
pub fn scatter_matrix(g: f64, w: [[f64; 2]; 2], eta: f64) -> Mat4d {
    let mut a = [[0.0; 4]; 4];
    a[0][0] = 1.0;
    a[1][1] = 1.0;
    a[2][2] = eta;
    a[3][3] = eta;
    for i in 0..2 {
        for j in 0..2 {
            a[2 + i][j] = g * w[i][j];
        }
    }
    a
}

/// Bounds every variance by [`VAR_MAX`] without breaking positive semi-definiteness: row and
/// column i are scaled by min(1, √(VAR_MAX/S_ii)), a congruence with a diagonal matrix
/// (clamping entries one by one would not be). Non-finite entries (an upstream bug) are zeroed
/// and the result repaired, so no NaN or overflow leaves an operator (THEORY.md §10).
#[inline]
fn clamp_entries(s: Sym4) -> Sym4 {
    // Fast path (nearly always): finite, every variance in range.
    let m = &s.m;
    if m.iter().all(|v| v.is_finite())
        && m[0] <= VAR_MAX
        && m[4] <= VAR_MAX
        && m[7] <= VAR_MAX
        && m[9] <= VAR_MAX
    {
        return s;
    }
    clamp_entries_slow(s)
}

#[cold]
fn clamp_entries_slow(s: Sym4) -> Sym4 {
    note(false, true);
    let mut s = s;
    if !s.is_finite() {
        for v in &mut s.m {
            if !v.is_finite() {
                *v = 0.0;
            }
        }
        s = s.psd_repair().0;
    }
    let mut scale = [1.0f64; 4];
    let mut any = false;
    for (i, k) in scale.iter_mut().enumerate() {
        let d = s.get(i, i);
        if d > VAR_MAX {
            *k = (VAR_MAX / d).sqrt();
            any = true;
        }
    }
    if any {
        for i in 0..4 {
            for j in i..4 {
                s.set(i, j, s.get(i, j) * scale[i] * scale[j]);
            }
        }
    }
    s
}
