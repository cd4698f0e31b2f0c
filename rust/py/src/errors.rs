//! The core's errors as Python exceptions, and the guard that keeps panics from crossing the
//! boundary.
//!
//! | Rust                                   | Python                               |
//! |----------------------------------------|--------------------------------------|
//! | `LoadError::Parse`, `BuildError`, bad arrays | `covray.SceneError(ValueError)` |
//! | `LoadError::Io`, `OutputError`         | `covray.FileError(OSError)`          |
//! | `RenderError`                          | `covray.RenderError(RuntimeError)`   |
//! | a panic anywhere in the core           | `covray.InternalError(RuntimeError)` |

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};

pyo3::create_exception!(
    covray,
    SceneError,
    PyValueError,
    "The scene description is invalid. The message lists every error with its JSON pointer \
     (`/meshes/0/indices/7`); `errors` holds them as a list of `(pointer, message)` pairs."
);
pyo3::create_exception!(
    covray,
    FileError,
    PyOSError,
    "A scene, texture or output file could not be read or written (`filename` names it)."
);
pyo3::create_exception!(
    covray,
    RenderError,
    PyRuntimeError,
    "The renderer could not run with these options (for example, its threads could not start)."
);
pyo3::create_exception!(
    covray,
    InternalError,
    PyRuntimeError,
    "A bug in covray: the core panicked. The message is the panic's; please report it."
);

/// One finding: a JSON pointer (`""` is the whole document) and what is wrong there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Finding {
    /// JSON pointer of the offending element.
    pub at: String,
    /// What is wrong.
    pub message: String,
}

impl Finding {
    /// A finding at `at`.
    pub fn new(at: impl Into<String>, message: impl Into<String>) -> Finding {
        Finding { at: at.into(), message: message.into() }
    }
}

/// The text of a [`SceneError`]: a count, then one line per finding.
pub fn scene_error_message(findings: &[Finding]) -> String {
    let mut s = format!("the scene has {} error(s):", findings.len());
    for f in findings {
        let at = if f.at.is_empty() { "<root>" } else { f.at.as_str() };
        s.push_str(&format!("\n  error: {at}: {}", f.message));
    }
    s
}

/// A [`SceneError`] listing `findings`, with its `errors` attribute set.
pub fn scene_error(py: Python<'_>, findings: &[Finding]) -> PyErr {
    let err = SceneError::new_err(scene_error_message(findings));
    let pairs: Vec<(&str, &str)> = findings.iter().map(|f| (f.at.as_str(), f.message.as_str())).collect();
    let attach = || -> PyResult<()> { err.value(py).setattr("errors", PyList::new(py, pairs)?) };
    match attach() {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// A [`FileError`] for `path`, with `errno`, `strerror` and `filename` set as `OSError` does.
pub fn io_error(path: &std::path::Path, source: &std::io::Error) -> PyErr {
    let filename = path.to_string_lossy().into_owned();
    match source.raw_os_error() {
        Some(errno) => {
            // io::Error prints "No such file or directory (os error 2)"; OSError adds the errno.
            let text = source.to_string();
            let strerror = text.rsplit_once(" (os error ").map_or(text.as_str(), |(s, _)| s).to_string();
            FileError::new_err((errno, strerror, filename))
        }
        None => FileError::new_err(format!("{filename}: {source}")),
    }
}

/// A [`FileError`] with a message that already names `path` (the core's `OutputError`).
pub fn output_error(py: Python<'_>, path: &std::path::Path, message: String) -> PyErr {
    let err = FileError::new_err(message);
    let filename = path.to_string_lossy().into_owned();
    match err.value(py).setattr("filename", filename) {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// The message a panic was raised with.
pub fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// Runs `f`, turning a panic into its message. For work that runs without the GIL or on a
/// thread of our own, where no Python object may be made.
pub fn run_caught<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| panic_message(&*p))
}

/// An [`InternalError`] for a panic message.
pub fn internal_error(message: &str) -> PyErr {
    InternalError::new_err(format!("covray panicked: {message}"))
}

/// Runs an entry point, turning any panic in it into an [`InternalError`] (pyo3 alone would
/// raise its `PanicException`, a `BaseException` that `except Exception` does not catch).
pub fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    run_caught(f).unwrap_or_else(|m| Err(internal_error(&m)))
}

/// A serde path (`materials[2].bsdf.roughness`, as `serde_path_to_error` prints it) as a JSON
/// pointer (`/materials/2/bsdf/roughness`); the root (`.` or empty) becomes the empty pointer.
pub fn serde_path_to_pointer(path: &str) -> String {
    let mut out = String::new();
    if path == "." {
        return out;
    }
    for part in path.split('.') {
        let (key, indices) = part.split_once('[').map_or((part, ""), |(k, rest)| (k, rest));
        if !key.is_empty() {
            out.push('/');
            out.push_str(&key.replace('~', "~0").replace('/', "~1"));
        }
        for index in indices.split('[').filter(|s| !s.is_empty()) {
            out.push('/');
            out.push_str(index.trim_end_matches(']'));
        }
    }
    out
}

/// Drops serde_json's ` at line L column C` suffix (meaningless for JSON we generated).
pub fn strip_position(message: &str) -> &str {
    match message.rfind(" at line ") {
        Some(k) if message[k..].contains(" column ") => &message[..k],
        _ => message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serde_paths_become_json_pointers() {
        assert_eq!(serde_path_to_pointer("."), "");
        assert_eq!(serde_path_to_pointer(""), "");
        assert_eq!(serde_path_to_pointer("film.width"), "/film/width");
        assert_eq!(serde_path_to_pointer("materials[2].bsdf.roughness"), "/materials/2/bsdf/roughness");
        assert_eq!(serde_path_to_pointer("meshes[0].positions[17]"), "/meshes/0/positions/17");
        assert_eq!(serde_path_to_pointer("a[1][2]"), "/a/1/2");
    }

    #[test]
    fn line_and_column_are_stripped_only_when_present() {
        assert_eq!(
            strip_position("invalid type: string \"x\" at line 1 column 40"),
            "invalid type: string \"x\""
        );
        assert_eq!(strip_position("unknown field `roughnes`"), "unknown field `roughnes`");
    }

    #[test]
    fn message_lists_every_finding_with_its_pointer() {
        let m = scene_error_message(&[Finding::new("/a/0", "bad"), Finding::new("", "missing field")]);
        assert_eq!(m, "the scene has 2 error(s):\n  error: /a/0: bad\n  error: <root>: missing field");
    }

    #[test]
    fn panics_become_messages() {
        assert_eq!(run_caught(|| 3), Ok(3));
        assert_eq!(run_caught(|| -> u8 { panic!("boom {}", 7) }), Err("boom 7".to_string()));
    }
}
