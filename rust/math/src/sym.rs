//! Small symmetric matrices in f64, for the covariance algebra (THEORY.md §3, §10): a 2×2 with a
//! robust closed-form eigen-decomposition and a 4×4 with Jacobi eigen-decomposition and PSD
//! repair. Storage is symmetric by construction, so round-off can never make them asymmetric.

/// A 4×4 matrix, row-major, f64 (general, for congruence transforms).
pub type Mat4d = [[f64; 4]; 4];

/// A 2×2 matrix, row-major.
pub type Mat2d = [[f64; 2]; 2];

/// The 2×2 product A B.
#[inline(always)]
pub fn mul(a: &Mat2d, b: &Mat2d) -> Mat2d {
    [
        [a[0][0] * b[0][0] + a[0][1] * b[1][0], a[0][0] * b[0][1] + a[0][1] * b[1][1]],
        [a[1][0] * b[0][0] + a[1][1] * b[1][0], a[1][0] * b[0][1] + a[1][1] * b[1][1]],
    ]
}

/// A Bᵀ.
#[inline(always)]
fn mul_abt(a: &Mat2d, b: &Mat2d) -> Mat2d {
    [
        [a[0][0] * b[0][0] + a[0][1] * b[0][1], a[0][0] * b[1][0] + a[0][1] * b[1][1]],
        [a[1][0] * b[0][0] + a[1][1] * b[0][1], a[1][0] * b[1][0] + a[1][1] * b[1][1]],
    ]
}

#[inline(always)]
fn add2(a: &Mat2d, b: &Mat2d) -> Mat2d {
    [[a[0][0] + b[0][0], a[0][1] + b[0][1]], [a[1][0] + b[1][0], a[1][1] + b[1][1]]]
}

/// k A for a 2×2 A.
#[inline(always)]
pub fn scale2(a: &Mat2d, k: f64) -> Mat2d {
    [[a[0][0] * k, a[0][1] * k], [a[1][0] * k, a[1][1] * k]]
}

/// The 4×4 identity.
pub const IDENTITY4: Mat4d =
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];

/// A symmetric 2×2 matrix [[a, b], [b, c]].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sym2 {
    /// (0, 0).
    pub a: f64,
    /// (0, 1) = (1, 0).
    pub b: f64,
    /// (1, 1).
    pub c: f64,
}

impl Sym2 {
    /// Eigenvalues (λ₀ ≥ λ₁, both clamped at 0) and the angle φ of λ₀'s eigenvector
    /// (cos φ, sin φ), by the closed form of THEORY.md §6.3, stable for any scale.
    #[inline]
    pub fn eigen(&self) -> (f64, f64, f64) {
        let (l0, l1) = self.eigenvalues();
        let phi = 0.5 * (2.0 * self.b).atan2(self.a - self.c);
        (l0, l1, phi)
    }

    /// The eigenvalues of [`Sym2::eigen`] and the major axis' doubled angle as
    /// (cos 2φ, sin 2φ) = ((a − c)/2r, b/r), r = √(((a − c)/2)² + b²): what averaging
    /// orientations needs, without a trigonometric call. (1, 0) when isotropic, as φ = 0 is.
    #[inline]
    pub fn eigen_doubled_angle(&self) -> (f64, f64, f64, f64) {
        let (half_tr, half_diff, r) = self.centre_radius();
        let (l0, l1) = ((half_tr + r).max(0.0), (half_tr - r).max(0.0));
        if !(r > 0.0) || !r.is_finite() {
            return (l0, l1, 1.0, 0.0);
        }
        (l0, l1, (half_diff / r).clamp(-1.0, 1.0), (self.b / r).clamp(-1.0, 1.0))
    }

    /// The eigenvalues of [`Sym2::eigen`] without the angle (its `atan2` is most of its cost).
    #[inline]
    pub fn eigenvalues(&self) -> (f64, f64) {
        let (half_tr, _, r) = self.centre_radius();
        ((half_tr + r).max(0.0), (half_tr - r).max(0.0))
    }

    /// (a + c)/2, (a − c)/2 and r = √(((a − c)/2)² + b²): the eigenvalues are centre ± r.
    #[inline(always)]
    fn centre_radius(&self) -> (f64, f64, f64) {
        let half_tr = 0.5 * (self.a + self.c);
        let half_diff = 0.5 * (self.a - self.c);
        // √(d² + b²) directly where the squares can neither overflow nor lose precision to
        // underflow (a few instructions against libm's `hypot`; both within an ulp), `hypot`
        // outside that range.
        let m = half_diff.abs().max(self.b.abs());
        let r = if m > 1e-140 && m < 1e140 {
            (half_diff * half_diff + self.b * self.b).sqrt()
        } else {
            half_diff.hypot(self.b)
        };
        (half_tr, half_diff, r)
    }

    /// G S Gᵀ for a 2×2 `g` (any linear map, not only a rotation), symmetrized.
    #[inline]
    pub fn congruence(&self, g: &[[f64; 2]; 2]) -> Sym2 {
        let m = [[self.a, self.b], [self.b, self.c]];
        let mut t = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                t[i][j] = g[i][0] * m[0][j] + g[i][1] * m[1][j];
            }
        }
        let e = |i: usize, j: usize| t[i][0] * g[j][0] + t[i][1] * g[j][1];
        Sym2 { a: e(0, 0), b: 0.5 * (e(0, 1) + e(1, 0)), c: e(1, 1) }
    }

    /// The largest eigenvalue (clamped at 0), without the angle: cheaper than
    /// [`Sym2::eigen`] where only the extent matters.
    #[inline]
    pub fn max_eigen(&self) -> f64 {
        let half_diff = 0.5 * (self.a - self.c);
        (0.5 * (self.a + self.c) + (half_diff * half_diff + self.b * self.b).sqrt()).max(0.0)
    }

    /// Determinant.
    pub fn det(&self) -> f64 {
        self.a * self.c - self.b * self.b
    }
}

/// A symmetric 4×4 matrix stored as its upper triangle (10 entries).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sym4 {
    /// Upper triangle, row by row: (0,0) (0,1) (0,2) (0,3) (1,1) (1,2) (1,3) (2,2) (2,3) (3,3).
    pub m: [f64; 10],
}

#[inline(always)]
const fn idx(i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    // Offsets of rows 0..3 in the packed upper triangle: 0, 4, 7, 9.
    let row = [0, 4, 7, 9][i];
    row + (j - i)
}

impl Sym4 {
    /// The zero matrix.
    pub const ZERO: Sym4 = Sym4 { m: [0.0; 10] };

    /// A diagonal matrix.
    pub fn diag(d: [f64; 4]) -> Sym4 {
        let mut s = Sym4::ZERO;
        for i in 0..4 {
            s.set(i, i, d[i]);
        }
        s
    }

    /// Entry (i, j).
    #[inline(always)]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.m[idx(i, j)]
    }

    /// Sets entry (i, j) and, by symmetry, (j, i).
    #[inline(always)]
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.m[idx(i, j)] = v;
    }

    /// The full matrix.
    pub fn to_mat(&self) -> Mat4d {
        let mut out = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                out[i][j] = self.get(i, j);
            }
        }
        out
    }

    /// The symmetric part of a full matrix.
    pub fn from_mat(a: &Mat4d) -> Sym4 {
        let mut s = Sym4::ZERO;
        for i in 0..4 {
            for j in i..4 {
                s.set(i, j, 0.5 * (a[i][j] + a[j][i]));
            }
        }
        s
    }

    /// The congruence M S Mᵀ.
    pub fn congruence(&self, mm: &Mat4d) -> Sym4 {
        // T = M S, then (T Mᵀ) upper triangle.
        let s = self.to_mat();
        let mut t = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                t[i][j] = (0..4).map(|k| mm[i][k] * s[k][j]).sum();
            }
        }
        let mut out = Sym4::ZERO;
        for i in 0..4 {
            for j in i..4 {
                out.set(i, j, (0..4).map(|k| t[i][k] * mm[j][k]).sum());
            }
        }
        out
    }

    /// The 2×2 blocks [[A, C], [Cᵀ, D]] of this matrix (A = rows/cols 0–1, D = 2–3).
    #[inline]
    pub fn blocks(&self) -> (Mat2d, Mat2d, Mat2d) {
        let m = &self.m;
        ([[m[0], m[1]], [m[1], m[4]]], [[m[2], m[3]], [m[5], m[6]]], [[m[7], m[8]], [m[8], m[9]]])
    }

    /// Assembles [[A, C], [Cᵀ, D]], symmetrizing A and D.
    #[inline]
    pub fn from_blocks(a: &Mat2d, c: &Mat2d, d: &Mat2d) -> Sym4 {
        Sym4 {
            m: [
                a[0][0],
                0.5 * (a[0][1] + a[1][0]),
                c[0][0],
                c[0][1],
                a[1][1],
                c[1][0],
                c[1][1],
                d[0][0],
                0.5 * (d[0][1] + d[1][0]),
                d[1][1],
            ],
        }
    }

    /// The congruence M S Mᵀ for a block-diagonal M = diag(P, Q): the same result as
    /// [`Sym4::congruence`] at about a third of the cost (the surface projections are of this
    /// form).
    #[inline]
    pub fn congruence_block_diag(&self, p: &Mat2d, q: &Mat2d) -> Sym4 {
        let (a, c, d) = self.blocks();
        Sym4::from_blocks(&mul_abt(&mul(p, &a), p), &mul_abt(&mul(p, &c), q), &mul_abt(&mul(q, &d), q))
    }

    /// The congruence M S Mᵀ for M = [[I, 0], [G, ηI]] (a shear of angles by positions and a
    /// scale of angles: reflection, refraction and curvature at a surface).
    #[inline]
    pub fn congruence_shear_angles(&self, g: &Mat2d, eta: f64) -> Sym4 {
        let (a, c, d) = self.blocks();
        // C' = A Gᵀ + η C;  D' = G A Gᵀ + η (G C + Cᵀ Gᵀ) + η² D.
        let agt = mul_abt(&a, g);
        let c2 = add2(&agt, &scale2(&c, eta));
        let gc = mul(g, &c);
        let mut d2 = mul(g, &agt);
        for i in 0..2 {
            for j in 0..2 {
                d2[i][j] += eta * (gc[i][j] + gc[j][i]) + eta * eta * d[i][j];
            }
        }
        Sym4::from_blocks(&a, &c2, &d2)
    }

    /// The 2×2 covariance [K₁ K₂] S [K₁ K₂]ᵀ of K₁ x + K₂ u, for a 2×4 map given as its
    /// position half `k1` and angle half `k2`: K₁AK₁ᵀ + X + Xᵀ + K₂DK₂ᵀ with X = K₁CK₂ᵀ.
    /// One block of a 4×4 congruence, for callers that need no other.
    #[inline]
    pub fn project(&self, k1: &Mat2d, k2: &Mat2d) -> Sym2 {
        let (a, c, d) = self.blocks();
        let x = mul_abt(&mul(k1, &c), k2);
        let m = add2(&mul_abt(&mul(k1, &a), k1), &mul_abt(&mul(k2, &d), k2));
        Sym2 {
            a: m[0][0] + 2.0 * x[0][0],
            b: 0.5 * (m[0][1] + m[1][0]) + x[0][1] + x[1][0],
            c: m[1][1] + 2.0 * x[1][1],
        }
    }

    /// The congruence for free-space travel M = [[I, tI], [0, I]]: A' = A + t(C + Cᵀ) + t²D,
    /// C' = C + tD, D' = D.
    #[inline]
    pub fn congruence_travel(&self, t: f64) -> Sym4 {
        let m = &self.m;
        let (xx, xy, xu, xv, yy, yu, yv, uu, uv, vv) =
            (m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], m[9]);
        Sym4 {
            m: [
                xx + 2.0 * t * xu + t * t * uu,
                xy + t * (xv + yu) + t * t * uv,
                xu + t * uu,
                xv + t * uv,
                yy + 2.0 * t * yv + t * t * vv,
                yu + t * uv,
                yv + t * vv,
                uu,
                uv,
                vv,
            ],
        }
    }

    /// Entry-wise sum.
    pub fn add(&self, o: &Sym4) -> Sym4 {
        let mut s = *self;
        for k in 0..10 {
            s.m[k] += o.m[k];
        }
        s
    }

    /// The 2×2 block of rows/columns (i, i+1).
    pub fn block(&self, i: usize) -> Sym2 {
        Sym2 { a: self.get(i, i), b: self.get(i, i + 1), c: self.get(i + 1, i + 1) }
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.m.iter().all(|v| v.is_finite())
    }

    /// Eigenvalues and eigenvectors (as matrix columns) by cyclic Jacobi rotations (converges
    /// quadratically; a handful of sweeps for 4×4).
    pub fn eigen(&self) -> ([f64; 4], Mat4d) {
        let mut a = self.to_mat();
        let mut v = IDENTITY4;
        for _sweep in 0..32 {
            let off: f64 =
                (0..4).flat_map(|i| (i + 1..4).map(move |j| (i, j))).map(|(i, j)| a[i][j] * a[i][j]).sum();
            let scale: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum::<f64>() + off;
            if off <= 1e-30 * scale || off == 0.0 {
                break;
            }
            for p in 0..4 {
                for q in p + 1..4 {
                    if a[p][q] == 0.0 {
                        continue;
                    }
                    let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                    let t = if theta == 0.0 { 1.0 } else { t };
                    let c = 1.0 / (t * t + 1.0).sqrt();
                    let s = t * c;
                    for k in 0..4 {
                        let (akp, akq) = (a[k][p], a[k][q]);
                        a[k][p] = c * akp - s * akq;
                        a[k][q] = s * akp + c * akq;
                    }
                    for k in 0..4 {
                        let (apk, aqk) = (a[p][k], a[q][k]);
                        a[p][k] = c * apk - s * aqk;
                        a[q][k] = s * apk + c * aqk;
                    }
                    for k in 0..4 {
                        let (vkp, vkq) = (v[k][p], v[k][q]);
                        v[k][p] = c * vkp - s * vkq;
                        v[k][q] = s * vkp + c * vkq;
                    }
                }
            }
        }
        ([a[0][0], a[1][1], a[2][2], a[3][3]], v)
    }

    /// True when the matrix is positive semi-definite up to round-off relative to its largest
    /// diagonal entry D. Cholesky with complete (diagonal) pivoting (Higham, "Analysis of the
    /// Cholesky decomposition of a semi-definite matrix", 1990): eliminate the largest remaining
    /// diagonal each step; once it falls below 1e-12 D, every remaining entry must be below
    /// 1e-9 D, i.e. the rest is numerically zero. Stable for rank-deficient matrices, and cheap
    /// enough for every path vertex (no eigen-decomposition).
    pub fn is_psd(&self) -> bool {
        // Fast path: an LDLᵀ without pivoting whose pivots are all comfortably positive proves
        // definiteness (the usual case along a path); anything else takes the careful route.
        if self.ldlt_positive() {
            return true;
        }
        let mut a = self.to_mat();
        if (0..4).any(|i| !(a[i][i] >= 0.0)) {
            return false;
        }
        let scale = (0..4).map(|i| a[i][i]).fold(0.0, f64::max);
        if scale == 0.0 {
            return self.m.iter().all(|v| *v == 0.0);
        }
        let mut left = [true; 4];
        for _ in 0..4 {
            let (p, dp) = (0..4)
                .filter(|&i| left[i])
                .map(|i| (i, a[i][i]))
                .fold((4, f64::NEG_INFINITY), |b, c| if c.1 > b.1 { c } else { b });
            if dp <= 1e-12 * scale {
                // What remains must be numerically zero (a negative diagonal means indefinite).
                return (0..4).filter(|&i| left[i]).all(|i| {
                    a[i][i] >= -1e-12 * scale
                        && (0..4).filter(|&j| left[j]).all(|j| a[i][j].abs() <= 1e-9 * scale)
                });
            }
            left[p] = false;
            // Schur complement update of the remaining block.
            for i in 0..4 {
                for j in 0..4 {
                    if left[i] && left[j] {
                        a[i][j] -= a[i][p] * a[p][j] / dp;
                    }
                }
            }
        }
        true
    }

    /// True when LDLᵀ without pivoting succeeds with every pivot above 1e-9 of the largest
    /// diagonal entry (a sufficient condition for positive definiteness).
    #[inline]
    fn ldlt_positive(&self) -> bool {
        let mut a = self.to_mat();
        let scale = a[0][0].max(a[1][1]).max(a[2][2]).max(a[3][3]);
        if !(scale > 0.0) || !scale.is_finite() {
            return false;
        }
        let tol = 1e-9 * scale;
        for k in 0..4 {
            let d = a[k][k];
            if !(d > tol) {
                return false;
            }
            let inv = 1.0 / d;
            for i in k + 1..4 {
                let l = a[i][k] * inv;
                for j in k + 1..=i {
                    a[i][j] -= l * a[j][k];
                }
            }
        }
        true
    }

    /// The nearest positive semi-definite matrix (negative eigenvalues set to 0). Returns the
    /// repaired matrix and whether anything changed.
    pub fn psd_repair(&self) -> (Sym4, bool) {
        if self.is_psd() {
            return (*self, false);
        }
        let (l, v) = self.eigen();
        let mut out = Sym4::ZERO;
        for i in 0..4 {
            for j in i..4 {
                out.set(i, j, (0..4).map(|k| v[i][k] * l[k].max(0.0) * v[j][k]).sum());
            }
        }
        (out, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Pcg32;

    #[test]
    fn the_doubled_angle_is_that_of_the_eigen_angle() {
        let mut r = Pcg32::new(9, 2);
        for k in 0..2000 {
            let (a, c) = (r.next_f32() as f64 * 4.0, r.next_f32() as f64 * 4.0);
            let b = (r.next_f32() as f64 - 0.5) * 2.0 * (a * c).sqrt();
            let s = if k == 0 { Sym2 { a: 1.0, b: 0.0, c: 1.0 } } else { Sym2 { a, b, c } };
            let (l0, l1, phi) = s.eigen();
            let (m0, m1, c2, s2) = s.eigen_doubled_angle();
            assert!(l0 == m0 && l1 == m1);
            assert!((c2 - (2.0 * phi).cos()).abs() < 1e-9 && (s2 - (2.0 * phi).sin()).abs() < 1e-9, "{s:?}");
        }
    }

    /// G Gᵀ for a random G: positive semi-definite by construction.
    fn random_psd(r: &mut Pcg32) -> Sym4 {
        let mut g = [[0.0; 4]; 4];
        for row in &mut g {
            for v in row.iter_mut() {
                *v = r.next_f32() as f64 * 2.0 - 1.0;
            }
        }
        Sym4::diag([1.0; 4]).congruence(&g)
    }

    #[test]
    fn structured_congruences_equal_the_general_one() {
        let mut r = Pcg32::new(5, 9);
        let mut rnd = || r.next_f32() as f64 * 2.0 - 1.0;
        for _ in 0..200 {
            let s = {
                let mut g = [[0.0; 4]; 4];
                for row in &mut g {
                    for v in row.iter_mut() {
                        *v = rnd();
                    }
                }
                Sym4::diag([1.0; 4]).congruence(&g)
            };
            let p = [[rnd(), rnd()], [rnd(), rnd()]];
            let q = [[rnd(), rnd()], [rnd(), rnd()]];
            let (t, eta) = (rnd() * 3.0, rnd());
            let mut bd = [[0.0; 4]; 4];
            let mut sh = [[0.0; 4]; 4];
            let mut tr = IDENTITY4;
            for i in 0..2 {
                for j in 0..2 {
                    bd[i][j] = p[i][j];
                    bd[2 + i][2 + j] = q[i][j];
                    sh[2 + i][j] = p[i][j];
                }
                sh[i][i] = 1.0;
                sh[2 + i][2 + i] = eta;
                tr[i][2 + i] = t;
            }
            let close = |a: &Sym4, b: &Sym4| {
                a.m.iter().zip(&b.m).all(|(x, y)| (x - y).abs() < 1e-12 * (1.0 + y.abs()))
            };
            assert!(close(&s.congruence_block_diag(&p, &q), &s.congruence(&bd)));
            assert!(close(&s.congruence_shear_angles(&p, eta), &s.congruence(&sh)));
            assert!(close(&s.congruence_travel(t), &s.congruence(&tr)));
            let (a, c, d) = s.blocks();
            assert_eq!(Sym4::from_blocks(&a, &c, &d), s);
        }
    }

    /// The 2×2 closed form agrees with the `hypot` form to an ulp at every scale (the direct
    /// square root inside the safe range, `hypot` outside it), and reconstructs the matrix.
    #[test]
    fn sym2_eigen_matches_hypot_at_all_scales() {
        let mut r = Pcg32::new(3, 4);
        for k in 0..20_000 {
            let scale = 10f64.powi((k % 61) * 10 - 300);
            let (x, y, z) = (r.next_f32() as f64, r.next_f32() as f64 * 2.0 - 1.0, r.next_f32() as f64);
            // Positive definite (b² < ac), so neither eigenvalue is clamped.
            let m = Sym2 { a: (x + 0.1) * scale, b: y * 0.09 * scale, c: (z + 0.1) * scale };
            let (l0, l1, phi) = m.eigen();
            let hd = 0.5 * (m.a - m.c);
            let want = hd.hypot(m.b);
            let half_tr = 0.5 * (m.a + m.c);
            for (got, w) in [(l0, (half_tr + want).max(0.0)), (l1, (half_tr - want).max(0.0))] {
                assert!((got - w).abs() <= 4.0 * f64::EPSILON * half_tr.abs(), "{m:?}: {got} vs {w}");
            }
            if (1e-100..1e100).contains(&scale) {
                let (c, s) = (phi.cos(), phi.sin());
                let a = l0 * c * c + l1 * s * s;
                let b = (l0 - l1) * c * s;
                assert!((a - m.a).abs() <= 1e-9 * scale && (b - m.b).abs() <= 1e-9 * scale, "{m:?}");
            }
        }
    }

    #[test]
    fn packed_indices_are_a_bijection() {
        let mut seen = [false; 10];
        for i in 0..4 {
            for j in i..4 {
                assert!(!seen[idx(i, j)]);
                seen[idx(i, j)] = true;
                assert_eq!(idx(i, j), idx(j, i));
            }
        }
    }

    #[test]
    fn jacobi_reconstructs_and_orders_nothing_away() {
        let mut r = Pcg32::new(1, 1);
        for _ in 0..200 {
            let s = Sym4::from_mat(&random_psd(&mut r).to_mat());
            let (l, v) = s.eigen();
            for i in 0..4 {
                for j in 0..4 {
                    let rec: f64 = (0..4).map(|k| v[i][k] * l[k] * v[j][k]).sum();
                    assert!((rec - s.get(i, j)).abs() < 1e-9, "{rec} vs {}", s.get(i, j));
                }
            }
        }
    }

    #[test]
    fn psd_check_and_repair() {
        let mut r = Pcg32::new(2, 2);
        for _ in 0..200 {
            let s = random_psd(&mut r);
            assert!(s.is_psd());
            let (rep, changed) = s.psd_repair();
            assert!(!changed && rep == s);
        }
        let bad = Sym4::diag([1.0, -0.5, 2.0, 0.0]);
        assert!(!bad.is_psd());
        let (rep, changed) = bad.psd_repair();
        assert!(changed && rep.is_psd());
        assert!((rep.get(1, 1)).abs() < 1e-12 && (rep.get(2, 2) - 2.0).abs() < 1e-12);
        // Rank-deficient but PSD (a pinhole camera's zero spatial block).
        assert!(Sym4::diag([0.0, 0.0, 1e-6, 1e-6]).is_psd());
        // A zero diagonal with coupling is indefinite, whatever the other entries.
        let mut coupled = Sym4::diag([0.0, 1.0, 1.0, 1.0]);
        coupled.set(0, 1, 1e-3);
        assert!(!coupled.is_psd());
        // Nearly singular but PSD at a large scale (eigenvalues 1e12 and ~0).
        let mut big = Sym4::diag([1e12, 1e12, 1.0, 0.0]);
        big.set(0, 1, 1e12 * (1.0 - 1e-15));
        assert!(big.is_psd());
    }

    #[test]
    fn sym2_eigen_is_exact_for_rotated_ellipses() {
        for k in 0..50 {
            let phi = -1.5 + k as f64 * 0.06;
            let (l0, l1) = (4.0, 0.25);
            let (c, s) = (phi.cos(), phi.sin());
            let m = Sym2 { a: l0 * c * c + l1 * s * s, b: (l0 - l1) * c * s, c: l0 * s * s + l1 * c * c };
            let (e0, e1, p) = m.eigen();
            assert!((e0 - l0).abs() < 1e-12 && (e1 - l1).abs() < 1e-12);
            let dp = (p - phi).rem_euclid(std::f64::consts::PI);
            assert!(dp < 1e-9 || (std::f64::consts::PI - dp) < 1e-9, "{p} vs {phi}");
        }
    }
}
