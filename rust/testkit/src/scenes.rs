//! Builders of small scenes with known answers, as [`SceneDesc`]s.

use covray_scene::*;

/// A UV sphere of `n_theta` × `n_phi` segments, normals outward (or inward when `inward`).
pub fn uv_sphere(
    name: &str,
    center: [f32; 3],
    radius: f32,
    n_theta: u32,
    n_phi: u32,
    inward: bool,
) -> MeshDesc {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for i in 0..=n_theta {
        let theta = std::f32::consts::PI * i as f32 / n_theta as f32;
        for j in 0..n_phi {
            let phi = std::f32::consts::TAU * j as f32 / n_phi as f32;
            let n = [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()];
            for k in 0..3 {
                positions.push(center[k] + radius * n[k]);
                normals.push(if inward { -n[k] } else { n[k] });
            }
        }
    }
    let idx = |i: u32, j: u32| i * n_phi + (j % n_phi);
    let mut indices = Vec::new();
    for i in 0..n_theta {
        for j in 0..n_phi {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            // Counter-clockwise seen from outside: (a, b, c) has an outward normal.
            for t in [[a, b, c], [a, c, d]] {
                if inward {
                    indices.extend([t[0], t[2], t[1]]);
                } else {
                    indices.extend(t);
                }
            }
        }
    }
    MeshDesc { name: name.into(), positions, indices, normals: Some(normals), ..MeshDesc::default() }
}

/// A quad with corners `p0..p3` (counter-clockwise seen from the front) and uvs on [0,1]².
pub fn quad(name: &str, p: [[f32; 3]; 4]) -> MeshDesc {
    MeshDesc {
        name: name.into(),
        positions: p.iter().flatten().copied().collect(),
        indices: vec![0, 1, 2, 0, 2, 3],
        uvs: Some(vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0]),
        ..MeshDesc::default()
    }
}

/// A diffuse material.
pub fn diffuse(name: &str, albedo: f32) -> MaterialDesc {
    MaterialDesc::diffuse(name, albedo)
}

/// An instance with one material and a transform.
pub fn instance(mesh: &str, material: &str, world_from_object: [f32; 16]) -> InstanceDesc {
    InstanceDesc { name: None, mesh: mesh.into(), materials: vec![material.into()], world_from_object }
}

/// A uniform scale `s` followed by a translation `t` (row-major, column vectors).
pub fn scale_translate(s: f32, t: [f32; 3]) -> [f32; 16] {
    [s, 0.0, 0.0, t[0], 0.0, s, 0.0, t[1], 0.0, 0.0, s, t[2], 0.0, 0.0, 0.0, 1.0]
}

/// A pinhole camera at `origin` looking at `target`, Z up, with a square `res` film.
pub fn camera_scene(origin: [f32; 3], target: [f32; 3], fov_deg: f32, res: u32) -> SceneDesc {
    SceneDesc {
        camera: CameraDesc {
            placement: Placement::LookAt { origin, target, up: [0.0, 0.0, 1.0] },
            fov_deg,
            fov_axis: FovAxis::X,
            ..CameraDesc::default()
        },
        film: FilmDesc { width: res, height: res, ..FilmDesc::default() },
        ..SceneDesc::default()
    }
}
