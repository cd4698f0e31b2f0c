//! The one MIS routine of the bidirectional integrators: the power heuristic over every
//! strategy that could have produced a path (Veach 1997 §10.2, Eq. 10.9 with β = 2).
//!
//! A path of n vertices is listed from the light end (index 0) to the camera end (n − 1).
//! Strategy s takes vertices 0..s from the light subpath and s..n from the camera subpath and
//! connects s − 1 to s. Its path density is p_s = Π_{i<s} p_L[i] · Π_{i≥s} p_E[i], where
//! p_L[i] is the area density (solid angle for a vertex at infinity) of vertex i generated
//! from the light side, p_E[i] from the camera side. Only ratios p_{s'}/p_s are formed, as
//! products of p_L/p_E, so nothing underflows. A delta vertex (a specular scattering event)
//! cannot be an endpoint of a connection; its densities are Dirac factors that every valid
//! strategy shares, so they enter as 1 (pbrt-v3's `remap0`). The camera end is never
//! connected to by hitting it (t = 0 is not a strategy covray has), so s' ranges over 0..n−1.

/// What the MIS routine needs of one path vertex.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MisVertex {
    /// Density of the vertex when generated from the light side.
    pub p_light: f32,
    /// Density of the vertex when generated from the camera side.
    pub p_eye: f32,
    /// The vertex scattered by a delta lobe.
    pub delta: bool,
}

#[inline(always)]
fn remap0(p: f32) -> f32 {
    if p != 0.0 { p } else { 1.0 }
}

/// True when strategy `s` (s light vertices) can produce a path with these vertices:
/// neither connection endpoint is a delta vertex, and for s = 0 the light can be hit.
#[inline]
pub fn strategy_valid(path: &[MisVertex], s: usize, delta_light: bool) -> bool {
    let n = path.len();
    if s >= n {
        return false;
    }
    !path[s].delta && if s == 0 { !delta_light } else { !path[s - 1].delta }
}

/// The power-heuristic weight of strategy `s` for `path` (light end first). `delta_light`:
/// the light has a delta position or direction (a camera path cannot hit it).
pub fn power_weight(path: &[MisVertex], s: usize, delta_light: bool) -> f32 {
    let n = path.len();
    debug_assert!(s < n);
    if n < 2 {
        return 1.0;
    }
    let mut sum = 0.0f64;
    // Moving the connection towards the camera: vertex s' − 1 joins the light subpath.
    let mut r = 1.0f64;
    for sp in s + 1..n {
        let v = &path[sp - 1];
        r *= remap0(v.p_light) as f64 / remap0(v.p_eye) as f64;
        if strategy_valid(path, sp, delta_light) {
            sum += r * r;
        }
    }
    // Towards the light: vertex s' joins the camera subpath.
    let mut r = 1.0f64;
    for sp in (0..s).rev() {
        let v = &path[sp];
        r *= remap0(v.p_eye) as f64 / remap0(v.p_light) as f64;
        if strategy_valid(path, sp, delta_light) {
            sum += r * r;
        }
    }
    let w = 1.0 / (1.0 + sum);
    if w.is_finite() { w as f32 } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_math::rng::Pcg32;

    /// The ratio form equals p_s² / Σ p_{s'}² from explicit products, and the weights of the
    /// valid strategies sum to one.
    #[test]
    fn ratios_match_explicit_products_and_sum_to_one() {
        let mut rng = Pcg32::new(5, 7);
        for _ in 0..2000 {
            let n = 2 + (rng.next_f32() * 6.0) as usize;
            let path: Vec<MisVertex> = (0..n)
                .map(|_| MisVertex {
                    p_light: 10f32.powf(4.0 * rng.next_f32() - 2.0),
                    p_eye: 10f32.powf(4.0 * rng.next_f32() - 2.0),
                    delta: rng.next_f32() < 0.2,
                })
                .collect();
            let delta_light = rng.next_f32() < 0.3;
            let dens = |s: usize| -> f64 {
                let mut p = 1.0f64;
                for (i, v) in path.iter().enumerate() {
                    let q = if i < s { v.p_light } else { v.p_eye };
                    p *= remap0(q) as f64;
                }
                p
            };
            let valid: Vec<usize> = (0..n).filter(|&s| strategy_valid(&path, s, delta_light)).collect();
            let total: f64 = valid.iter().map(|&s| dens(s).powi(2)).sum();
            let mut sum = 0.0f64;
            for &s in &valid {
                let w = power_weight(&path, s, delta_light) as f64;
                let expect = dens(s).powi(2) / total;
                assert!((w - expect).abs() < 1e-5 * expect.max(1e-3), "{path:?} s={s}: {w} vs {expect}");
                sum += w;
            }
            if !valid.is_empty() {
                assert!((sum - 1.0).abs() < 1e-5, "{sum}");
            }
        }
    }
}
