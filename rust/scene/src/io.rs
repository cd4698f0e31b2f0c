//! JSON load and save of [`SceneDesc`], with parse errors that name the JSON path.

use crate::SceneDesc;
use std::path::{Path, PathBuf};

/// Why a scene file could not be read.
#[derive(Debug)]
pub enum LoadError {
    /// The file could not be opened or read.
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The JSON is malformed or does not match the schema.
    Parse {
        /// The JSON path of the offending value (e.g. `materials[2].bsdf.roughness`).
        at: String,
        /// What was wrong.
        message: String,
    },
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Io { path, source } => write!(f, "cannot read {}: {source}", path.display()),
            LoadError::Parse { at, message } if at.is_empty() || at == "." => {
                write!(f, "invalid scene: {message}")
            }
            LoadError::Parse { at, message } => write!(f, "invalid scene at `{at}`: {message}"),
        }
    }
}

impl std::error::Error for LoadError {}

/// Parses a scene from JSON text.
pub fn from_json_str(text: &str) -> Result<SceneDesc, LoadError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de)
        .map_err(|e| LoadError::Parse { at: e.path().to_string(), message: e.into_inner().to_string() })
}

/// Reads a scene file. Relative image paths are made relative to the file's folder.
pub fn load_json(path: &Path) -> Result<SceneDesc, LoadError> {
    let text =
        std::fs::read_to_string(path).map_err(|source| LoadError::Io { path: path.to_path_buf(), source })?;
    let mut desc = from_json_str(&text)?;
    if let Some(dir) = path.parent() {
        resolve_paths(&mut desc, dir);
    }
    Ok(desc)
}

/// Serializes a scene to pretty JSON.
pub fn to_json_string(desc: &SceneDesc) -> String {
    serde_json::to_string_pretty(desc).expect("SceneDesc always serializes")
}

fn resolve_paths(desc: &mut SceneDesc, dir: &Path) {
    let resolve = |p: &mut String| {
        let pb = Path::new(p.as_str());
        if pb.is_relative() {
            *p = dir.join(pb).to_string_lossy().into_owned();
        }
    };
    for t in &mut desc.textures {
        match t {
            crate::TextureDesc::Image { source: crate::ImageSource::Path(p), .. } => resolve(p),
            crate::TextureDesc::Udim { tiles, .. } => {
                for tile in tiles {
                    if let crate::ImageSource::Path(p) = &mut tile.source {
                        resolve(p);
                    }
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"{
        "camera": {"fov_deg": 45, "placement": {"look_at": {"origin": [0,-3,1], "target": [0,0,0], "up": [0,0,1]}}},
        "film": {"width": 32, "height": 16},
        "materials": [{"name": "grey", "bsdf": {"type": "diffuse", "reflectance": 0.5}}],
        "meshes": [{"name": "tri", "positions": [0,0,0, 1,0,0, 0,1,0], "indices": [0,1,2]}],
        "instances": [{"mesh": "tri", "materials": ["grey"]}]
    }"#;

    #[test]
    fn minimal_scene_parses_with_defaults_and_round_trips() {
        let d = from_json_str(MINIMAL).unwrap();
        assert_eq!(d.film.width, 32);
        assert_eq!(d.sampler.spp, 16);
        assert_eq!(d.integrator.max_depth, 8);
        assert_eq!(d.instances[0].world_from_object, crate::identity16());
        let again = from_json_str(&to_json_string(&d)).unwrap();
        assert_eq!(d, again);
    }

    #[test]
    fn surface_maps_are_optional_and_round_trip() {
        let d = from_json_str(MINIMAL).unwrap();
        assert!(d.materials[0].normal_map.is_none() && d.materials[0].displacement.is_none());
        // Absent maps are not written, so older readers keep reading new files without them.
        assert!(!to_json_string(&d).contains("normal_map"));
        let with = MINIMAL.replace(
            "\"reflectance\": 0.5}",
            "\"reflectance\": 0.5}, \"normal_map\": {\"texture\": \"n\"}, \
             \"displacement\": {\"texture\": \"h\", \"max_triangles\": 5000}",
        );
        let d = from_json_str(&with).unwrap();
        let nm = d.materials[0].normal_map.as_ref().unwrap();
        assert_eq!((nm.strength, nm.flip_y, nm.filtering), (1.0, false, crate::NormalFiltering::Lean));
        let disp = d.materials[0].displacement.as_ref().unwrap();
        assert_eq!((disp.midlevel, disp.scale, disp.max_triangles), (0.5, 1.0, Some(5000)));
        assert_eq!(from_json_str(&to_json_string(&d)).unwrap(), d);
        let typo = with.replace("\"texture\": \"n\"", "\"texture\": \"n\", \"strenght\": 2");
        let err = from_json_str(&typo).unwrap_err().to_string();
        assert!(err.contains("materials[0].normal_map") && err.contains("strenght"), "{err}");
    }

    #[test]
    fn unknown_field_is_reported_with_its_path() {
        let bad = MINIMAL.replace("\"reflectance\": 0.5", "\"reflectance\": 0.5, \"roughnes\": 1");
        let err = from_json_str(&bad).unwrap_err().to_string();
        assert!(err.contains("materials[0]"), "{err}");
        assert!(err.contains("roughnes"), "{err}");
    }

    #[test]
    fn wrong_type_is_reported_with_its_path() {
        let bad = MINIMAL.replace("\"width\": 32", "\"width\": \"wide\"");
        let err = from_json_str(&bad).unwrap_err().to_string();
        assert!(err.contains("film.width"), "{err}");
    }
}
