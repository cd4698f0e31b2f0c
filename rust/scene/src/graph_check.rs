//! Validation of a material's pattern graph: node types, ids, parameters, inputs, links and
//! cycles, each finding at its JSON pointer (`/materials/2/nodes/4/inputs/scale`).

use crate::graph::{LinkDesc, MAX_CURVE, MAX_STOPS, NodeDesc, ParamKind, SocketValue, node_spec};
use crate::validate::Report;
use std::collections::HashMap;

/// Checks `nodes` (at pointer `at`, e.g. `/materials/2/nodes`) of material `material`; returns
/// the index of each node id for checking the links of the material's inputs.
pub(crate) fn check_nodes<'a>(
    material: &str,
    nodes: &'a [NodeDesc],
    at: &str,
    r: &mut Report,
) -> HashMap<&'a str, usize> {
    let mut ids: HashMap<&str, usize> = HashMap::new();
    for (i, n) in nodes.iter().enumerate() {
        if n.id.is_empty() {
            r.error(format!("{at}/{i}/id"), format!("material `{material}`: a node needs a non-empty id"));
        } else if ids.insert(n.id.as_str(), i).is_some() {
            r.error(
                format!("{at}/{i}/id"),
                format!("material `{material}`: node id `{}` is used twice", n.id),
            );
        }
    }
    for (i, n) in nodes.iter().enumerate() {
        let nat = format!("{at}/{i}");
        let Some(spec) = node_spec(&n.kind) else {
            r.error(
                format!("{nat}/type"),
                format!("material `{material}`: node `{}` has unknown type `{}`", n.id, n.kind),
            );
            continue;
        };
        for p in spec.params.iter().filter(|p| matches!(p.kind, ParamKind::Texture)) {
            if !n.params.contains_key(p.name) {
                r.error(
                    format!("{nat}/params"),
                    format!("material `{material}`: node `{}` ({}) needs a `{}`", n.id, n.kind, p.name),
                );
            }
        }
        for (name, value) in &n.params {
            let pat = format!("{nat}/params/{name}");
            let Some(p) = spec.params.iter().find(|p| p.name == *name) else {
                let known: Vec<_> = spec.params.iter().map(|p| p.name).collect();
                r.error(
                    pat,
                    format!("node `{}` ({}): unknown parameter `{name}` (known: {known:?})", n.id, n.kind),
                );
                continue;
            };
            check_param(&n.id, p.kind, value, &pat, r);
        }
        for (name, value) in &n.inputs {
            let iat = format!("{nat}/inputs/{name}");
            let Some((_, socket)) = spec.input(name) else {
                let known: Vec<_> = spec.inputs.iter().map(|s| s.name).collect();
                r.error(
                    iat,
                    format!("node `{}` ({}): unknown input `{name}` (known: {known:?})", n.id, n.kind),
                );
                continue;
            };
            match value {
                SocketValue::Number(x) if !x.is_finite() => {
                    r.error(iat, format!("node `{}`: input `{name}` must be finite", n.id))
                }
                SocketValue::Components(xs) => {
                    if xs.len() != socket.ty.width() && xs.len() != 1 {
                        r.error(
                            iat,
                            format!(
                                "node `{}`: input `{name}` is a {} and takes {} number(s), got {}",
                                n.id,
                                socket.ty.name(),
                                socket.ty.width(),
                                xs.len()
                            ),
                        );
                    } else if !xs.iter().all(|x| x.is_finite()) {
                        r.error(iat, format!("node `{}`: input `{name}` must be finite", n.id));
                    }
                }
                SocketValue::Link(link) => check_link(material, link, nodes, &ids, &iat, r),
                SocketValue::Number(_) => {}
            }
        }
    }
    check_cycles(material, nodes, &ids, at, r);
    ids
}

/// Checks that `link` names an existing node and one of its outputs.
pub(crate) fn check_link(
    material: &str,
    link: &LinkDesc,
    nodes: &[NodeDesc],
    ids: &HashMap<&str, usize>,
    at: &str,
    r: &mut Report,
) {
    let Some(&j) = ids.get(link.node.as_str()) else {
        r.error(at.into(), format!("material `{material}`: link to unknown node `{}`", link.node));
        return;
    };
    let Some(spec) = node_spec(&nodes[j].kind) else {
        return; // reported at the node
    };
    if spec.output(link.output.as_deref()).is_none() {
        let known: Vec<_> = spec.outputs.iter().map(|o| o.0).collect();
        r.error(
            format!("{at}/output"),
            format!(
                "material `{material}`: node `{}` ({}) has no output `{}` (outputs: {known:?})",
                link.node,
                spec.kind,
                link.output.as_deref().unwrap_or("")
            ),
        );
    }
}

fn check_param(id: &str, kind: ParamKind, value: &serde_json::Value, at: &str, r: &mut Report) {
    match kind {
        ParamKind::Choice(options) => {
            if !value.as_str().is_some_and(|s| options.contains(&s)) {
                r.error(at.into(), format!("node `{id}`: {value} is not one of {options:?}"));
            }
        }
        ParamKind::Bool(_) => {
            if !value.is_boolean() {
                r.error(at.into(), format!("node `{id}`: {value} is not true or false"));
            }
        }
        ParamKind::Texture => {
            if value.as_str().is_none_or(str::is_empty) {
                r.error(at.into(), format!("node `{id}`: {value} is not a texture name"));
            }
        }
        ParamKind::Curve => {
            let ok = value.as_array().is_some_and(|t| {
                (2..=MAX_CURVE).contains(&t.len())
                    && t.iter().all(|s| s.as_array().is_some_and(|a| a.len() == 3 && a.iter().all(finite)))
            });
            if !ok {
                r.error(
                    at.into(),
                    format!(
                        "node `{id}`: a curve must be 2 to {MAX_CURVE} arrays [r, g, b] of finite numbers"
                    ),
                );
            }
        }
        ParamKind::Name => {
            if !value.is_string() {
                r.error(at.into(), format!("node `{id}`: {value} is not an attribute name"));
            }
        }
        ParamKind::Range => {
            let ok = value
                .as_array()
                .is_some_and(|a| a.len() == 2 && a.iter().all(finite) && a[0].as_f64() < a[1].as_f64());
            if !ok {
                r.error(at.into(), format!("node `{id}`: a range must be [min, max] finite with min < max"));
            }
        }
        ParamKind::Stops => {
            let ok = value.as_array().is_some_and(|stops| {
                (1..=MAX_STOPS).contains(&stops.len())
                    && stops.iter().all(|s| {
                        s.as_array().is_some_and(|a| {
                            (a.len() == 4 || a.len() == 5)
                                && a.iter()
                                    .all(|x| x.as_f64().is_some_and(|x| x.is_finite() && x.abs() <= 1e18))
                                && a[0].as_f64().is_some_and(|p| (0.0..=1.0).contains(&p))
                        })
                    })
            });
            if !ok {
                r.error(
                    at.into(),
                    format!(
                        "node `{id}`: stops must be 1 to {MAX_STOPS} arrays [position, r, g, b(, a)] of \
                         finite numbers with the position in [0, 1]"
                    ),
                );
            }
        }
    }
}

/// A finite JSON number no larger than 10¹⁸ in magnitude (what a node parameter may hold).
fn finite(x: &serde_json::Value) -> bool {
    x.as_f64().is_some_and(|x| x.is_finite() && x.abs() <= 1e18)
}

/// Reports each cycle once, at the first node (in list order) found on it.
fn check_cycles(material: &str, nodes: &[NodeDesc], ids: &HashMap<&str, usize>, at: &str, r: &mut Report) {
    // 0 = unvisited, 1 = on the current path, 2 = done.
    let mut state = vec![0u8; nodes.len()];
    for start in 0..nodes.len() {
        if state[start] != 0 {
            continue;
        }
        // Iterative depth-first search; the stack holds (node, next input to follow).
        let mut stack: Vec<(usize, usize)> = vec![(start, 0)];
        state[start] = 1;
        while let Some(&mut (node, ref mut next)) = stack.last_mut() {
            let links: Vec<usize> = nodes[node]
                .inputs
                .values()
                .filter_map(|v| match v {
                    SocketValue::Link(l) => ids.get(l.node.as_str()).copied(),
                    _ => None,
                })
                .collect();
            if *next < links.len() {
                let to = links[*next];
                *next += 1;
                match state[to] {
                    0 => {
                        state[to] = 1;
                        stack.push((to, 0));
                    }
                    1 => {
                        let from = stack.iter().position(|(n, _)| *n == to).unwrap_or(0);
                        let path: Vec<&str> = stack[from..]
                            .iter()
                            .map(|(n, _)| nodes[*n].id.as_str())
                            .chain([nodes[to].id.as_str()])
                            .collect();
                        r.error(
                            format!("{at}/{to}"),
                            format!("material `{material}`: the nodes form a cycle: {}", path.join(" <- ")),
                        );
                    }
                    _ => {}
                }
            } else {
                state[node] = 2;
                stack.pop();
            }
        }
    }
}

/// Validates a stand-alone list of pattern nodes and a link into them (what a tool that
/// evaluates a graph outside a scene checks); pointers are relative to the list (`/3/inputs/a`)
/// and the link's is `/output`.
pub fn validate_nodes(nodes: &[NodeDesc], output: &LinkDesc) -> Report {
    let mut r = Report::default();
    let ids = check_nodes("pattern", nodes, "", &mut r);
    check_link("pattern", output, nodes, &ids, "/output", &mut r);
    r
}

#[cfg(test)]
mod tests {
    use crate::*;

    fn material(nodes: serde_json::Value, reflectance: serde_json::Value) -> SceneDesc {
        let text = serde_json::json!({
            "camera": {"placement": {"look_at": {"origin": [0, -3, 1], "target": [0, 0, 0], "up": [0, 0, 1]}}},
            "materials": [{"name": "m", "bsdf": {"type": "diffuse", "reflectance": reflectance}, "nodes": nodes}],
        });
        from_json_str(&text.to_string()).expect("parses")
    }

    fn errors(d: &SceneDesc) -> Vec<(String, String)> {
        validate(d).errors().map(|e| (e.at.clone(), e.message.clone())).collect()
    }

    #[test]
    fn a_valid_graph_has_no_findings() {
        let d = material(
            serde_json::json!([
                {"id": "tc", "type": "texture_coordinate"},
                {"id": "n", "type": "noise", "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 4},
                 "params": {"dimensions": "3d", "normalize": true}},
                {"id": "r", "type": "color_ramp", "inputs": {"fac": {"node": "n"}},
                 "params": {"interpolation": "ease", "stops": [[0.2, 0, 0, 0, 1], [0.8, 1, 0.5, 0.2]]}}
            ]),
            serde_json::json!({"node": "r", "output": "color"}),
        );
        assert_eq!(errors(&d), vec![]);
    }

    #[test]
    fn each_kind_of_damage_is_an_error_at_its_pointer() {
        let cases: Vec<(serde_json::Value, serde_json::Value, &str, &str)> = vec![
            (
                serde_json::json!([{"id": "a", "type": "wobble"}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/type",
                "unknown type `wobble`",
            ),
            (
                serde_json::json!([{"id": "a", "type": "math", "inputs": {"q": 1}}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/inputs/q",
                "unknown input `q`",
            ),
            (
                serde_json::json!([{"id": "a", "type": "math", "params": {"operation": "cube"}}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/params/operation",
                "is not one of",
            ),
            (
                serde_json::json!([{"id": "a", "type": "math", "inputs": {"a": {"node": "nobody"}}}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/inputs/a",
                "unknown node `nobody`",
            ),
            (
                serde_json::json!([{"id": "a", "type": "noise"}]),
                serde_json::json!({"node": "a", "output": "height"}),
                "/materials/0/bsdf/reflectance/output",
                "has no output `height`",
            ),
            (
                serde_json::json!([
                    {"id": "a", "type": "math", "inputs": {"a": {"node": "b"}}},
                    {"id": "b", "type": "math", "inputs": {"a": {"node": "a"}}}
                ]),
                serde_json::json!({"node": "a"}),
                "/materials/0/nodes/0",
                "cycle: a <- b <- a",
            ),
            (
                serde_json::json!([{"id": "a", "type": "mix", "inputs": {"a": [1, 2]}}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/inputs/a",
                "takes 3 number(s), got 2",
            ),
            (
                serde_json::json!([{"id": "a", "type": "color_ramp", "params": {"stops": [[1.5, 0, 0, 0]]}}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/params/stops",
                "position in [0, 1]",
            ),
            (
                serde_json::json!([{"id": "a", "type": "rgb_curves", "params": {"curves": [[0, 0, 0]]}}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/params/curves",
                "2 to 1025 arrays [r, g, b]",
            ),
            (
                serde_json::json!([{"id": "a", "type": "rgb_curves", "params": {"range": [1, 0]}}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/params/range",
                "min < max",
            ),
            (
                serde_json::json!([{"id": "a", "type": "vector_math", "params": {"operation": "cross"}}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/0/params/operation",
                "is not one of",
            ),
            (
                serde_json::json!([{"id": "a", "type": "texture"}]),
                serde_json::json!({"node": "a"}),
                "/materials/0/nodes/0/params",
                "needs a `texture`",
            ),
            (
                serde_json::json!([{"id": "a", "type": "texture", "params": {"texture": "nope"}}]),
                serde_json::json!({"node": "a"}),
                "/materials/0/nodes/0/params/texture",
                "which the scene does not have",
            ),
            (
                serde_json::json!([{"id": "a", "type": "math"}, {"id": "a", "type": "math"}]),
                serde_json::json!(0.5),
                "/materials/0/nodes/1/id",
                "used twice",
            ),
        ];
        for (nodes, input, at, words) in cases {
            let errs = errors(&material(nodes.clone(), input));
            assert!(
                errs.iter().any(|(p, m)| p == at && m.contains(words)),
                "{nodes}: wanted {words:?} at {at}, got {errs:?}"
            );
        }
    }

    #[test]
    fn a_material_normal_links_to_a_vector_and_excludes_a_normal_map() {
        let nodes = serde_json::json!([
            {"id": "n", "type": "noise"},
            {"id": "b", "type": "bump", "inputs": {"height": {"node": "n"}}}
        ]);
        let mut d = material(nodes, serde_json::json!(0.5));
        d.materials[0].normal = Some(graph::LinkDesc { node: "b".into(), output: None });
        assert_eq!(errors(&d), vec![]);
        d.materials[0].normal = Some(graph::LinkDesc { node: "n".into(), output: Some("fac".into()) });
        let errs = errors(&d);
        assert!(
            errs.iter().any(|(p, m)| p == "/materials/0/normal" && m.contains("vector output")),
            "{errs:?}"
        );
        d.materials[0].normal = Some(graph::LinkDesc { node: "b".into(), output: None });
        d.materials[0].normal_map =
            Some(serde_json::from_value(serde_json::json!({"texture": "missing"})).unwrap());
        let errs = errors(&d);
        assert!(
            errs.iter().any(|(p, m)| p == "/materials/0/normal" && m.contains("cannot both")),
            "{errs:?}"
        );
    }

    #[test]
    fn stand_alone_nodes_validate_with_relative_pointers() {
        let nodes: Vec<graph::NodeDesc> = serde_json::from_value(
            serde_json::json!([{"id": "a", "type": "math", "inputs": {"b": {"node": "z"}}}]),
        )
        .unwrap();
        let r = validate_nodes(&nodes, &graph::LinkDesc { node: "a".into(), output: None });
        let errs: Vec<_> = r.errors().map(|d| d.at.clone()).collect();
        assert_eq!(errs, vec!["/0/inputs/b".to_string()]);
    }
}
