//! Pattern graphs at render time: a material's nodes compiled once into a flat program of
//! register operations ([`Program`]), run at each shading point over the point's footprint.
//!
//! Every register holds a value as a Gaussian over the footprint ([`Reg`]): its mean and the
//! covariance of its (up to three) components. A coordinate node starts the chain with the
//! point and the footprint itself (the uv covariance for `uv`, its image on the tangent plane
//! in world space for `position`); linear nodes (Mapping, separate/combine, the linear Math
//! operations and blend modes) carry mean and covariance exactly; a texture node turns the
//! footprint of its coordinate into a band-limited value and the variance it averaged away;
//! a nonlinear node (Color Ramp, the other Math operations) returns the expectation of its
//! output under the Gaussian of its input (docs/pattern_graph.md; Heitz et al. 2013). With no
//! footprint every covariance is zero and each node evaluates at the point, as Cycles does.

/// An enum of unit variants in the order of a table of names, with `ALL` (the variants in
/// that order) and `from_name` (the variant at a name's position in `$names`).
macro_rules! named_enum {
    ($(#[$meta:meta])* $name:ident in $names:path { $($variant:ident),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[allow(missing_docs)]
        pub enum $name { $($variant),* }

        impl $name {
            /// Every variant, in the order of the names table.
            pub const ALL: &'static [$name] = &[$($name::$variant),*];

            /// The variant named `name` (an entry of the names table).
            pub fn from_name(name: &str) -> Option<$name> {
                $names.iter().position(|n| *n == name).and_then(|i| Self::ALL.get(i).copied())
            }
        }
    };
}

mod brick;
mod bump;
mod color;
mod compile;
mod convert;
mod curves;
mod gauss;
mod math;
mod noise;
mod procedural;
mod unscented;
mod vector;
mod voronoi;

pub use color::{Blend, Ramp, RampMode, blend};
pub use compile::{CompileError, TextureIndex, compile};
pub use convert::ColorModel;
pub use curves::CurveTable;
pub use math::MathOp;
pub use noise::{Fbm, Moments, NoiseFootprint, OCTAVE_BLUR_A, SNOISE_VARIANCE, noise_texture, snoise};
pub use procedural::{Gradient, Wave, WaveInputs};
pub use vector::VecOp;
pub use voronoi::{Feature, FeatureStats, Metric, Voronoi, VoronoiInputs, VoronoiOut};

use crate::texture::{TexCtx, Texture, UvCovariance};
use covray_math::{Vec2, Vec3A};

/// A symmetric 3×3 covariance: xx, xy, xz, yy, yz, zz.
pub type Sym3 = [f32; 6];

/// A value over the footprint: mean components and their covariance (a float uses the first
/// component and `c[0]`), and how steep the detail behind that covariance is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reg {
    /// Mean.
    pub m: [f32; 3],
    /// Covariance.
    pub c: Sym3,
    /// The slope ratio of the variance ([`Fbm::slope_ratio`]): the averaged-away detail's
    /// per-axis slope variance, times the footprint's trace, over its variance. Only Bump
    /// reads it; the operations between a texture and a Bump carry it (module docs).
    pub rho: f32,
}

impl Reg {
    /// A constant.
    pub const fn constant(m: [f32; 3]) -> Reg {
        Reg { m, c: [0.0; 6], rho: 0.0 }
    }

    /// The first component as (mean, variance).
    #[inline]
    pub fn scalar(&self) -> Moments {
        Moments { mean: self.m[0], var: self.c[0] }
    }

    /// A float register.
    #[inline]
    pub fn from_scalar(x: Moments) -> Reg {
        Reg { m: [x.mean, 0.0, 0.0], c: [x.var, 0.0, 0.0, 0.0, 0.0, 0.0], rho: 0.0 }
    }

    /// A float broadcast to three components (a grey colour), every entry of the covariance
    /// its variance (the components are one value).
    #[inline]
    pub fn splat(x: Moments) -> Reg {
        Reg { m: [x.mean; 3], c: [x.var; 6], rho: 0.0 }
    }

    /// Component `k` as (mean, variance).
    #[inline]
    pub fn component(&self, k: usize) -> Moments {
        Moments { mean: self.m[k], var: self.c[[0, 3, 5][k]] }
    }

    /// Three independent components.
    #[inline]
    pub fn from_components(x: [Moments; 3]) -> Reg {
        Reg { m: x.map(|v| v.mean), c: [x[0].var, 0.0, 0.0, x[1].var, 0.0, x[2].var], rho: 0.0 }
    }

    /// w · x for a weight row `w`: mean and variance wᵀ C w.
    #[inline]
    pub fn dot(&self, w: [f32; 3]) -> Moments {
        let c = &self.c;
        let var = w[0] * w[0] * c[0]
            + w[1] * w[1] * c[3]
            + w[2] * w[2] * c[5]
            + 2.0 * (w[0] * w[1] * c[1] + w[0] * w[2] * c[2] + w[1] * w[2] * c[4]);
        Moments { mean: w[0] * self.m[0] + w[1] * self.m[1] + w[2] * self.m[2], var: var.max(0.0) }
    }

    /// A x + t for the 3×3 matrix `a` (rows): mean and A C Aᵀ.
    pub fn affine(&self, a: [[f32; 3]; 3], t: [f32; 3]) -> Reg {
        let m =
            std::array::from_fn(|r| a[r][0] * self.m[0] + a[r][1] * self.m[1] + a[r][2] * self.m[2] + t[r]);
        let full = sym_full(&self.c);
        // (A C Aᵀ)_ij = Σ_kl A_ik C_kl A_jl
        let mut ac = [[0.0f32; 3]; 3];
        for (i, row) in ac.iter_mut().enumerate() {
            for (l, x) in row.iter_mut().enumerate() {
                *x = (0..3).map(|k| a[i][k] * full[k][l]).sum();
            }
        }
        let e = |i: usize, j: usize| (0..3).map(|l| ac[i][l] * a[j][l]).sum::<f32>();
        Reg { m, c: [e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2)], rho: self.rho }
    }

    /// tr C: the total variance, the weight of this register's slope ratio in a sum.
    #[inline]
    fn total_var(&self) -> f32 {
        self.c[0] + self.c[3] + self.c[5]
    }
}

fn sym_full(c: &Sym3) -> [[f32; 3]; 3] {
    [[c[0], c[1], c[2]], [c[1], c[3], c[4]], [c[2], c[4], c[5]]]
}

/// Where a program runs: the shading point and its footprint, and the scene's textures.
#[derive(Clone, Copy, Debug)]
pub struct PatternCtx<'a> {
    /// Texture coordinates.
    pub uv: Vec2,
    /// Their footprint covariance (uu, uv, vv).
    pub uv_cov: [f32; 3],
    /// World-space position.
    pub p: Vec3A,
    /// The footprint on the tangent plane, in world space.
    pub p_cov: Sym3,
    /// Unit shading normal.
    pub n: Vec3A,
    /// Unit geometric normal (the tangent plane a Bump steps in).
    pub ng: Vec3A,
    /// ∂p/∂u and ∂p/∂v (zero without a parametrization: a Bump then steps with the uv fixed).
    pub dpdu: Vec3A,
    /// ∂p/∂v.
    pub dpdv: Vec3A,
    /// The mesh tangent (zero when the mesh has none: ∂p/∂u is the first tangent then).
    pub tangent: Vec3A,
    /// The textures `texture` and `normal_map` nodes read (by index).
    pub textures: &'a [Texture],
    /// Noise averages partly resolved octaves with the unscented stencil (false: the
    /// regression alone, as a Bump's side evaluations read it; bump.rs).
    pub stencil: bool,
    /// The hit's mesh attributes by slot ([`crate::geometry::SurfaceHit::attrs`]).
    pub attrs: [[f32; 3]; crate::shape::mesh::MAX_ATTRIBUTES],
}

impl PatternCtx<'static> {
    /// A point evaluation (no footprint) at `uv`, `p` with normal `n` (also the geometric
    /// normal), no parametrization and no textures.
    pub fn point(uv: Vec2, p: Vec3A, n: Vec3A) -> PatternCtx<'static> {
        PatternCtx {
            uv,
            uv_cov: [0.0; 3],
            p,
            p_cov: [0.0; 6],
            n,
            ng: n,
            dpdu: Vec3A::ZERO,
            dpdv: Vec3A::ZERO,
            tangent: Vec3A::ZERO,
            textures: &[],
            stencil: true,
            attrs: Default::default(),
        }
    }
}

/// Most registers a program may use (values on the stack of each evaluation).
pub const MAX_REGS: usize = 96;

/// Most outputs a program has: the material inputs that can be linked.
pub const MAX_OUTPUTS: usize = 8;

/// One operation of a program (register indices are `u16`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Op {
    /// uv, position and normal into three registers.
    Coords { uv: u16, position: u16, normal: u16 },
    /// out = A x + t (Mapping of a point, texture or vector).
    Affine { x: u16, a: [[f32; 3]; 3], t: [f32; 3], out: u16 },
    /// Mapping of a normal: normalize(A x).
    MapNormal { x: u16, a: [[f32; 3]; 3], out: u16 },
    /// A Mapping whose location, rotation or scale is linked: its matrix per point.
    MappingDynamic { kind: u8, x: u16, loc: u16, rot: u16, scale: u16, out: u16 },
    /// Noise Texture.
    Noise { fbm: Fbm, dims_in: u8, ins: [u16; 7], fac: u16, color: u16 },
    /// Math.
    Math { op: MathOp, clamp: bool, a: u16, b: u16, c: u16, out: u16 },
    /// Mix of colours.
    Mix { blend: Blend, clamp_factor: bool, clamp_result: bool, t: u16, a: u16, b: u16, out: u16 },
    /// Color Ramp.
    Ramp { ramp: std::sync::Arc<Ramp>, t: u16, color: u16, alpha: u16 },
    /// Map Range (interpolation 0 linear, 1 stepped, 2 smoothstep, 3 smootherstep).
    MapRange { mode: u8, clamp: bool, ins: [u16; 6], out: u16 },
    /// Clamp (range mode swaps reversed bounds).
    Clamp { range: bool, x: u16, lo: u16, hi: u16, out: u16 },
    /// Invert: mix(c, 1 − c, fac).
    Invert { fac: u16, c: u16, out: u16 },
    /// Component `k` of a 3-wide register.
    Component { x: u16, k: u8, out: u16 },
    /// Three floats into one 3-wide register.
    Combine { x: [u16; 3], out: u16 },
    /// A 3-wide register to a float: w · x (luminance or mean).
    Dot { x: u16, w: [f32; 3], out: u16 },
    /// A float broadcast to three components.
    Splat { x: u16, out: u16 },
    /// Gamma of a colour.
    Gamma { c: u16, gamma: u16, out: u16 },
    /// Bright/Contrast of a colour.
    BrightContrast { c: u16, bright: u16, contrast: u16, out: u16 },
    /// Hue/Saturation/Value: hue, saturation, value, fac, colour.
    HueSat { ins: [u16; 5], out: u16 },
    /// A colour-model change of a 3-wide register.
    ColorModel { model: ColorModel, x: u16, out: u16 },
    /// Vector Math: a, b, c, scale into the vector and value outputs.
    VectorMath { op: VecOp, ins: [u16; 4], vector: u16, value: u16 },
    /// Gradient Texture.
    Gradient { kind: Gradient, x: u16, fac: u16, color: u16 },
    /// Wave Texture: vector, scale, distortion, detail, detail scale, detail roughness, phase.
    Wave { wave: Wave, ins: [u16; 7], fac: u16, color: u16 },
    /// Voronoi Texture: vector, w, scale, detail, roughness, lacunarity, smoothness,
    /// exponent, randomness into distance, colour, position, w and radius; `stats` the
    /// feature's mean and variance over space, measured when compiled.
    Voronoi { v: Voronoi, stats: FeatureStats, ins: [u16; 9], outs: [u16; 5] },
    /// A mesh attribute (slot into [`PatternCtx::attrs`]; `u8::MAX`: one no mesh has, 0) as
    /// colour, vector and the mean of its components.
    Attribute { slot: u8, color: u16, vector: u16, fac: u16 },
    /// Brick Texture: vector, colour 1, colour 2, mortar, then the wall's geometry; `stats`
    /// its averages, measured when compiled from the geometry the node holds.
    Brick { stats: brick::BrickStats, ins: [u16; 14], color: u16, fac: u16 },
    /// RGB Curves of a colour, mixed by fac.
    Curves { table: std::sync::Arc<CurveTable>, fac: u16, c: u16, out: u16 },
    /// A scene texture (index `tex`) looked up at the uv in `uv` over its covariance.
    Texture { tex: u32, uv: u16, color: u16, alpha: u16 },
    /// A tangent-space normal map (texture index `tex`, a slope pyramid) at the uv in `uv`:
    /// the filtered mean normal in world space and the slope covariance as its covariance.
    NormalMap { tex: u32, strength: u16, uv: u16, out: u16 },
    /// Bump: the normal tilted by the slope of `height`, which the operations `deps` (indices
    /// into the program, in order) compute; they run again at two points beside the shading
    /// point (bump.rs).
    Bump {
        deps: std::sync::Arc<[u16]>,
        height: u16,
        strength: u16,
        distance: u16,
        normal: u16,
        invert: bool,
        out: u16,
    },
}

/// A compiled pattern graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// Register file at the start: constants in place, the rest zero.
    pub(crate) init: Vec<Reg>,
    /// Operations in order.
    pub(crate) ops: Vec<Op>,
    /// The registers of the material inputs, in the order they were requested.
    pub outputs: Vec<u16>,
    /// True when some operation reads the footprint (a texture or coordinate node feeds an
    /// output): the material is filterable.
    pub reads_footprint: bool,
    /// True when some operation reads world positions (its footprint is the tangent-plane
    /// covariance, which the integrator then computes).
    pub reads_position: bool,
    /// True when a normal map reads the mesh's tangent frame (the scene builds tangents).
    pub reads_tangents: bool,
    /// True when a Bump reads slope ratios: the operations carry them ([`Reg::rho`]).
    pub(crate) slopes: bool,
}

impl Program {
    /// Registers used.
    pub fn len(&self) -> usize {
        self.init.len()
    }

    /// True for a program of no registers.
    pub fn is_empty(&self) -> bool {
        self.init.is_empty()
    }

    /// Runs the program at `ctx`, leaving every register in `regs` (at least `len()` long).
    pub fn run(&self, ctx: &PatternCtx, regs: &mut [Reg]) {
        regs[..self.init.len()].copy_from_slice(&self.init);
        for op in &self.ops {
            self.step(op, ctx, regs);
        }
    }

    /// One operation: a Bump runs its height's operations again beside the point.
    #[inline]
    fn step(&self, op: &Op, ctx: &PatternCtx, regs: &mut [Reg]) {
        if let Op::Bump { .. } = op {
            bump::exec(self, op, ctx, regs);
            return;
        }
        exec(op, ctx, regs);
        if self.slopes {
            carry_rho(op, regs);
        }
    }

    /// Runs the program at `ctx` and copies its outputs to `out`; returns how many.
    #[inline]
    pub fn run_outputs(&self, ctx: &PatternCtx, out: &mut [Reg; MAX_OUTPUTS]) -> usize {
        // A register file on the stack sized to the program: most graphs need a few dozen
        // registers, and clearing all of MAX_REGS per shading point cost more than running them.
        match self.init.len() {
            0..=16 => self.run_outputs_in::<16>(ctx, out),
            17..=40 => self.run_outputs_in::<40>(ctx, out),
            _ => self.run_outputs_in::<MAX_REGS>(ctx, out),
        }
    }

    #[inline]
    fn run_outputs_in<const N: usize>(&self, ctx: &PatternCtx, out: &mut [Reg; MAX_OUTPUTS]) -> usize {
        let mut regs = [Reg::default(); N];
        self.run(ctx, &mut regs);
        let n = self.outputs.len().min(MAX_OUTPUTS);
        for (o, &r) in out.iter_mut().zip(&self.outputs[..n]) {
            *o = regs[r as usize];
        }
        n
    }
}

/// Rec.709 luminance weights: colour to float.
pub const LUMINANCE: [f32; 3] = [0.2126, 0.7152, 0.0722];

fn exec(op: &Op, ctx: &PatternCtx, r: &mut [Reg]) {
    match op {
        Op::Coords { uv, position, normal } => {
            let [uu, uvc, vv] = ctx.uv_cov;
            r[*uv as usize] = Reg { m: [ctx.uv.x, ctx.uv.y, 0.0], c: [uu, uvc, 0.0, vv, 0.0, 0.0], rho: 0.0 };
            r[*position as usize] = Reg { m: ctx.p.to_array(), c: ctx.p_cov, rho: 0.0 };
            r[*normal as usize] = Reg::constant(ctx.n.to_array());
        }
        Op::Affine { x, a, t, out } => r[*out as usize] = r[*x as usize].affine(*a, *t),
        Op::MapNormal { x, a, out } => {
            let v = r[*x as usize].affine(*a, [0.0; 3]);
            let len = (v.m[0] * v.m[0] + v.m[1] * v.m[1] + v.m[2] * v.m[2]).sqrt();
            let m = if len > 0.0 { v.m.map(|c| c / len) } else { v.m };
            r[*out as usize] = Reg::constant(m);
        }
        Op::MappingDynamic { kind, x, loc, rot, scale, out } => {
            let (x, l, ro, s) =
                (r[*x as usize], r[*loc as usize].m, r[*rot as usize].m, r[*scale as usize].m);
            r[*out as usize] = compile::mapping_apply(*kind, &x, l, ro, s);
        }
        Op::Noise { fbm, dims_in, ins, fac, color } => {
            let v = r[ins[0] as usize];
            let [w, scale, detail, rough, lac, dist] = [1, 2, 3, 4, 5, 6].map(|k| r[ins[k] as usize].m[0]);
            let f = Fbm { detail, roughness: rough, lacunarity: lac, ..*fbm };
            // The footprint in noise space: the coordinate's covariance times the scale², over
            // the dimensions the noise reads (W as one more axis).
            let fp = noise_footprint(*dims_in, &v, &r[ins[1] as usize], scale);
            let p = [v.m[0] * scale, v.m[1] * scale, v.m[2] * scale, w * scale];
            let fp = if ctx.stencil { fp } else { NoiseFootprint { rank: 0, ..fp } };
            let out = noise_texture(&f, p, dist, &fp);
            // Every channel sums the same octaves under the same footprint: one slope ratio.
            let rho = f.slope_ratio(&fp);
            r[*fac as usize] = Reg { rho, ..Reg::from_scalar(out[0]) };
            r[*color as usize] = Reg { rho, ..Reg::from_components(out) };
        }
        Op::Math { op, clamp, a, b, c, out } => {
            let mut v = math::filtered(
                *op,
                r[*a as usize].scalar(),
                r[*b as usize].scalar(),
                r[*c as usize].scalar(),
            );
            if *clamp {
                v = math::clamp(v, 0.0, 1.0);
            }
            r[*out as usize] = Reg::from_scalar(v);
        }
        Op::Mix { blend: mode, clamp_factor, clamp_result, t, a, b, out } => {
            let mut t = r[*t as usize].scalar();
            if *clamp_factor {
                t = math::clamp(t, 0.0, 1.0);
            }
            let (ra, rb) = (r[*a as usize], r[*b as usize]);
            let mean = blend(*mode, t.mean, ra.m, rb.m);
            // First-order spread per channel from each input's variance (exact for the
            // linear modes with independent inputs).
            let vars: [f32; 3] = std::array::from_fn(|k| {
                let h = |v: f32| v.max(0.0).sqrt().max(1e-6);
                let d = |dt: f32, da: f32, db: f32| {
                    let mut a2 = ra.m;
                    let mut b2 = rb.m;
                    a2[k] += da;
                    b2[k] += db;
                    blend(*mode, t.mean + dt, a2, b2)[k]
                };
                let mut s = 0.0;
                for (var, which) in [(t.var, 0), (ra.component(k).var, 1), (rb.component(k).var, 2)] {
                    if var > 0.0 {
                        let e = h(var);
                        let (p, n) = match which {
                            0 => (d(e, 0.0, 0.0), d(-e, 0.0, 0.0)),
                            1 => (d(0.0, e, 0.0), d(0.0, -e, 0.0)),
                            _ => (d(0.0, 0.0, e), d(0.0, 0.0, -e)),
                        };
                        s += 0.25 * (p - n) * (p - n);
                    }
                }
                s
            });
            let mut res: [Moments; 3] = std::array::from_fn(|k| Moments { mean: mean[k], var: vars[k] });
            if *clamp_result {
                res = res.map(|x| math::clamp(x, 0.0, 1.0));
            }
            r[*out as usize] = Reg::from_components(res);
        }
        Op::Ramp { ramp, t, color, alpha } => {
            let v = ramp.filtered(r[*t as usize].scalar());
            r[*color as usize] = Reg::from_components([v[0], v[1], v[2]]);
            r[*alpha as usize] = Reg::from_scalar(v[3]);
        }
        Op::MapRange { mode, clamp, ins, out } => {
            let [x, fmin, fmax, tmin, tmax, steps] = ins.map(|k| r[k as usize].scalar());
            r[*out as usize] =
                Reg::from_scalar(compile::map_range(*mode, *clamp, x, [fmin, fmax, tmin, tmax, steps]));
        }
        Op::Clamp { range, x, lo, hi, out } => {
            let (mut l, mut h) = (r[*lo as usize].m[0], r[*hi as usize].m[0]);
            if *range && l > h {
                std::mem::swap(&mut l, &mut h);
            }
            // min(max(x, lo), hi): with lo > hi (min_max mode) that is hi whatever x is.
            r[*out as usize] = if l > h {
                Reg::from_scalar(Moments { mean: h, var: 0.0 })
            } else {
                Reg::from_scalar(math::clamp(r[*x as usize].scalar(), l, h))
            };
        }
        Op::Invert { fac, c, out } => {
            let f = r[*fac as usize].m[0];
            let x = r[*c as usize];
            // (1 − f) c + f (1 − c) = f + (1 − 2f) c: affine per channel.
            let k = 1.0 - 2.0 * f;
            r[*out as usize] = x.affine([[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, k]], [f; 3]);
        }
        Op::Component { x, k, out } => {
            r[*out as usize] = Reg::from_scalar(r[*x as usize].component(*k as usize))
        }
        Op::Combine { x, out } => {
            r[*out as usize] = Reg::from_components(x.map(|k| r[k as usize].scalar()));
        }
        Op::Dot { x, w, out } => r[*out as usize] = Reg::from_scalar(r[*x as usize].dot(*w)),
        // Program::step runs Bump (it reads the program); the compiler folds none.
        Op::Bump { .. } => {}
        Op::NormalMap { tex, strength, uv, out } => {
            r[*out as usize] = normal_map(ctx, *tex, r[*strength as usize].m[0], &r[*uv as usize]);
        }
        Op::Texture { tex, uv, color, alpha } => {
            let tc = uv_lookup(&r[*uv as usize]);
            // The texel average over the footprint; what it averaged away is not measured
            // (docs/pattern_graph.md).
            let v = ctx.textures.get(*tex as usize).map_or([0.0; 4], |t| t.eval(&t.lookup_ctx(&tc)));
            r[*color as usize] = Reg::constant([v[0], v[1], v[2]]);
            r[*alpha as usize] = Reg::constant([v[3], 0.0, 0.0]);
        }
        Op::Splat { x, out } => {
            let v = r[*x as usize].scalar();
            r[*out as usize] = Reg::splat(v);
        }
        Op::Gamma { c, gamma, out } => {
            let (x, g) = (r[*c as usize], r[*gamma as usize].m[0]);
            r[*out as usize] =
                Reg::from_components(std::array::from_fn(|k| convert::gamma_filtered(x.component(k), g)));
        }
        Op::BrightContrast { c, bright, contrast, out } => {
            let (b, k) = (r[*bright as usize].m[0], r[*contrast as usize].m[0]);
            r[*out as usize] = convert::bright_contrast(&r[*c as usize], b, k);
        }
        Op::HueSat { ins, out } => {
            let [h, s, v, f] = [0, 1, 2, 3].map(|k| r[ins[k] as usize].m[0]);
            r[*out as usize] =
                convert::over_color(&r[ins[4] as usize], |c| convert::hue_saturation(c, h, s, v, f));
        }
        Op::ColorModel { model, x, out } => {
            r[*out as usize] = convert::over_color(&r[*x as usize], |c| model.apply(c));
        }
        Op::VectorMath { op, ins, vector, value } => {
            let [a, b, c, s] = ins.map(|k| r[k as usize]);
            let (v, x) = op.filtered(&a, &b, &c, s.scalar());
            r[*vector as usize] = v;
            r[*value as usize] = x;
        }
        Op::Gradient { kind, x, fac, color } => {
            let v = kind.filtered(&r[*x as usize]);
            r[*fac as usize] = Reg::from_scalar(v);
            r[*color as usize] = Reg::splat(v);
        }
        Op::Wave { wave, ins, fac, color } => {
            let [scale, distortion, detail, detail_scale, detail_roughness, phase] =
                [1, 2, 3, 4, 5, 6].map(|k| r[ins[k] as usize].m[0]);
            let inp = WaveInputs { scale, distortion, detail, detail_scale, detail_roughness, phase };
            let v = wave.filtered(&r[ins[0] as usize], &inp);
            r[*fac as usize] = Reg::from_scalar(v);
            r[*color as usize] = Reg::splat(v);
        }
        Op::Voronoi { v, stats, ins, outs } => {
            let x = r[ins[0] as usize];
            let [w, scale, detail, roughness, lacunarity, smoothness, exponent, randomness] =
                [1, 2, 3, 4, 5, 6, 7, 8].map(|k| r[ins[k] as usize].m[0]);
            let inp =
                VoronoiInputs { scale, detail, roughness, lacunarity, smoothness, exponent, randomness };
            let fp = noise_footprint(v.dims, &x, &r[ins[1] as usize], scale);
            let (o, var, cvar) = v.filtered(x.m, w, &inp, &fp, *stats);
            // The variance is the distance's, or the radius' for that feature.
            let radius = v.feature == Feature::NSphereRadius;
            let (dvar, rvar) = if radius { (0.0, var) } else { (var, 0.0) };
            r[outs[0] as usize] = Reg::from_scalar(Moments { mean: o.distance, var: dvar });
            r[outs[1] as usize] = Reg { m: o.color, c: [cvar, 0.0, 0.0, cvar, 0.0, cvar], rho: 0.0 };
            r[outs[2] as usize] = Reg::constant([o.position[0], o.position[1], o.position[2]]);
            r[outs[3] as usize] = Reg::constant([o.position[3], 0.0, 0.0]);
            r[outs[4] as usize] = Reg::from_scalar(Moments { mean: o.radius, var: rvar });
        }
        Op::Attribute { slot, color, vector, fac } => {
            // Vertex data varies at most once per triangle: its spread within a footprint is
            // not carried (docs/pattern_graph.md).
            let v = ctx.attrs.get(*slot as usize).copied().unwrap_or([0.0; 3]);
            r[*color as usize] = Reg::constant(v);
            r[*vector as usize] = Reg::constant(v);
            r[*fac as usize] = Reg::constant([(v[0] + v[1] + v[2]) / 3.0, 0.0, 0.0]);
        }
        Op::Brick { stats, ins, color, fac } => {
            let v = r[ins[0] as usize];
            let [c1, c2, mortar] = [1, 2, 3].map(|k| r[ins[k] as usize].m);
            let b = brick_inputs(&ins[4..].try_into().unwrap_or([0; 10]), r);
            // The footprint in rows: the coordinate's covariance (x, y) times (scale / row)².
            let fp = NoiseFootprint::from_sym3(
                &[v.c[0], v.c[1], 0.0, v.c[3], 0.0, 0.0],
                b.scale / b.row_height.abs().max(1e-6),
            );
            let (rgb, f) = brick::shade(brick::filtered(v.m, &b, &fp, *stats), c1, c2, mortar);
            r[*color as usize] = Reg::constant(rgb);
            r[*fac as usize] = Reg::constant([f, 0.0, 0.0]);
        }
        Op::Curves { table, fac, c, out } => {
            let (f, x) = (r[*fac as usize].m[0], r[*c as usize]);
            r[*out as usize] =
                Reg::from_components(std::array::from_fn(|k| table.filtered(k, f, x.component(k))));
        }
    }
}

/// The footprint in lattice cells of a `dims`-dimensional texture read at coordinate `v` and
/// W `w`, scaled by `scale`: the coordinate's covariance over the axes the dimensions read,
/// W's variance as one more axis (1D reads W alone).
fn noise_footprint(dims: u8, v: &Reg, w: &Reg, scale: f32) -> NoiseFootprint {
    let wvar = w.c[0] * scale * scale;
    let c = &v.c;
    match dims {
        1 => NoiseFootprint::POINT.with_axis(wvar),
        2 => NoiseFootprint::from_sym3(&[c[0], c[1], 0.0, c[3], 0.0, 0.0], scale),
        3 => NoiseFootprint::from_sym3(c, scale),
        _ => NoiseFootprint::from_sym3(c, scale).with_axis(wvar),
    }
}

/// The Brick geometry from the registers of its ten float inputs (scale .. squash frequency).
pub(crate) fn brick_inputs(ins: &[u16; 10], r: &[Reg]) -> brick::BrickInputs {
    let v = ins.map(|k| r[k as usize].m[0]);
    brick::BrickInputs {
        scale: v[0],
        mortar_size: v[1],
        mortar_smooth: v[2],
        bias: v[3],
        brick_width: v[4],
        row_height: v[5],
        offset: v[6],
        offset_frequency: v[7] as i32,
        squash: v[8],
        squash_frequency: v[9] as i32,
    }
}

/// The registers an operation reads and writes, without allocating: `ins[..n_in]`,
/// `outs[..n_out]`.
pub(crate) struct Operands {
    pub ins: [u16; 14],
    pub n_in: u8,
    pub outs: [u16; 5],
    pub n_out: u8,
}

impl Operands {
    fn new(ins: &[u16], outs: &[u16]) -> Operands {
        let mut o = Operands { ins: [0; 14], n_in: ins.len() as u8, outs: [0; 5], n_out: outs.len() as u8 };
        o.ins[..ins.len()].copy_from_slice(ins);
        o.outs[..outs.len()].copy_from_slice(outs);
        o
    }

    /// The registers read.
    pub fn inputs(&self) -> &[u16] {
        &self.ins[..self.n_in as usize]
    }

    /// The registers written.
    pub fn outputs(&self) -> &[u16] {
        &self.outs[..self.n_out as usize]
    }
}

/// What `op` reads and writes.
pub(crate) fn operands(op: &Op) -> Operands {
    match op {
        Op::Coords { uv, position, normal } => Operands::new(&[], &[*uv, *position, *normal]),
        Op::Affine { x, out, .. }
        | Op::MapNormal { x, out, .. }
        | Op::Component { x, out, .. }
        | Op::Dot { x, out, .. }
        | Op::Splat { x, out } => Operands::new(&[*x], &[*out]),
        Op::MappingDynamic { x, loc, rot, scale, out, .. } => {
            Operands::new(&[*x, *loc, *rot, *scale], &[*out])
        }
        Op::Noise { ins, fac, color, .. } => Operands::new(ins, &[*fac, *color]),
        Op::Math { a, b, c, out, .. } => Operands::new(&[*a, *b, *c], &[*out]),
        Op::Mix { t, a, b, out, .. } => Operands::new(&[*t, *a, *b], &[*out]),
        Op::Ramp { t, color, alpha, .. } => Operands::new(&[*t], &[*color, *alpha]),
        Op::MapRange { ins, out, .. } => Operands::new(ins, &[*out]),
        Op::Clamp { x, lo, hi, out, .. } => Operands::new(&[*x, *lo, *hi], &[*out]),
        Op::Invert { fac, c, out } => Operands::new(&[*fac, *c], &[*out]),
        Op::Combine { x, out } => Operands::new(x, &[*out]),
        Op::Gamma { c, gamma, out } => Operands::new(&[*c, *gamma], &[*out]),
        Op::BrightContrast { c, bright, contrast, out } => Operands::new(&[*c, *bright, *contrast], &[*out]),
        Op::HueSat { ins, out } => Operands::new(ins, &[*out]),
        Op::ColorModel { x, out, .. } => Operands::new(&[*x], &[*out]),
        Op::VectorMath { ins, vector, value, .. } => Operands::new(ins, &[*vector, *value]),
        Op::Gradient { x, fac, color, .. } => Operands::new(&[*x], &[*fac, *color]),
        Op::Wave { ins, fac, color, .. } => Operands::new(ins, &[*fac, *color]),
        Op::Curves { fac, c, out, .. } => Operands::new(&[*fac, *c], &[*out]),
        Op::Voronoi { ins, outs, .. } => Operands::new(ins, outs),
        Op::Brick { ins, color, fac, .. } => Operands::new(ins, &[*color, *fac]),
        Op::Attribute { color, vector, fac, .. } => Operands::new(&[], &[*color, *vector, *fac]),
        Op::Texture { uv, color, alpha, .. } => Operands::new(&[*uv], &[*color, *alpha]),
        Op::NormalMap { strength, uv, out, .. } => Operands::new(&[*strength, *uv], &[*out]),
        Op::Bump { height, strength, distance, normal, out, .. } => {
            Operands::new(&[*height, *strength, *distance, *normal], &[*out])
        }
    }
}

/// Carries slope ratios through an operation that is not a texture: its outputs get the
/// variance-weighted mean of its inputs' ratios. Exact for sums and scalings of textures
/// (slope and value variances scale alike), first-order for a smooth function of one
/// texture (both scale by f′²); a texture or Bump sets its own.
#[inline]
fn carry_rho(op: &Op, r: &mut [Reg]) {
    if matches!(
        op,
        Op::Noise { .. } | Op::Coords { .. } | Op::Bump { .. } | Op::Voronoi { .. } | Op::Attribute { .. }
    ) {
        return;
    }
    let o = operands(op);
    let (mut num, mut den) = (0.0f32, 0.0f32);
    for &i in o.inputs() {
        let x = &r[i as usize];
        let v = x.total_var();
        num += x.rho * v;
        den += v;
    }
    let rho = if den > 0.0 && num > 0.0 { num / den } else { 0.0 };
    for &k in o.outputs() {
        r[k as usize].rho = rho;
    }
}

/// The lookup of a uv register's point and covariance.
fn uv_lookup(x: &Reg) -> TexCtx {
    let cov = UvCovariance { uu: x.c[0] as f64, uv: x.c[1] as f64, vv: x.c[3] as f64 };
    let at = Vec2::new(x.m[0], x.m[1]);
    if cov == UvCovariance::ZERO { TexCtx::point(at) } else { TexCtx::with_covariance(at, cov) }
}

/// A normal map at `uv` as the material's own `normal_map` applies it (docs/conventions.md,
/// "Normal maps"): the LEAN (or Toksvig) statistics over the footprint scaled by `strength`,
/// in the frame of the shading normal and the mesh tangent (∂p/∂u without one), the bitangent
/// signed by the uv orientation. The mean normal, and the slope covariance carried onto the
/// tangent plane in world space. Anything unusable is the shading normal itself.
fn normal_map(ctx: &PatternCtx, tex: u32, strength: f32, uv: &Reg) -> Reg {
    let flat = Reg::constant(ctx.n.to_array());
    let Some(texture @ Texture::NormalMap(map)) = ctx.textures.get(tex as usize) else {
        return flat;
    };
    let t = if ctx.tangent != Vec3A::ZERO { ctx.tangent } else { ctx.dpdu };
    let base = covray_math::frame::Frame::from_z_and_tangent(ctx.n, t);
    let st = map.stats(&texture.lookup_ctx(&uv_lookup(uv))).scaled(strength.max(0.0));
    let w = crate::shape::tangents::bitangent_sign(base.n, base.s, ctx.dpdv);
    let (s, b) = (base.s, base.t * w);
    let n = (s * st.mean.x + b * st.mean.y + base.n).normalize_or_zero();
    if !n.is_finite() || n == Vec3A::ZERO {
        return flat;
    }
    let [xx, xy, yy] = st.cov;
    // C = xx s sᵀ + xy (s bᵀ + b sᵀ) + yy b bᵀ.
    let e = |i: usize, j: usize| xx * s[i] * s[j] + xy * (s[i] * b[j] + b[i] * s[j]) + yy * b[i] * b[j];
    let c = [e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2)];
    if !c.iter().all(|x| x.is_finite()) {
        return Reg::constant(n.to_array());
    }
    Reg { m: n.to_array(), c, rho: 0.0 }
}
