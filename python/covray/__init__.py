"""covray: a physically based renderer with a Rust core.

Build a scene, render it, read the layers::

    import covray

    scene = covray.load_scene("shot.json")            # or covray.Scene.from_dict({...})
    result = covray.render(scene, spp=64)
    beauty = result.layers["beauty"]                   # float32, (height, width, 4), row 0 on top
    result.write_exr("shot.exr")

A scene dict follows the JSON schema of ``covray_scene::SceneDesc`` (the same as scene files).
Mesh ``positions``, ``normals``, ``uvs``, ``tangents``, ``indices`` and ``face_materials``, and
inline texture ``data``, may be numpy arrays of any shape (read flat, in C order): float32 and
uint32 arrays are copied once, straight into the scene; other numeric dtypes are converted by
numpy first (one more copy), integer arrays after a range check. Elsewhere a numpy array (a
4x4 matrix, say) stands for the flat list of its elements.

Building and rendering run without the GIL. :class:`RenderSession` renders in the background
(``poll()``, ``cancel()``, ``wait()``); :func:`render` is the blocking form, with an optional
``progress(fraction)`` callback called from the calling thread.

:func:`write_exr` writes any dict of ``(H, W[, C])`` arrays as one multi-layer EXR (the layer
names and header attributes of docs/aovs.md), e.g. a chosen subset of ``result.layers`` with the
render settings as metadata.

Frames and sample chunks spread over processes or machines: :func:`render_stage` (with a Dask
``client``; docs/cluster.md). ``render(..., samples=(first, count))`` renders part of a frame's
samples and keeps the sums, which :meth:`RenderResult.merged` adds exactly.

Errors: :class:`SceneError` (a ``ValueError``) lists every problem with its JSON pointer;
:class:`FileError` (an ``OSError``) names the file; :class:`RenderError` means the renderer
could not run with the options given; :class:`InternalError` is a bug (the core panicked).
"""

from covray import _native
from covray._native import (
    FileError,
    InternalError,
    RenderError,
    RenderResult,
    RenderSession,
    Scene,
    SceneError,
    load_scene,
    render,
    texture_cache,
    write_exr,
)

__version__ = "0.1.0"

if _native.__version__ != __version__:
    raise ImportError(
        f"covray {__version__} found the native module covray._native {_native.__version__} "
        f"({_native.__file__}); rebuild it (`pip install .` or `maturin develop` at the repository root)"
    )


def render_stage(*args, **kwargs):  # type: ignore[no-untyped-def]
    """Renders frames of a USD stage (or a SceneDesc JSON file) to EXR files, in this process
    or on a Dask cluster (``client=``); see :func:`covray.cluster.render_stage`."""
    from covray.cluster import render_stage as impl

    return impl(*args, **kwargs)


__all__ = [
    "FileError",
    "InternalError",
    "RenderError",
    "RenderResult",
    "RenderSession",
    "Scene",
    "SceneError",
    "__version__",
    "load_scene",
    "render",
    "render_stage",
    "texture_cache",
    "write_exr",
]
