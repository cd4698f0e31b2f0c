//! The node table: every pattern node type, its sockets with their defaults, and its
//! parameters (docs/pattern_graph.md says what each computes).

use super::{Implicit, NodeSpec, ParamKind, ParamSpec, SocketSpec, SocketType};
/// Most stops a colour ramp takes.
pub const MAX_STOPS: usize = 32;

/// Most samples an RGB Curves table takes (Blender bakes 257 for Cycles).
pub const MAX_CURVE: usize = 1025;

/// Blender's scalar Math operations (ShaderNodeMath), in lower case.
pub const MATH_OPS: &[&str] = &[
    "add",
    "subtract",
    "multiply",
    "divide",
    "multiply_add",
    "power",
    "logarithm",
    "sqrt",
    "inverse_sqrt",
    "absolute",
    "exponent",
    "minimum",
    "maximum",
    "less_than",
    "greater_than",
    "sign",
    "compare",
    "smooth_min",
    "smooth_max",
    "round",
    "floor",
    "ceil",
    "truncate",
    "fraction",
    "modulo",
    "floored_modulo",
    "wrap",
    "snap",
    "pingpong",
    "sine",
    "cosine",
    "tangent",
    "arcsine",
    "arccosine",
    "arctangent",
    "arctan2",
    "sinh",
    "cosh",
    "tanh",
    "radians",
    "degrees",
];

/// Blender's colour blend modes (the Mix node in colour mode), in lower case.
pub const BLEND_MODES: &[&str] = &[
    "mix",
    "darken",
    "multiply",
    "burn",
    "lighten",
    "screen",
    "dodge",
    "add",
    "overlay",
    "soft_light",
    "linear_light",
    "difference",
    "exclusion",
    "subtract",
    "divide",
    "hue",
    "saturation",
    "color",
    "value",
];

/// Blender's Vector Math operations (ShaderNodeVectorMath), in lower case.
pub const VECTOR_MATH_OPS: &[&str] = &[
    "add",
    "subtract",
    "multiply",
    "divide",
    "multiply_add",
    "cross_product",
    "project",
    "reflect",
    "refract",
    "faceforward",
    "dot_product",
    "distance",
    "length",
    "scale",
    "normalize",
    "snap",
    "floor",
    "ceil",
    "modulo",
    "wrap",
    "fraction",
    "absolute",
    "minimum",
    "maximum",
    "sine",
    "cosine",
    "tangent",
];

/// Blender's Gradient Texture types, in lower case.
pub const GRADIENT_TYPES: &[&str] =
    &["linear", "quadratic", "easing", "diagonal", "spherical", "quadratic_sphere", "radial"];

const fn f(name: &'static str, v: f32) -> SocketSpec {
    SocketSpec { name, ty: SocketType::Float, default: [v; 3], implicit: Implicit::Default }
}
const fn c(name: &'static str, v: [f32; 3]) -> SocketSpec {
    SocketSpec { name, ty: SocketType::Color, default: v, implicit: Implicit::Default }
}
const fn v(name: &'static str, v: [f32; 3]) -> SocketSpec {
    SocketSpec { name, ty: SocketType::Vector, default: v, implicit: Implicit::Default }
}
/// A vector input that reads the shading point's `implicit` value when unset.
const fn point(name: &'static str, implicit: Implicit) -> SocketSpec {
    SocketSpec { name, ty: SocketType::Vector, default: [0.0; 3], implicit }
}
const fn choice(name: &'static str, options: &'static [&'static str]) -> ParamSpec {
    ParamSpec { name, kind: ParamKind::Choice(options) }
}
const fn flag(name: &'static str, default: bool) -> ParamSpec {
    ParamSpec { name, kind: ParamKind::Bool(default) }
}

const F: SocketType = SocketType::Float;
const C: SocketType = SocketType::Color;
const V: SocketType = SocketType::Vector;

/// Every node type. An unset `vector` input of a texture node reads the surface's uv
/// (u, v, 0), and a Bump's unset `normal` the shading normal ([`Implicit`]).
pub const NODES: &[NodeSpec] = &[
    NodeSpec {
        kind: "texture_coordinate",
        inputs: &[],
        outputs: &[("uv", V), ("position", V), ("normal", V)],
        params: &[],
    },
    NodeSpec {
        kind: "mapping",
        inputs: &[
            v("vector", [0.0; 3]),
            v("location", [0.0; 3]),
            v("rotation", [0.0; 3]),
            v("scale", [1.0; 3]),
        ],
        outputs: &[("vector", V)],
        params: &[choice("type", &["point", "texture", "vector", "normal"])],
    },
    NodeSpec {
        kind: "noise",
        inputs: &[
            point("vector", Implicit::Uv),
            f("w", 0.0),
            f("scale", 5.0),
            f("detail", 2.0),
            f("roughness", 0.5),
            f("lacunarity", 2.0),
            f("distortion", 0.0),
        ],
        outputs: &[("fac", F), ("color", C)],
        params: &[choice("dimensions", &["3d", "1d", "2d", "4d"]), flag("normalize", true)],
    },
    NodeSpec {
        kind: "math",
        inputs: &[f("a", 0.5), f("b", 0.5), f("c", 0.5)],
        outputs: &[("value", F)],
        params: &[choice("operation", MATH_OPS), flag("clamp", false)],
    },
    NodeSpec {
        kind: "mix",
        inputs: &[f("factor", 0.5), c("a", [0.5; 3]), c("b", [0.5; 3])],
        outputs: &[("result", C)],
        params: &[choice("blend", BLEND_MODES), flag("clamp_factor", true), flag("clamp_result", false)],
    },
    NodeSpec {
        kind: "color_ramp",
        inputs: &[f("fac", 0.5)],
        outputs: &[("color", C), ("alpha", F)],
        params: &[
            choice("interpolation", &["linear", "constant", "ease"]),
            ParamSpec { name: "stops", kind: ParamKind::Stops },
        ],
    },
    NodeSpec {
        kind: "map_range",
        inputs: &[
            f("value", 1.0),
            f("from_min", 0.0),
            f("from_max", 1.0),
            f("to_min", 0.0),
            f("to_max", 1.0),
            f("steps", 4.0),
        ],
        outputs: &[("result", F)],
        params: &[
            choice("interpolation", &["linear", "stepped", "smoothstep", "smootherstep"]),
            flag("clamp", true),
        ],
    },
    NodeSpec {
        kind: "clamp",
        inputs: &[f("value", 1.0), f("min", 0.0), f("max", 1.0)],
        outputs: &[("result", F)],
        params: &[choice("mode", &["min_max", "range"])],
    },
    NodeSpec {
        kind: "invert",
        inputs: &[f("fac", 1.0), c("color", [0.0; 3])],
        outputs: &[("color", C)],
        params: &[],
    },
    NodeSpec {
        kind: "separate_xyz",
        inputs: &[v("vector", [0.0; 3])],
        outputs: &[("x", F), ("y", F), ("z", F)],
        params: &[],
    },
    NodeSpec {
        kind: "combine_xyz",
        inputs: &[f("x", 0.0), f("y", 0.0), f("z", 0.0)],
        outputs: &[("vector", V)],
        params: &[],
    },
    NodeSpec {
        kind: "separate_rgb",
        inputs: &[c("color", [0.8; 3])],
        outputs: &[("r", F), ("g", F), ("b", F)],
        params: &[],
    },
    NodeSpec {
        kind: "combine_rgb",
        inputs: &[f("r", 0.0), f("g", 0.0), f("b", 0.0)],
        outputs: &[("color", C)],
        params: &[],
    },
    NodeSpec {
        kind: "texture",
        inputs: &[point("vector", Implicit::Uv)],
        outputs: &[("color", C), ("alpha", F)],
        params: &[ParamSpec { name: "texture", kind: ParamKind::Texture }],
    },
    NodeSpec {
        kind: "normal_map",
        inputs: &[f("strength", 1.0), point("vector", Implicit::Uv)],
        outputs: &[("normal", V)],
        params: &[
            ParamSpec { name: "texture", kind: ParamKind::Texture },
            flag("flip_y", false),
            choice("filtering", &["lean", "toksvig"]),
        ],
    },
    NodeSpec {
        kind: "bump",
        inputs: &[
            f("strength", 1.0),
            f("distance", 1.0),
            f("height", 1.0),
            point("normal", Implicit::Normal),
        ],
        outputs: &[("normal", V)],
        params: &[flag("invert", false)],
    },
    NodeSpec {
        kind: "gamma",
        inputs: &[c("color", [1.0; 3]), f("gamma", 1.0)],
        outputs: &[("color", C)],
        params: &[],
    },
    NodeSpec {
        kind: "bright_contrast",
        inputs: &[c("color", [1.0; 3]), f("bright", 0.0), f("contrast", 0.0)],
        outputs: &[("color", C)],
        params: &[],
    },
    NodeSpec {
        kind: "hue_saturation",
        inputs: &[f("hue", 0.5), f("saturation", 1.0), f("value", 1.0), f("fac", 1.0), c("color", [0.8; 3])],
        outputs: &[("color", C)],
        params: &[],
    },
    NodeSpec {
        kind: "separate_hsv",
        inputs: &[c("color", [0.8; 3])],
        outputs: &[("h", F), ("s", F), ("v", F)],
        params: &[],
    },
    NodeSpec {
        kind: "separate_hsl",
        inputs: &[c("color", [0.8; 3])],
        outputs: &[("h", F), ("s", F), ("l", F)],
        params: &[],
    },
    NodeSpec {
        kind: "combine_hsv",
        inputs: &[f("h", 0.0), f("s", 0.0), f("v", 0.0)],
        outputs: &[("color", C)],
        params: &[],
    },
    NodeSpec {
        kind: "combine_hsl",
        inputs: &[f("h", 0.0), f("s", 0.0), f("l", 0.0)],
        outputs: &[("color", C)],
        params: &[],
    },
    NodeSpec {
        kind: "vector_math",
        inputs: &[v("a", [0.0; 3]), v("b", [0.0; 3]), v("c", [0.0; 3]), f("scale", 1.0)],
        outputs: &[("vector", V), ("value", F)],
        params: &[choice("operation", VECTOR_MATH_OPS)],
    },
    NodeSpec {
        kind: "gradient",
        inputs: &[point("vector", Implicit::Uv)],
        outputs: &[("fac", F), ("color", C)],
        params: &[choice("gradient_type", GRADIENT_TYPES)],
    },
    NodeSpec {
        kind: "wave",
        inputs: &[
            point("vector", Implicit::Uv),
            f("scale", 5.0),
            f("distortion", 0.0),
            f("detail", 2.0),
            f("detail_scale", 1.0),
            f("detail_roughness", 0.5),
            f("phase", 0.0),
        ],
        outputs: &[("fac", F), ("color", C)],
        params: &[
            choice("wave_type", &["bands", "rings"]),
            choice("bands_direction", &["x", "y", "z", "diagonal"]),
            choice("rings_direction", &["x", "y", "z", "spherical"]),
            choice("profile", &["sine", "saw", "triangle"]),
        ],
    },
    NodeSpec {
        kind: "rgb_curves",
        inputs: &[f("fac", 1.0), c("color", [1.0; 3])],
        outputs: &[("color", C)],
        params: &[
            ParamSpec { name: "curves", kind: ParamKind::Curve },
            ParamSpec { name: "range", kind: ParamKind::Range },
            flag("extrapolate", false),
        ],
    },
    NodeSpec {
        kind: "voronoi",
        inputs: &[
            point("vector", Implicit::Uv),
            f("w", 0.0),
            f("scale", 5.0),
            f("detail", 0.0),
            f("roughness", 0.5),
            f("lacunarity", 2.0),
            f("smoothness", 1.0),
            f("exponent", 0.5),
            f("randomness", 1.0),
        ],
        outputs: &[("distance", F), ("color", C), ("position", V), ("w", F), ("radius", F)],
        params: &[
            choice("dimensions", &["3d", "1d", "2d", "4d"]),
            choice("feature", &["f1", "f2", "smooth_f1", "distance_to_edge", "n_sphere_radius"]),
            choice("distance", &["euclidean", "manhattan", "chebychev", "minkowski"]),
            flag("normalize", false),
            // Blender 5 hashes 2D-4D cells by integer coordinates (PCG), Blender 4 by floats.
            choice("hash", &["pcg", "float"]),
        ],
    },
    NodeSpec {
        kind: "attribute",
        inputs: &[],
        outputs: &[("color", C), ("vector", V), ("fac", F)],
        params: &[ParamSpec { name: "name", kind: ParamKind::Name }],
    },
    NodeSpec {
        kind: "brick",
        inputs: &[
            point("vector", Implicit::Uv),
            c("color1", [0.8; 3]),
            c("color2", [0.2; 3]),
            c("mortar", [0.0; 3]),
            f("scale", 5.0),
            f("mortar_size", 0.02),
            f("mortar_smooth", 0.1),
            f("bias", 0.0),
            f("brick_width", 0.5),
            f("row_height", 0.25),
            f("offset", 0.5),
            f("offset_frequency", 2.0),
            f("squash", 1.0),
            f("squash_frequency", 2.0),
        ],
        outputs: &[("color", C), ("fac", F)],
        params: &[],
    },
];
