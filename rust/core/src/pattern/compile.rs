//! From a material's nodes (`covray_scene::graph`) to a [`Program`]: only the nodes the
//! material's inputs reach are compiled (dead nodes are dropped), in dependency order; nodes
//! whose inputs are all constant are evaluated here and become constants (folding); two nodes
//! of the same type, parameters and input registers share one set of outputs
//! (deduplication); type conversions are explicit operations, made once per register.

use super::color::{Blend, Ramp, RampMode};
use super::convert::ColorModel;
use super::curves::CurveTable;
use super::gauss::expect;
use super::math::{self, MathOp};
use super::noise::{Fbm, Moments};
use super::procedural::{Gradient, Wave};
use super::vector::VecOp;
use super::voronoi::{Feature, Metric, Voronoi, VoronoiInputs};
use super::{LUMINANCE, MAX_REGS, Op, PatternCtx, Program, Reg, exec, operands};
use covray_math::{Vec2, Vec3A};
use covray_scene::NormalFiltering;
use covray_scene::graph::{Implicit, LinkDesc, NodeDesc, NodeSpec, SocketType, SocketValue, node_spec};
use std::collections::HashMap;
use std::sync::Arc;

/// Where the textures a graph names are in the scene's texture table.
#[derive(Clone, Copy, Debug)]
pub struct TextureIndex<'a> {
    /// Scene textures by name (`texture` nodes).
    pub images: &'a HashMap<String, u32>,
    /// Normal maps' slope pyramids by (texture, flip_y, filtering) (`normal_map` nodes).
    pub normal_maps: &'a HashMap<(String, bool, NormalFiltering), u32>,
    /// The mesh attributes hits carry, by slot (`attribute` nodes; another name reads 0).
    pub attributes: &'a [String],
}

/// Both tables empty.
type NoTextures = (HashMap<String, u32>, HashMap<(String, bool, NormalFiltering), u32>);

impl TextureIndex<'static> {
    /// No textures (a graph with a texture node does not compile).
    pub fn none() -> TextureIndex<'static> {
        static EMPTY: std::sync::LazyLock<NoTextures> = std::sync::LazyLock::new(Default::default);
        TextureIndex { images: &EMPTY.0, normal_maps: &EMPTY.1, attributes: &[] }
    }
}

/// Why a graph does not compile (validation catches all of these first; the compiler checks
/// again so that it never indexes out of range).
#[derive(Clone, Debug, PartialEq)]
pub struct CompileError {
    /// The node's id.
    pub node: String,
    /// What is wrong.
    pub message: String,
}

struct Compiler<'a> {
    nodes: &'a [NodeDesc],
    textures: &'a TextureIndex<'a>,
    ids: HashMap<&'a str, usize>,
    regs: Vec<Reg>,
    constant: Vec<bool>,
    ops: Vec<Op>,
    /// (node, output) → register.
    outputs: HashMap<(usize, usize), u16>,
    consts: HashMap<[u32; 3], u16>,
    converted: HashMap<(u16, SocketType), u16>,
    dedup: HashMap<String, Vec<u16>>,
    coords: Option<[u16; 3]>,
    state: Vec<u8>,
}

fn err(node: &str, message: impl Into<String>) -> CompileError {
    CompileError { node: node.into(), message: message.into() }
}

/// Compiles `nodes` for the material inputs `wanted` (each a link and the type the input
/// takes); the program's `outputs` are their registers in order. `textures` gives the index
/// of each scene texture a `texture` node names and of each normal map a `normal_map` node
/// reads.
pub fn compile(
    nodes: &[NodeDesc],
    wanted: &[(LinkDesc, SocketType)],
    textures: &TextureIndex,
) -> Result<Program, CompileError> {
    let mut c = Compiler {
        nodes,
        textures,
        ids: nodes.iter().enumerate().map(|(i, n)| (n.id.as_str(), i)).collect(),
        regs: Vec::new(),
        constant: Vec::new(),
        ops: Vec::new(),
        outputs: HashMap::new(),
        consts: HashMap::new(),
        converted: HashMap::new(),
        dedup: HashMap::new(),
        coords: None,
        state: vec![0; nodes.len()],
    };
    let mut outs = Vec::new();
    for (link, ty) in wanted {
        let (reg, from) = c.link(link, "")?;
        outs.push(c.convert(reg, from, *ty)?);
    }
    let used: std::collections::HashSet<u16> =
        c.ops.iter().flat_map(inputs_of).chain(outs.iter().copied()).collect();
    let (reads_footprint, reads_position) = match c.coords {
        Some([uv, p, _]) => (used.contains(&uv) || used.contains(&p), used.contains(&p)),
        None => (false, false),
    };
    // A Bump steps across the tangent plane by the footprint and reads its slopes there.
    let slopes = c.ops.iter().any(|o| matches!(o, Op::Bump { .. }));
    let reads_tangents = c.ops.iter().any(|o| matches!(o, Op::NormalMap { .. }));
    Ok(Program {
        init: c.regs,
        ops: c.ops,
        outputs: outs,
        reads_footprint: reads_footprint || slopes,
        reads_position: reads_position || slopes,
        reads_tangents,
        slopes,
    })
}

impl<'a> Compiler<'a> {
    fn alloc(&mut self, value: Reg, constant: bool) -> Result<u16, CompileError> {
        if self.regs.len() >= MAX_REGS {
            return Err(err("", format!("the graph needs more than {MAX_REGS} values")));
        }
        self.regs.push(value);
        self.constant.push(constant);
        Ok((self.regs.len() - 1) as u16)
    }

    fn constant(&mut self, m: [f32; 3]) -> Result<u16, CompileError> {
        let key = m.map(f32::to_bits);
        if let Some(&r) = self.consts.get(&key) {
            return Ok(r);
        }
        let r = self.alloc(Reg::constant(m), true)?;
        self.consts.insert(key, r);
        Ok(r)
    }

    /// The register of `link`'s output and its type, compiling its node first.
    fn link(&mut self, link: &LinkDesc, from: &str) -> Result<(u16, SocketType), CompileError> {
        let Some(&j) = self.ids.get(link.node.as_str()) else {
            return Err(err(from, format!("link to unknown node `{}`", link.node)));
        };
        let spec = node_spec(&self.nodes[j].kind)
            .ok_or_else(|| err(&link.node, format!("unknown node type `{}`", self.nodes[j].kind)))?;
        let (k, ty) = spec.output(link.output.as_deref()).ok_or_else(|| {
            err(&link.node, format!("no output `{}`", link.output.as_deref().unwrap_or("")))
        })?;
        self.node(j)?;
        Ok((self.outputs[&(j, k)], ty))
    }

    fn convert(&mut self, reg: u16, from: SocketType, to: SocketType) -> Result<u16, CompileError> {
        use SocketType::*;
        let op = match (from, to) {
            (a, b) if a == b => return Ok(reg),
            (Color, Vector) | (Vector, Color) => return Ok(reg),
            (Float, _) => |x, out| Op::Splat { x, out },
            (Color, Float) => |x, out| Op::Dot { x, w: LUMINANCE, out },
            (Vector, Float) => |x, out| Op::Dot { x, w: [1.0 / 3.0; 3], out },
            _ => unreachable!(),
        };
        if let Some(&r) = self.converted.get(&(reg, to)) {
            return Ok(r);
        }
        let out = self.alloc(Reg::default(), false)?;
        self.emit(op(reg, out), &[reg]);
        self.converted.insert((reg, to), out);
        Ok(out)
    }

    /// The register feeding input `name` of node `i` (of type `ty`, default `default`).
    fn input(&mut self, i: usize, spec: &NodeSpec, name: &str) -> Result<u16, CompileError> {
        let (_, socket) =
            spec.input(name).ok_or_else(|| err(&self.nodes[i].id, format!("no input `{name}`")))?;
        let node = &self.nodes[i];
        match node.inputs.get(name) {
            Some(SocketValue::Link(l)) => {
                let l = l.clone();
                let (reg, from) = self.link(&l, &node.id)?;
                self.convert(reg, from, socket.ty)
            }
            Some(SocketValue::Number(x)) => {
                self.constant(if socket.ty == SocketType::Float { [*x, 0.0, 0.0] } else { [*x; 3] })
            }
            Some(SocketValue::Components(xs)) => {
                let m = match xs.len() {
                    1 => [xs[0]; 3],
                    3 => [xs[0], xs[1], xs[2]],
                    _ => return Err(err(&node.id, format!("input `{name}` needs 1 or 3 numbers"))),
                };
                self.constant(if socket.ty == SocketType::Float { [m[0], 0.0, 0.0] } else { m })
            }
            None if socket.implicit == Implicit::Uv => Ok(self.coords()?[0]),
            None if socket.implicit == Implicit::Normal => Ok(self.coords()?[2]),
            None => self.constant(if socket.ty == SocketType::Float {
                [socket.default[0], 0.0, 0.0]
            } else {
                socket.default
            }),
        }
    }

    fn coords(&mut self) -> Result<[u16; 3], CompileError> {
        if let Some(c) = self.coords {
            return Ok(c);
        }
        let c = [
            self.alloc(Reg::default(), false)?,
            self.alloc(Reg::default(), false)?,
            self.alloc(Reg::default(), false)?,
        ];
        self.ops.push(Op::Coords { uv: c[0], position: c[1], normal: c[2] });
        self.coords = Some(c);
        Ok(c)
    }

    /// Appends `op` (reading `ins`), or evaluates it now if every input is constant.
    fn emit(&mut self, op: Op, ins: &[u16]) {
        // An attribute has no inputs but reads the shading point: never folded.
        let reads_point = matches!(op, Op::Attribute { .. });
        if !reads_point && ins.iter().all(|&r| self.constant[r as usize]) {
            let ctx = PatternCtx::point(Vec2::ZERO, Vec3A::ZERO, Vec3A::Z);
            exec(&op, &ctx, &mut self.regs);
            for o in outputs_of(&op) {
                self.constant[o as usize] = true;
            }
        } else {
            self.ops.push(op);
        }
    }

    fn node(&mut self, i: usize) -> Result<(), CompileError> {
        match self.state[i] {
            2 => return Ok(()),
            1 => return Err(err(&self.nodes[i].id, "the node is part of a cycle")),
            _ => {}
        }
        self.state[i] = 1;
        let node = &self.nodes[i];
        let spec = node_spec(&node.kind)
            .ok_or_else(|| err(&node.id, format!("unknown node type `{}`", node.kind)))?;
        if spec.kind == "texture_coordinate" {
            let c = self.coords()?;
            for k in 0..3 {
                self.outputs.insert((i, k), c[k]);
            }
            self.state[i] = 2;
            return Ok(());
        }
        let ins: Vec<u16> =
            spec.inputs.iter().map(|s| self.input(i, spec, s.name)).collect::<Result<_, _>>()?;
        if matches!(spec.kind, "separate_xyz" | "separate_rgb" | "separate_hsv" | "separate_hsl") {
            let x = match spec.kind {
                "separate_hsv" => self
                    .dedup_op(Op::ColorModel { model: ColorModel::ToHsv, x: ins[0], out: u16::MAX }, &ins)?
                    [0],
                "separate_hsl" => self
                    .dedup_op(Op::ColorModel { model: ColorModel::ToHsl, x: ins[0], out: u16::MAX }, &ins)?
                    [0],
                _ => ins[0],
            };
            for k in 0..3u8 {
                let out = self.dedup_op(Op::Component { x, k, out: u16::MAX }, &[x])?;
                self.outputs.insert((i, k as usize), out[0]);
            }
            self.state[i] = 2;
            return Ok(());
        }
        if spec.kind == "bump" {
            let [strength, distance, height, normal] = ins[..] else {
                return Err(err(&self.nodes[i].id, "bump takes 4 inputs"));
            };
            if self.constant[height as usize] {
                // A flat height tilts nothing: the normal passes through.
                self.outputs.insert((i, 0), normal);
            } else {
                let deps = self.deps_of(height);
                let invert = self.nodes[i].flag(spec, "invert");
                let op = Op::Bump { deps, height, strength, distance, normal, invert, out: u16::MAX };
                let outs = self.dedup_op(op, &ins)?;
                self.outputs.insert((i, 0), outs[0]);
            }
            self.state[i] = 2;
            return Ok(());
        }
        let op = self.op_for(i, spec, &ins)?;
        let outs = self.dedup_op(op, &ins)?;
        for (k, r) in outs.iter().enumerate().take(spec.outputs.len()) {
            self.outputs.insert((i, k), *r);
        }
        self.state[i] = 2;
        Ok(())
    }

    /// The operations, in program order, that register `reg` depends on (those writing it
    /// and, transitively, what they read).
    fn deps_of(&self, reg: u16) -> Arc<[u16]> {
        let mut needed = std::collections::HashSet::from([reg]);
        let mut deps = Vec::new();
        for (k, op) in self.ops.iter().enumerate().rev() {
            let o = operands(op);
            if o.outputs().iter().any(|r| needed.contains(r)) {
                deps.push(k as u16);
                needed.extend(o.inputs().iter().copied());
            }
        }
        deps.reverse();
        deps.into()
    }

    /// The output registers of `op` (placeholder outputs), shared with an equal operation
    /// compiled before, or allocated and emitted.
    fn dedup_op(&mut self, op: Op, ins: &[u16]) -> Result<Vec<u16>, CompileError> {
        let key = format!("{op:?}");
        if let Some(o) = self.dedup.get(&key) {
            return Ok(o.clone());
        }
        let mut op = op;
        let n = outputs_of(&op).len();
        let regs: Vec<u16> = (0..n).map(|_| self.alloc(Reg::default(), false)).collect::<Result<_, _>>()?;
        set_outputs(&mut op, &regs);
        self.emit(op, ins);
        self.dedup.insert(key, regs.clone());
        Ok(regs)
    }

    /// The operation of node `i` with placeholder outputs.
    fn op_for(&mut self, i: usize, spec: &NodeSpec, ins: &[u16]) -> Result<Op, CompileError> {
        const X: u16 = u16::MAX;
        let node = &self.nodes[i];
        Ok(match spec.kind {
            "mapping" => {
                let kind = node.choice_index(spec, "type") as u8;
                let (x, loc, rot, scale) = (ins[0], ins[1], ins[2], ins[3]);
                if [loc, rot, scale].iter().all(|&r| self.constant[r as usize]) {
                    let (a, t) = mapping_matrix(
                        kind,
                        self.regs[loc as usize].m,
                        self.regs[rot as usize].m,
                        self.regs[scale as usize].m,
                    );
                    if kind == 3 { Op::MapNormal { x, a, out: X } } else { Op::Affine { x, a, t, out: X } }
                } else {
                    Op::MappingDynamic { kind, x, loc, rot, scale, out: X }
                }
            }
            "noise" => {
                let dims = match node.choice(spec, "dimensions") {
                    "1d" => 1,
                    "2d" => 2,
                    "4d" => 4,
                    _ => 3,
                };
                let fbm = Fbm {
                    dims,
                    detail: 0.0,
                    roughness: 0.0,
                    lacunarity: 0.0,
                    normalize: node.flag(spec, "normalize"),
                };
                let ins7: [u16; 7] = ins.try_into().map_err(|_| err(&node.id, "noise takes 7 inputs"))?;
                Op::Noise { fbm, dims_in: dims as u8, ins: ins7, fac: X, color: X }
            }
            "math" => {
                let op = MathOp::from_name(node.choice(spec, "operation")).unwrap_or(MathOp::Add);
                Op::Math { op, clamp: node.flag(spec, "clamp"), a: ins[0], b: ins[1], c: ins[2], out: X }
            }
            "mix" => Op::Mix {
                blend: Blend::from_name(node.choice(spec, "blend")).unwrap_or(Blend::Mix),
                clamp_factor: node.flag(spec, "clamp_factor"),
                clamp_result: node.flag(spec, "clamp_result"),
                t: ins[0],
                a: ins[1],
                b: ins[2],
                out: X,
            },
            "color_ramp" => {
                let mode = match node.choice(spec, "interpolation") {
                    "constant" => RampMode::Constant,
                    "ease" => RampMode::Ease,
                    _ => RampMode::Linear,
                };
                Op::Ramp { ramp: Arc::new(Ramp { mode, stops: node.stops() }), t: ins[0], color: X, alpha: X }
            }
            "map_range" => {
                let mode = node.choice_index(spec, "interpolation") as u8;
                let ins6: [u16; 6] = ins.try_into().map_err(|_| err(&node.id, "map range takes 6 inputs"))?;
                Op::MapRange { mode, clamp: node.flag(spec, "clamp"), ins: ins6, out: X }
            }
            "clamp" => Op::Clamp {
                range: node.choice(spec, "mode") == "range",
                x: ins[0],
                lo: ins[1],
                hi: ins[2],
                out: X,
            },
            "invert" => Op::Invert { fac: ins[0], c: ins[1], out: X },
            "texture" => {
                let name = node.text("texture");
                let Some(&tex) = self.textures.images.get(name) else {
                    return Err(err(&node.id, format!("texture `{name}` is not in the scene")));
                };
                Op::Texture { tex, uv: ins[0], color: X, alpha: X }
            }
            "normal_map" => {
                let filtering = match node.choice(spec, "filtering") {
                    "toksvig" => NormalFiltering::Toksvig,
                    _ => NormalFiltering::Lean,
                };
                let key = (node.text("texture").to_string(), node.flag(spec, "flip_y"), filtering);
                let Some(&tex) = self.textures.normal_maps.get(&key) else {
                    return Err(err(&node.id, format!("normal map `{}` is not in the scene", key.0)));
                };
                Op::NormalMap { tex, strength: ins[0], uv: ins[1], out: X }
            }
            "combine_xyz" | "combine_rgb" => Op::Combine { x: [ins[0], ins[1], ins[2]], out: X },
            "combine_hsv" | "combine_hsl" => {
                let hsv = self.dedup_op(Op::Combine { x: [ins[0], ins[1], ins[2]], out: X }, ins)?[0];
                let model =
                    if spec.kind == "combine_hsv" { ColorModel::FromHsv } else { ColorModel::FromHsl };
                Op::ColorModel { model, x: hsv, out: X }
            }
            "gamma" => Op::Gamma { c: ins[0], gamma: ins[1], out: X },
            "bright_contrast" => Op::BrightContrast { c: ins[0], bright: ins[1], contrast: ins[2], out: X },
            "hue_saturation" => Op::HueSat {
                ins: ins.try_into().map_err(|_| err(&node.id, "hue/saturation takes 5 inputs"))?,
                out: X,
            },
            "vector_math" => Op::VectorMath {
                op: VecOp::from_name(node.choice(spec, "operation")).unwrap_or(VecOp::Add),
                ins: ins.try_into().map_err(|_| err(&node.id, "vector math takes 4 inputs"))?,
                vector: X,
                value: X,
            },
            "gradient" => {
                let kind = Gradient::from_index(node.choice_index(spec, "gradient_type"));
                Op::Gradient { kind, x: ins[0], fac: X, color: X }
            }
            "wave" => {
                let pick = |name: &str| node.choice_index(spec, name) as u8;
                let rings = node.choice(spec, "wave_type") == "rings";
                let direction = pick(if rings { "rings_direction" } else { "bands_direction" });
                let wave = Wave { rings, direction, profile: pick("profile") };
                let ins7 = ins.try_into().map_err(|_| err(&node.id, "wave takes 7 inputs"))?;
                Op::Wave { wave, ins: ins7, fac: X, color: X }
            }
            "voronoi" => {
                let pick = |name: &str| node.choice_index(spec, name);
                let dims = [3u8, 1, 2, 4][pick("dimensions")];
                let feature = [
                    Feature::F1,
                    Feature::F2,
                    Feature::SmoothF1,
                    Feature::DistanceToEdge,
                    Feature::NSphereRadius,
                ][pick("feature")];
                let metric = [Metric::Euclidean, Metric::Manhattan, Metric::Chebychev, Metric::Minkowski]
                    [pick("distance")];
                let lattice = node.choice(spec, "hash") == "pcg";
                let v = Voronoi { dims, feature, metric, normalize: node.flag(spec, "normalize"), lattice };
                let ins9: [u16; 9] = ins.try_into().map_err(|_| err(&node.id, "voronoi takes 9 inputs"))?;
                // The feature's statistics at the smoothness, exponent and randomness the node
                // holds (their defaults where they are linked).
                let at = |k: usize, default: f32| {
                    if self.constant[ins9[k] as usize] { self.regs[ins9[k] as usize].m[0] } else { default }
                };
                let inp = VoronoiInputs {
                    scale: 1.0,
                    detail: 0.0,
                    roughness: 0.5,
                    lacunarity: 2.0,
                    smoothness: at(6, 1.0),
                    exponent: at(7, 0.5),
                    randomness: at(8, 1.0),
                };
                Op::Voronoi { v, stats: v.stats(&inp), ins: ins9, outs: [X; 5] }
            }
            "brick" => {
                let ins14: [u16; 14] = ins.try_into().map_err(|_| err(&node.id, "brick takes 14 inputs"))?;
                // The wall's averages from the geometry the node holds (linked inputs at their
                // compile-time values, the defaults).
                let geometry: [u16; 10] = ins14[4..].try_into().unwrap_or([0; 10]);
                let stats = super::brick::stats(&super::brick_inputs(&geometry, &self.regs));
                Op::Brick { stats, ins: ins14, color: X, fac: X }
            }
            "attribute" => {
                let name = node.text("name");
                let slot =
                    self.textures.attributes.iter().position(|a| a == name).map_or(u8::MAX, |k| k as u8);
                Op::Attribute { slot, color: X, vector: X, fac: X }
            }
            "rgb_curves" => {
                let [lo, hi] = node.range("range");
                let table = CurveTable {
                    lo,
                    hi,
                    extrapolate: node.flag(spec, "extrapolate"),
                    samples: node.curve("curves"),
                };
                Op::Curves { table: Arc::new(table), fac: ins[0], c: ins[1], out: X }
            }
            other => return Err(err(&node.id, format!("node type `{other}` cannot be compiled"))),
        })
    }
}

/// The registers an operation writes, to set.
fn outputs_mut(op: &mut Op) -> Vec<&mut u16> {
    match op {
        Op::Coords { uv, position, normal } => vec![uv, position, normal],
        Op::Noise { fac, color, .. } => vec![fac, color],
        Op::Ramp { color, alpha, .. } | Op::Texture { color, alpha, .. } => vec![color, alpha],
        Op::Gradient { fac, color, .. } | Op::Wave { fac, color, .. } => vec![fac, color],
        Op::VectorMath { vector, value, .. } => vec![vector, value],
        Op::Brick { color, fac, .. } => vec![color, fac],
        Op::Attribute { color, vector, fac, .. } => vec![color, vector, fac],
        Op::Voronoi { outs, .. } => outs.iter_mut().collect(),
        Op::Component { out, .. }
        | Op::Affine { out, .. }
        | Op::MapNormal { out, .. }
        | Op::MappingDynamic { out, .. }
        | Op::Math { out, .. }
        | Op::Mix { out, .. }
        | Op::MapRange { out, .. }
        | Op::Clamp { out, .. }
        | Op::Invert { out, .. }
        | Op::Combine { out, .. }
        | Op::Dot { out, .. }
        | Op::Splat { out, .. }
        | Op::NormalMap { out, .. }
        | Op::Bump { out, .. }
        | Op::Gamma { out, .. }
        | Op::BrightContrast { out, .. }
        | Op::HueSat { out, .. }
        | Op::ColorModel { out, .. }
        | Op::Curves { out, .. } => vec![out],
    }
}

/// The registers an operation writes.
fn outputs_of(op: &Op) -> Vec<u16> {
    operands(op).outputs().to_vec()
}

fn set_outputs(op: &mut Op, regs: &[u16]) {
    for (r, &v) in outputs_mut(op).into_iter().zip(regs) {
        *r = v;
    }
}

/// The registers an operation reads.
fn inputs_of(op: &Op) -> Vec<u16> {
    operands(op).inputs().to_vec()
}

/// Blender's Euler XYZ rotation (radians): R = Rz · Ry · Rx.
fn euler_xyz(r: [f32; 3]) -> [[f32; 3]; 3] {
    let (sx, cx) = r[0].sin_cos();
    let (sy, cy) = r[1].sin_cos();
    let (sz, cz) = r[2].sin_cos();
    [
        [cy * cz, sx * sy * cz - cx * sz, cx * sy * cz + sx * sz],
        [cy * sz, sx * sy * sz + cx * cz, cx * sy * sz - sx * cz],
        [-sy, sx * cy, cx * cy],
    ]
}

fn safe_inv(x: f32) -> f32 {
    if x != 0.0 { 1.0 / x } else { 0.0 }
}

/// The Mapping node as x ↦ A x + t (`kind` 0 point, 1 texture, 2 vector, 3 normal; a normal
/// is normalized after A).
pub(crate) fn mapping_matrix(
    kind: u8,
    loc: [f32; 3],
    rot: [f32; 3],
    scale: [f32; 3],
) -> ([[f32; 3]; 3], [f32; 3]) {
    let r = euler_xyz(rot);
    match kind {
        // texture: S⁻¹ Rᵀ (x − L)
        1 => {
            let a: [[f32; 3]; 3] =
                std::array::from_fn(|i| std::array::from_fn(|j| safe_inv(scale[i]) * r[j][i]));
            let t = std::array::from_fn(|i| -(a[i][0] * loc[0] + a[i][1] * loc[1] + a[i][2] * loc[2]));
            (a, t)
        }
        // normal: R S⁻¹
        3 => (std::array::from_fn(|i| std::array::from_fn(|j| r[i][j] * safe_inv(scale[j]))), [0.0; 3]),
        // point (R S x + L) and vector (R S x)
        _ => {
            let a = std::array::from_fn(|i| std::array::from_fn(|j| r[i][j] * scale[j]));
            (a, if kind == 0 { loc } else { [0.0; 3] })
        }
    }
}

/// A Mapping with linked location, rotation or scale, at one point.
pub(crate) fn mapping_apply(kind: u8, x: &Reg, loc: [f32; 3], rot: [f32; 3], scale: [f32; 3]) -> Reg {
    let (a, t) = mapping_matrix(kind, loc, rot, scale);
    let v = x.affine(a, t);
    if kind != 3 {
        return v;
    }
    let len = (v.m[0] * v.m[0] + v.m[1] * v.m[1] + v.m[2] * v.m[2]).sqrt();
    Reg::constant(if len > 0.0 { v.m.map(|c| c / len) } else { v.m })
}

/// Map Range over a footprint: the factor is affine in the value when the ranges are fixed;
/// stepped and smooth interpolations are integrated against its Gaussian.
pub(crate) fn map_range(mode: u8, clamp: bool, x: Moments, r: [Moments; 5]) -> Moments {
    let [fmin, fmax, tmin, tmax, steps] = r.map(|m| m.mean);
    let d = fmax - fmin;
    let k = if d != 0.0 { 1.0 / d } else { 0.0 };
    let f = Moments { mean: (x.mean - fmin) * k, var: x.var * k * k };
    let shape = |t: f32| -> f32 {
        match mode {
            1 => {
                if steps > 0.0 {
                    (t * (steps + 1.0)).floor() / steps
                } else {
                    0.0
                }
            }
            2 => {
                let t = t.clamp(0.0, 1.0);
                (3.0 - 2.0 * t) * t * t
            }
            3 => {
                let t = t.clamp(0.0, 1.0);
                t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
            }
            _ => t,
        }
    };
    let g = if mode == 0 {
        f
    } else {
        let s = f.var.sqrt();
        let breaks: Vec<f32> = if mode == 1 && steps > 0.0 && s * (steps + 1.0) < 6.0 {
            let n = (steps + 1.0) as i32;
            (-1..=n + 1).map(|j| j as f32 / (steps + 1.0)).collect()
        } else {
            vec![0.0, 1.0]
        };
        math::moments(expect(shape, f.mean, s, &breaks))
    };
    let span = tmax - tmin;
    let mut out = Moments { mean: tmin + g.mean * span, var: g.var * span * span };
    if clamp && mode <= 1 {
        out = math::clamp(out, tmin.min(tmax), tmin.max(tmax));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_scene::graph::SocketType::{Color, Float};

    fn nodes(v: serde_json::Value) -> Vec<NodeDesc> {
        serde_json::from_value(v).expect("nodes")
    }

    fn link(node: &str, output: Option<&str>) -> LinkDesc {
        LinkDesc { node: node.into(), output: output.map(str::to_string) }
    }

    fn run(p: &Program, ctx: &PatternCtx) -> Vec<Reg> {
        let mut regs = vec![Reg::default(); p.len()];
        p.run(ctx, &mut regs);
        p.outputs.iter().map(|&r| regs[r as usize]).collect()
    }

    #[test]
    fn constants_fold_and_dead_nodes_are_dropped() {
        let n = nodes(serde_json::json!([
            {"id": "sum", "type": "math", "inputs": {"a": 2, "b": 3}},
            {"id": "half", "type": "math", "inputs": {"a": {"node": "sum"}, "b": 0.5}, "params": {"operation": "multiply"}},
            {"id": "unused", "type": "noise", "inputs": {"scale": 90}}
        ]));
        let p = compile(&n, &[(link("half", None), Float)], &TextureIndex::none()).unwrap();
        assert!(p.ops.is_empty(), "{:?}", p.ops);
        assert!(!p.reads_footprint);
        let out = run(&p, &PatternCtx::point(Vec2::ZERO, Vec3A::ZERO, Vec3A::Z));
        assert_eq!(out[0].m[0], 2.5);
    }

    #[test]
    fn converter_nodes_fold_to_blenders_values() {
        let n = nodes(serde_json::json!([
            {"id": "red", "type": "combine_hsv", "inputs": {"h": 0, "s": 1, "v": 1}},
            {"id": "hsl", "type": "separate_hsl", "inputs": {"color": {"node": "red"}}},
            {"id": "g", "type": "gamma", "inputs": {"color": [0.5, 0.25, -0.5], "gamma": 2}},
            {"id": "bc", "type": "bright_contrast", "inputs": {"color": [0.5, 0.1, 0.9], "bright": 0.1, "contrast": 1}},
            {"id": "curve", "type": "rgb_curves", "inputs": {"color": [0.3, 0.6, 0.9]}},
            {"id": "vm", "type": "vector_math", "inputs": {"a": [3, 4, 0]}, "params": {"operation": "length"}}
        ]));
        let outs = [
            (link("red", None), Color),
            (link("hsl", Some("l")), Float),
            (link("g", None), Color),
            (link("bc", None), Color),
            (link("curve", None), Color),
            (link("vm", Some("value")), Float),
        ];
        let p = compile(&n, &outs, &TextureIndex::none()).unwrap();
        assert!(p.ops.is_empty(), "{:?}", p.ops);
        let out = run(&p, &PatternCtx::point(Vec2::ZERO, Vec3A::ZERO, Vec3A::Z));
        let want: [[f32; 3]; 6] = [
            [1.0, 0.0, 0.0],
            [0.5, 0.0, 0.0],
            [0.25, 0.0625, -0.5],
            // 2x + (0.1 − 0.5), clamped at 0.
            [0.6, 0.0, 1.4],
            [0.3, 0.6, 0.9],
            [5.0, 0.0, 0.0],
        ];
        for (k, w) in want.iter().enumerate() {
            let width = if matches!(outs[k].1, Float) { 1 } else { 3 };
            for c in 0..width {
                assert!((out[k].m[c] - w[c]).abs() < 1e-6, "output {k}: {:?} vs {w:?}", out[k].m);
            }
        }
    }

    #[test]
    fn equal_nodes_share_one_operation_and_conversions_are_explicit() {
        let n = nodes(serde_json::json!([
            {"id": "tc", "type": "texture_coordinate"},
            {"id": "n1", "type": "noise", "inputs": {"vector": {"node": "tc", "output": "position"}}},
            {"id": "n2", "type": "noise", "inputs": {"vector": {"node": "tc", "output": "position"}}},
            {"id": "m", "type": "mix", "inputs": {"a": {"node": "n1", "output": "color"}, "b": {"node": "n2", "output": "color"}}}
        ]));
        let p = compile(&n, &[(link("m", None), Color), (link("m", None), Float)], &TextureIndex::none())
            .unwrap();
        let noises = p.ops.iter().filter(|o| matches!(o, Op::Noise { .. })).count();
        assert_eq!(noises, 1, "{:?}", p.ops);
        assert!(p.ops.iter().any(|o| matches!(o, Op::Dot { w, .. } if *w == LUMINANCE)));
        assert!(p.reads_footprint && p.reads_position);
        // A mix of a colour with itself is that colour; its float is the luminance.
        let ctx = PatternCtx::point(Vec2::ZERO, Vec3A::new(0.3, 0.7, 0.1), Vec3A::Z);
        let out = run(&p, &ctx);
        let lum = LUMINANCE[0] * out[0].m[0] + LUMINANCE[1] * out[0].m[1] + LUMINANCE[2] * out[0].m[2];
        assert!((out[1].m[0] - lum).abs() < 1e-6);
    }

    #[test]
    fn an_unlinked_texture_vector_reads_the_uv() {
        let n = nodes(serde_json::json!([{"id": "n", "type": "noise", "inputs": {"scale": 3}}]));
        let p = compile(&n, &[(link("n", Some("fac")), Float)], &TextureIndex::none()).unwrap();
        assert!(p.reads_footprint && !p.reads_position);
        let at = |u: f32| run(&p, &PatternCtx::point(Vec2::new(u, 0.25), Vec3A::ZERO, Vec3A::Z))[0].m[0];
        let fbm = Fbm { dims: 3, detail: 2.0, roughness: 0.5, lacunarity: 2.0, normalize: true };
        let want = fbm.eval([0.4 * 3.0, 0.25 * 3.0, 0.0, 0.0], &super::super::NoiseFootprint::POINT).mean;
        assert!((at(0.4) - want).abs() < 1e-6);
    }

    #[test]
    fn texture_mapping_inverts_point_mapping() {
        let (loc, rot, scale) = ([0.5, -1.0, 2.0], [0.3, -0.7, 1.1], [2.0, 0.5, 3.0]);
        let (a, t) = mapping_matrix(0, loc, rot, scale);
        let (ai, ti) = mapping_matrix(1, loc, rot, scale);
        let x = Reg::constant([0.2, 0.9, -0.4]);
        let back = x.affine(a, t).affine(ai, ti);
        for k in 0..3 {
            assert!((back.m[k] - x.m[k]).abs() < 1e-5, "{back:?}");
        }
    }

    #[test]
    fn a_footprint_reaches_the_noise_through_a_mapping() {
        // Scaling the coordinate by 4 before the noise is the same as a noise scale of 4:
        // footprints included.
        let n = nodes(serde_json::json!([
            {"id": "tc", "type": "texture_coordinate"},
            {"id": "map", "type": "mapping", "inputs": {"vector": {"node": "tc", "output": "uv"}, "scale": 4}},
            {"id": "a", "type": "noise", "inputs": {"vector": {"node": "map"}, "scale": 1}},
            {"id": "b", "type": "noise", "inputs": {"vector": {"node": "tc", "output": "uv"}, "scale": 4}}
        ]));
        let p = compile(&n, &[(link("a", None), Float), (link("b", None), Float)], &TextureIndex::none())
            .unwrap();
        let mut ctx = PatternCtx::point(Vec2::new(0.3, 0.6), Vec3A::ZERO, Vec3A::Z);
        ctx.uv_cov = [0.002, 0.0, 0.001];
        let out = run(&p, &ctx);
        assert!(
            (out[0].m[0] - out[1].m[0]).abs() < 1e-5 && (out[0].c[0] - out[1].c[0]).abs() < 1e-6,
            "{out:?}"
        );
        assert!(out[0].c[0] > 0.0);
    }
}
