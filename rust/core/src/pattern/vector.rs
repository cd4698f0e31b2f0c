//! Vector Math: Blender's 27 operations (manual, "Vector Math Node"; Cycles'
//! `svm_vector_math`), and their output over Gaussian inputs. Component-wise operations are
//! the Math node's per component ([`super::math::filtered`]: closed forms, quadrature at the
//! jumps, period averages), the components taken as independent; the linear ones (add,
//! subtract, scale, a dot or cross product with a constant) carry the covariance exactly; the
//! others (length, distance, normalize, project, reflect, refract, faceforward, products of
//! two varying vectors) take the unscented transform over the varying inputs.

use super::math::{self, MathOp};
use super::noise::Moments;
use super::unscented::unscented;
use super::{Reg, Sym3};

named_enum! {
    /// A Vector Math operation (the order of `covray_scene::graph::VECTOR_MATH_OPS`).
    VecOp in covray_scene::graph::VECTOR_MATH_OPS {
        Add, Subtract, Multiply, Divide, MultiplyAdd, CrossProduct, Project, Reflect, Refract,
        Faceforward, DotProduct, Distance, Length, Scale, Normalize, Snap, Floor, Ceil, Modulo,
        Wrap, Fraction, Absolute, Minimum, Maximum, Sine, Cosine, Tangent,
    }
}

type V3 = [f32; 3];

fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn scaled(a: V3, k: f32) -> V3 {
    a.map(|x| x * k)
}

/// a / |a|, or zero for a zero vector.
fn normalize(a: V3) -> V3 {
    let l = dot(a, a).sqrt();
    if l != 0.0 { scaled(a, 1.0 / l) } else { [0.0; 3] }
}

impl VecOp {
    /// The Math operation this one applies per component, if it is component-wise.
    fn per_component(self) -> Option<MathOp> {
        use VecOp::*;
        Some(match self {
            Add => MathOp::Add,
            Subtract => MathOp::Subtract,
            Multiply => MathOp::Multiply,
            Divide => MathOp::Divide,
            MultiplyAdd => MathOp::MultiplyAdd,
            Snap => MathOp::Snap,
            Floor => MathOp::Floor,
            Ceil => MathOp::Ceil,
            Modulo => MathOp::Modulo,
            Wrap => MathOp::Wrap,
            Fraction => MathOp::Fraction,
            Absolute => MathOp::Absolute,
            Minimum => MathOp::Minimum,
            Maximum => MathOp::Maximum,
            Sine => MathOp::Sine,
            Cosine => MathOp::Cosine,
            Tangent => MathOp::Tangent,
            _ => return None,
        })
    }

    /// True for the operations whose result is the Value output (the Vector output is zero).
    pub fn is_scalar(self) -> bool {
        matches!(self, VecOp::DotProduct | VecOp::Distance | VecOp::Length)
    }

    /// The vector and value outputs at a point (`s` is the Scale input, the IOR of refract).
    pub fn eval(self, a: V3, b: V3, c: V3, s: f32) -> (V3, f32) {
        use VecOp::*;
        if let Some(op) = self.per_component() {
            return (std::array::from_fn(|k| math::eval(op, a[k], b[k], c[k])), 0.0);
        }
        match self {
            CrossProduct => (cross(a, b), 0.0),
            Project => {
                let l2 = dot(b, b);
                (if l2 != 0.0 { scaled(b, dot(a, b) / l2) } else { [0.0; 3] }, 0.0)
            }
            Reflect => {
                let n = normalize(b);
                let d = 2.0 * dot(a, n);
                (std::array::from_fn(|k| a[k] - d * n[k]), 0.0)
            }
            Refract => {
                let n = normalize(b);
                let ni = dot(n, a);
                let k = 1.0 - s * s * (1.0 - ni * ni);
                if k < 0.0 {
                    ([0.0; 3], 0.0)
                } else {
                    let t = s * ni + k.sqrt();
                    (std::array::from_fn(|j| s * a[j] - t * n[j]), 0.0)
                }
            }
            Faceforward => (if dot(c, b) < 0.0 { a } else { a.map(|x| -x) }, 0.0),
            DotProduct => ([0.0; 3], dot(a, b)),
            Distance => {
                let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
                ([0.0; 3], dot(d, d).sqrt())
            }
            Length => ([0.0; 3], dot(a, a).sqrt()),
            Scale => (scaled(a, s), 0.0),
            Normalize => (normalize(a), 0.0),
            _ => ([0.0; 3], 0.0),
        }
    }

    /// Both outputs over the inputs' Gaussians: (vector, value).
    pub fn filtered(self, a: &Reg, b: &Reg, c: &Reg, s: Moments) -> (Reg, Reg) {
        use VecOp::*;
        let varies = |r: &Reg| r.c.iter().any(|&x| x != 0.0);
        let (va, vb, vc) = (varies(a), varies(b), varies(c));
        let zero = Reg::constant([0.0; 3]);
        if !(va || vb || vc || s.var > 0.0) {
            let (v, x) = self.eval(a.m, b.m, c.m, s.mean);
            return (Reg::constant(v), Reg::constant([x, 0.0, 0.0]));
        }
        if self == Scale {
            let k = s.mean;
            let out = a.affine([[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, k]], [0.0; 3]);
            if s.var <= 0.0 {
                return (out, zero);
            }
            let per = std::array::from_fn(|j| math::filtered(MathOp::Multiply, a.component(j), s, s));
            return (Reg::from_components(per), zero);
        }
        match (self, va, vb) {
            (Add, _, _) | (Subtract, _, _) => {
                let sign = if self == Add { 1.0 } else { -1.0 };
                let m = std::array::from_fn(|k| a.m[k] + sign * b.m[k]);
                let cov: Sym3 = std::array::from_fn(|k| a.c[k] + b.c[k]);
                return (Reg { m, c: cov, rho: 0.0 }, zero);
            }
            (DotProduct, true, false) => return (zero, Reg::from_scalar(a.dot(b.m))),
            (DotProduct, false, true) => return (zero, Reg::from_scalar(b.dot(a.m))),
            (CrossProduct, true, false) => return (a.affine(skew_right(b.m), [0.0; 3]), zero),
            (CrossProduct, false, true) => return (b.affine(skew_left(a.m), [0.0; 3]), zero),
            _ => {}
        }
        if let Some(op) = self.per_component() {
            let per =
                std::array::from_fn(|k| math::filtered(op, a.component(k), b.component(k), c.component(k)));
            return (Reg::from_components(per), zero);
        }
        let sc = [s.var, 0.0, 0.0, 0.0, 0.0, 0.0];
        let out = unscented([a.m, b.m, c.m, [s.mean, 0.0, 0.0]], [&a.c, &b.c, &c.c, &sc], |p| {
            let (v, x) = self.eval(p[0], p[1], p[2], p[3][0]);
            [v[0], v[1], v[2], x]
        });
        if self.is_scalar() {
            (zero, Reg::from_scalar(out[3]))
        } else {
            (Reg::from_components([out[0], out[1], out[2]]), zero)
        }
    }
}

/// The matrix of x ↦ x × b.
fn skew_right(b: V3) -> [[f32; 3]; 3] {
    [[0.0, b[2], -b[1]], [-b[2], 0.0, b[0]], [b[1], -b[0], 0.0]]
}

/// The matrix of x ↦ a × x.
fn skew_left(a: V3) -> [[f32; 3]; 3] {
    [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_products_with_a_constant_are_the_linear_maps() {
        let (a, b) = ([0.3, -1.2, 2.0], [0.7, 0.4, -0.5]);
        let x = [1.0, 2.0, 3.0];
        let r = skew_right(b);
        let l = skew_left(a);
        let mul = |m: [[f32; 3]; 3]| -> V3 { std::array::from_fn(|i| dot(m[i], x)) };
        assert_eq!(mul(r), cross(x, b));
        assert_eq!(mul(l), cross(a, x));
    }

    #[test]
    fn length_over_a_footprint_matches_brute_force() {
        // |p| for p ~ N((1, 0.5, 0), 0.04 I₂): the unscented mean within 1e-3 of a grid average.
        let p = Reg { m: [1.0, 0.5, 0.0], c: [0.04, 0.0, 0.0, 0.04, 0.0, 0.0], rho: 0.0 };
        let (_, v) =
            VecOp::Length.filtered(&p, &Reg::default(), &Reg::default(), Moments { mean: 1.0, var: 0.0 });
        let n = 401;
        let (mut w, mut e) = (0.0f64, 0.0f64);
        for i in 0..n {
            for j in 0..n {
                let (zx, zy) =
                    (-6.0 + 12.0 * i as f64 / (n - 1) as f64, -6.0 + 12.0 * j as f64 / (n - 1) as f64);
                let g = (-0.5 * (zx * zx + zy * zy)).exp();
                let (x, y) = (1.0 + 0.2 * zx, 0.5 + 0.2 * zy);
                w += g;
                e += g * (x * x + y * y).sqrt();
            }
        }
        assert!((v.m[0] as f64 - e / w).abs() < 1e-3, "{} vs {}", v.m[0], e / w);
    }
}
