//! Pattern graphs: the nodes a material's inputs can be linked to, as plain data.
//!
//! A material may carry `nodes`, a list of pattern nodes, each with an `id`, a `type` from
//! [`NODES`], constant or linked `inputs` and `params`. A material input (a colour, a float)
//! takes `{"node": id, "output": name}` instead of a constant; `output` defaults to the node's
//! first output. Sockets have one of three types ([`SocketType`]) and any output may feed any
//! input with the conversions Blender applies: a float becomes a grey colour or the vector
//! (f, f, f); a colour or vector becomes a float by the Rec.709 luminance (colour) or the
//! mean of its components (vector); colour and vector convert component-wise.
//!
//! ```json
//! "nodes": [
//!   {"id": "uv", "type": "texture_coordinate"},
//!   {"id": "n", "type": "noise", "inputs": {"vector": {"node": "uv", "output": "uv"}, "scale": 40}},
//!   {"id": "r", "type": "color_ramp", "inputs": {"fac": {"node": "n"}},
//!    "params": {"stops": [[0.4, 0.1, 0.1, 0.1, 1], [0.6, 0.8, 0.7, 0.5, 1]]}}
//! ],
//! "bsdf": {"type": "diffuse", "reflectance": {"node": "r", "output": "color"}}
//! ```
//!
//! The node set and each node's sockets, defaults and parameters are the table [`NODES`];
//! docs/pattern_graph.md describes what each node computes and how it is prefiltered.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

mod nodes;
pub use nodes::{BLEND_MODES, GRADIENT_TYPES, MATH_OPS, MAX_CURVE, MAX_STOPS, NODES, VECTOR_MATH_OPS};

/// A pattern node of a material's graph.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NodeDesc {
    /// Unique within the material; links name it.
    pub id: String,
    /// One of [`NODES`]' kinds.
    #[serde(rename = "type")]
    pub kind: String,
    /// Input sockets by name; absent ones take the table's default.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub inputs: BTreeMap<String, SocketValue>,
    /// Parameters by name (choices, switches, colour-ramp stops); absent ones take defaults.
    #[serde(default, skip_serializing_if = "serde_json::Map::is_empty")]
    pub params: serde_json::Map<String, serde_json::Value>,
}

/// What feeds an input socket.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum SocketValue {
    /// A number (broadcast to every component of a colour or vector socket).
    Number(f32),
    /// One number per component.
    Components(Vec<f32>),
    /// Another node's output.
    Link(LinkDesc),
}

/// A link to a node's output.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinkDesc {
    /// The node's id.
    pub node: String,
    /// The output's name (default: the node's first output).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<String>,
}

/// The type of a socket.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SocketType {
    /// One number.
    Float,
    /// Linear Rec.709 RGB.
    Color,
    /// A point, direction or coordinate.
    Vector,
}

impl SocketType {
    /// Components: 1 or 3.
    pub fn width(self) -> usize {
        match self {
            SocketType::Float => 1,
            _ => 3,
        }
    }

    /// The name used in messages.
    pub fn name(self) -> &'static str {
        match self {
            SocketType::Float => "float",
            SocketType::Color => "colour",
            SocketType::Vector => "vector",
        }
    }
}

/// An input socket: name, type and default.
#[derive(Clone, Copy, Debug)]
pub struct SocketSpec {
    /// Name in `inputs`.
    pub name: &'static str,
    /// Type.
    pub ty: SocketType,
    /// Value when unset (floats use the first component).
    pub default: [f32; 3],
    /// What an unset input reads instead of `default`.
    pub implicit: Implicit,
}

/// What an input reads when it is not set: its default, or a value of the shading point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Implicit {
    /// The socket's default.
    Default,
    /// The surface's texture coordinates (u, v, 0), as a texture node's unset vector.
    Uv,
    /// The shading normal, as a Bump node's unset normal.
    Normal,
}

/// The kind of a parameter.
#[derive(Clone, Copy, Debug)]
pub enum ParamKind {
    /// One of these strings; the first is the default.
    Choice(&'static [&'static str]),
    /// A switch with its default.
    Bool(bool),
    /// Colour-ramp stops: `[[position, r, g, b, a], ...]`, 1 to [`MAX_STOPS`], positions in
    /// [0, 1] (sorted by the compiler; default black at 0, white at 1).
    Stops,
    /// The name of one of the scene's `textures` (required).
    Texture,
    /// A curve table: `[[r, g, b], ...]`, 2 to [`MAX_CURVE`] samples evenly spaced over the
    /// node's `range` (default: the identity).
    Curve,
    /// An input range `[min, max]`, min < max (default [0, 1]).
    Range,
    /// A mesh attribute's name (default "", the mesh's default colour).
    Name,
}

/// A parameter: name and kind.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// Name in `params`.
    pub name: &'static str,
    /// Kind and default.
    pub kind: ParamKind,
}

/// A node type.
#[derive(Clone, Copy, Debug)]
pub struct NodeSpec {
    /// The `type` string.
    pub kind: &'static str,
    /// Input sockets.
    pub inputs: &'static [SocketSpec],
    /// Output sockets (the first is the default of a link).
    pub outputs: &'static [(&'static str, SocketType)],
    /// Parameters.
    pub params: &'static [ParamSpec],
}

/// The node type `kind`, if there is one.
pub fn node_spec(kind: &str) -> Option<&'static NodeSpec> {
    NODES.iter().find(|n| n.kind == kind)
}

impl NodeSpec {
    /// The input socket `name`.
    pub fn input(&self, name: &str) -> Option<(usize, &'static SocketSpec)> {
        self.inputs.iter().enumerate().find(|(_, s)| s.name == name)
    }

    /// The output `name` (None: the first).
    pub fn output(&self, name: Option<&str>) -> Option<(usize, SocketType)> {
        match name {
            None => self.outputs.first().map(|o| (0, o.1)),
            Some(n) => self.outputs.iter().position(|o| o.0 == n).map(|i| (i, self.outputs[i].1)),
        }
    }
}

impl NodeDesc {
    /// The parameter `name` as a choice (its default when unset or not a string).
    pub fn choice(&self, spec: &NodeSpec, name: &str) -> &str {
        let options = spec.params.iter().find_map(|p| match p.kind {
            ParamKind::Choice(o) if p.name == name => Some(o),
            _ => None,
        });
        let set = self.params.get(name).and_then(|v| v.as_str());
        match (options, set) {
            (Some(o), Some(s)) if o.contains(&s) => s,
            (Some(o), _) => o[0],
            (None, _) => "",
        }
    }

    /// The position of the parameter `name`'s choice among the spec's options (0, the
    /// default, when unset or not one of them).
    pub fn choice_index(&self, spec: &NodeSpec, name: &str) -> usize {
        let chosen = self.choice(spec, name);
        spec.params
            .iter()
            .find_map(|p| match p.kind {
                ParamKind::Choice(o) if p.name == name => o.iter().position(|k| *k == chosen),
                _ => None,
            })
            .unwrap_or(0)
    }

    /// The parameter `name` as a switch (its default when unset).
    pub fn flag(&self, spec: &NodeSpec, name: &str) -> bool {
        let default = spec.params.iter().find_map(|p| match p.kind {
            ParamKind::Bool(d) if p.name == name => Some(d),
            _ => None,
        });
        self.params.get(name).and_then(|v| v.as_bool()).or(default).unwrap_or(false)
    }

    /// The parameter `name` as a string (a texture name; empty when unset).
    pub fn text(&self, name: &str) -> &str {
        self.params.get(name).and_then(|v| v.as_str()).unwrap_or("")
    }

    /// A curve table's samples (the identity, two samples, when unset or malformed;
    /// validation reports malformed tables).
    pub fn curve(&self, name: &str) -> Vec<[f32; 3]> {
        let parsed: Option<Vec<[f32; 3]>> = self.params.get(name).and_then(|v| {
            v.as_array()?
                .iter()
                .map(|s| {
                    let a = s.as_array()?;
                    if a.len() != 3 {
                        return None;
                    }
                    let mut out = [0.0f32; 3];
                    for (k, x) in a.iter().enumerate() {
                        out[k] = x.as_f64()? as f32;
                    }
                    Some(out)
                })
                .collect()
        });
        match parsed {
            Some(t) if t.len() >= 2 => t,
            _ => vec![[0.0; 3], [1.0; 3]],
        }
    }

    /// A `[min, max]` parameter ([0, 1] when unset or malformed).
    pub fn range(&self, name: &str) -> [f32; 2] {
        let r = self.params.get(name).and_then(|v| {
            let a = v.as_array()?;
            Some([a.first()?.as_f64()? as f32, a.get(1)?.as_f64()? as f32])
        });
        match r {
            Some([lo, hi]) if lo.is_finite() && hi.is_finite() && lo < hi => [lo, hi],
            _ => [0.0, 1.0],
        }
    }

    /// Colour-ramp stops `[position, r, g, b, a]`, sorted by position (the default ramp, black
    /// to white, when unset or malformed; validation reports malformed stops).
    pub fn stops(&self) -> Vec<[f32; 5]> {
        let parsed: Option<Vec<[f32; 5]>> = self.params.get("stops").and_then(|v| {
            v.as_array()?
                .iter()
                .map(|s| {
                    let a = s.as_array()?;
                    let mut out = [0.0, 0.0, 0.0, 0.0, 1.0];
                    if a.len() != 4 && a.len() != 5 {
                        return None;
                    }
                    for (k, x) in a.iter().enumerate() {
                        out[k] = x.as_f64()? as f32;
                    }
                    Some(out)
                })
                .collect()
        });
        let mut stops = match parsed {
            Some(s) if !s.is_empty() => s,
            _ => vec![[0.0, 0.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0, 1.0]],
        };
        stops.sort_by(|a, b| a[0].total_cmp(&b[0]));
        stops
    }
}
