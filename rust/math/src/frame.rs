//! Orthonormal frames and the local-frame trigonometry that BSDFs are written in.
//!
//! In a local frame the normal is +z; `cos_theta(w) = w.z`.

use glam::Vec3A;

/// An orthonormal basis (s, t, n), right-handed: `s × t = n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// First tangent.
    pub s: Vec3A,
    /// Second tangent.
    pub t: Vec3A,
    /// Normal.
    pub n: Vec3A,
}

impl Frame {
    /// A frame around unit `n`, with tangents from the branchless construction of
    /// Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 6(1), 2017, Listing 3.
    #[inline]
    pub fn from_z(n: Vec3A) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3A::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    /// A frame with normal `n` whose first tangent is `dir` made orthogonal to `n`
    /// (Gram-Schmidt). Falls back to [`Frame::from_z`] when `dir` is (nearly) parallel to `n`.
    #[inline]
    pub fn from_z_and_tangent(n: Vec3A, dir: Vec3A) -> Self {
        let s = dir - n * n.dot(dir);
        let len2 = s.length_squared();
        if !(len2 > 1e-12) || !len2.is_finite() {
            return Self::from_z(n);
        }
        let s = s / len2.sqrt();
        Frame { s, t: n.cross(s), n }
    }

    /// World → local.
    #[inline(always)]
    pub fn to_local(&self, v: Vec3A) -> Vec3A {
        Vec3A::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local → world.
    #[inline(always)]
    pub fn from_local(&self, v: Vec3A) -> Vec3A {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// cos θ of a local-frame direction.
#[inline(always)]
pub fn cos_theta(w: Vec3A) -> f32 {
    w.z
}

/// |cos θ| of a local-frame direction.
#[inline(always)]
pub fn abs_cos_theta(w: Vec3A) -> f32 {
    w.z.abs()
}

/// cos² θ.
#[inline(always)]
pub fn cos2_theta(w: Vec3A) -> f32 {
    w.z * w.z
}

/// sin² θ, clamped at 0.
#[inline(always)]
pub fn sin2_theta(w: Vec3A) -> f32 {
    (1.0 - cos2_theta(w)).max(0.0)
}

/// tan² θ (∞ at grazing).
#[inline(always)]
pub fn tan2_theta(w: Vec3A) -> f32 {
    sin2_theta(w) / cos2_theta(w)
}

/// True when both local directions lie on the same side of the surface.
#[inline(always)]
pub fn same_hemisphere(a: Vec3A, b: Vec3A) -> bool {
    a.z * b.z > 0.0
}

/// Mirror reflection of `wo` about the normal `n` (both pointing away from the surface).
#[inline(always)]
pub fn reflect(wo: Vec3A, n: Vec3A) -> Vec3A {
    -wo + 2.0 * wo.dot(n) * n
}

/// Refraction of `wi` through the interface with normal `n` and relative index
/// `eta = η_t/η_i`. `n` must be on the same side as `wi`. Returns the transmitted
/// direction and `eta`, or `None` under total internal reflection. (pbrt-v4 §9.3.2.)
#[inline]
pub fn refract(wi: Vec3A, mut n: Vec3A, mut eta: f32) -> Option<(Vec3A, f32)> {
    let mut cos_i = n.dot(wi);
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
        n = -n;
    }
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    Some((-wi / eta + (cos_i / eta - cos_t) * n, eta))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dirs() -> Vec<Vec3A> {
        let mut v = vec![Vec3A::Z, -Vec3A::Z, Vec3A::X, Vec3A::new(0.0, -1.0, 1e-7)];
        for i in 0..200 {
            let a = i as f32 * 0.731;
            let z = (i as f32 / 100.0) - 1.0;
            let r = (1.0 - z * z).max(0.0).sqrt();
            v.push(Vec3A::new(r * a.cos(), r * a.sin(), z));
        }
        v.into_iter().map(|d| d.normalize()).collect()
    }

    #[test]
    fn frames_are_orthonormal_and_invertible() {
        for n in dirs() {
            let f = Frame::from_z(n);
            assert!((f.s.length() - 1.0).abs() < 1e-5);
            assert!((f.t.length() - 1.0).abs() < 1e-5);
            assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5);
            assert!((f.s.cross(f.t) - n).length() < 1e-5, "right-handed");
            let v = Vec3A::new(0.3, -0.5, 0.8);
            assert!((f.from_local(f.to_local(v)) - v).length() < 1e-5);
        }
    }

    #[test]
    fn refraction_obeys_snell_and_reverses() {
        let n = Vec3A::Z;
        for k in 1..40 {
            let th = k as f32 * 0.035;
            let wi = Vec3A::new(th.sin(), 0.0, th.cos());
            let (wt, eta) = refract(wi, n, 1.5).unwrap();
            assert!((th.sin() - 1.5 * (wt.x.abs())).abs() < 1e-5);
            // Light runs both ways: refracting the transmitted direction gives back wi.
            let (back, eta_back) = refract(wt, n, 1.5).unwrap();
            assert!((back - wi).length() < 1e-4, "{back} vs {wi}");
            assert!((eta_back - 1.0 / 1.5).abs() < 1e-6);
            assert_eq!(eta, 1.5);
        }
        // Total internal reflection from inside at 60 degrees.
        let wi = Vec3A::new(0.866, 0.0, -0.5);
        assert!(refract(wi, n, 1.5).is_none());
    }
}
