//! Rays and robust spawning of secondary rays.
//!
//! A secondary ray starts at a hit point whose computed position carries a conservative
//! per-axis absolute error bound. The origin is pushed along the geometric normal by exactly the
//! bound's projection and then rounded away from the surface, so the new ray cannot re-hit the
//! surface it leaves at any scene scale, with no global epsilon (pbrt-v4 §6.8.6,
//! `OffsetRayOrigin`).

use covray_math::Vec3A;
use covray_math::float::{SHADOW_RAY_SHORTEN, next_float_down, next_float_up};

/// A ray `o + t d` for `t` in `[0, t_max)`. `d` need not be normalized.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Origin.
    pub o: Vec3A,
    /// Direction.
    pub d: Vec3A,
    /// Far end of the valid interval.
    pub t_max: f32,
}

impl Ray {
    /// A ray with an unbounded interval.
    #[inline]
    pub fn new(o: Vec3A, d: Vec3A) -> Self {
        debug_assert!(o.is_finite() && d.is_finite(), "ray {o} {d}");
        Ray { o, d, t_max: f32::INFINITY }
    }

    /// The point at parameter `t`.
    #[inline(always)]
    pub fn at(&self, t: f32) -> Vec3A {
        self.o + self.d * t
    }
}

/// Moves `p` (with absolute error `p_err` per axis) off the surface with geometric normal `n`
/// to the side that `w` points to.
#[inline]
pub fn offset_ray_origin(p: Vec3A, p_err: Vec3A, n: Vec3A, w: Vec3A) -> Vec3A {
    let d = n.abs().dot(p_err);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    // Round away from p so the offset survives the addition.
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}

/// A ray leaving a surface point in direction `d`.
#[inline]
pub fn spawn_ray(p: Vec3A, p_err: Vec3A, n: Vec3A, d: Vec3A) -> Ray {
    Ray::new(offset_ray_origin(p, p_err, n, d), d)
}

/// A ray from a surface point towards `target`, with `t_max` stopping just short of it, for
/// shadow tests (`d` is unnormalized: `t = 1` is the target).
#[inline]
pub fn spawn_ray_to(p: Vec3A, p_err: Vec3A, n: Vec3A, target: Vec3A) -> Ray {
    let o = offset_ray_origin(p, p_err, n, target - p);
    let d = target - o;
    Ray { o, d, t_max: SHADOW_RAY_SHORTEN }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_moves_to_the_requested_side() {
        let p = Vec3A::new(1e5, -3.0, 2.5);
        let err = Vec3A::splat(1e-2);
        let n = Vec3A::new(0.0, 0.0, 1.0);
        let up = offset_ray_origin(p, err, n, Vec3A::Z);
        let down = offset_ray_origin(p, err, n, -Vec3A::Z);
        assert!(up.z > p.z + 1e-2 * 0.99 && down.z < p.z - 1e-2 * 0.99);
        assert_eq!(up.x, p.x);
    }
}
