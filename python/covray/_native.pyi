# Hand-written stubs for covray._native (rust/py). tests/python/test_package.py checks that every
# name, method and parameter here matches the compiled module.

import os
from collections.abc import Callable, Sequence
from typing import Any, TypeAlias, final

import numpy as np
import numpy.typing as npt

__version__: str

_Path: TypeAlias = str | os.PathLike[str]

class SceneError(ValueError):
    # The scene description is invalid; the message lists every error with its JSON pointer.
    # `errors` holds (JSON pointer, message) for each error; "" is the whole document.
    errors: list[tuple[str, str]]

class FileError(OSError):
    # A scene, texture or output file could not be read or written (``filename`` names it).
    ...

class RenderError(RuntimeError):
    # The renderer could not run with these options.
    ...

class InternalError(RuntimeError):
    # A bug in covray: the core panicked.
    ...

@final
class Scene:
    # A built, render-ready scene. Immutable; share it between threads and renders.
    @staticmethod
    def load(path: _Path) -> Scene: ...
    @staticmethod
    def from_json(text: str) -> Scene: ...
    @staticmethod
    def from_dict(desc: dict[str, Any]) -> Scene: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def stats(self) -> dict[str, int | float]: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def spp(self) -> int: ...
    def with_view(
        self,
        camera: dict[str, Any] | None = None,
        film: dict[str, Any] | None = None,
        *,
        resolution: tuple[int, int] | None = None,
    ) -> Scene: ...

@final
class RenderResult:
    # The developed layers of one render and its statistics.

    @property
    def layers(self) -> dict[str, npt.NDArray[np.float32]]: ...
    @property
    def channels(self) -> dict[str, tuple[str, ...]]: ...
    @property
    def stats(self) -> dict[str, int | float | bool]: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    def __getitem__(self, name: str) -> npt.NDArray[np.float32]: ...
    def write_exr(self, path: _Path) -> None: ...
    def write_png(self, path: _Path, exposure: float = 1.0) -> None: ...
    @property
    def sample_ranges(self) -> list[tuple[int, int]] | None: ...
    @staticmethod
    def merged(parts: Sequence[RenderResult]) -> RenderResult: ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(data: bytes) -> RenderResult: ...

@final
class RenderSession:
    # A render running on a background thread.

    def __init__(
        self,
        scene: Scene,
        spp: int | None = None,
        threads: int = 0,
        seed: int | None = None,
        *,
        samples: tuple[int, int] | None = None,
    ) -> None: ...
    def poll(self) -> float: ...
    @property
    def done(self) -> bool: ...
    def cancel(self) -> None: ...
    def wait(self, timeout: float | None = None) -> RenderResult: ...

def load_scene(path: _Path) -> Scene: ...
def render(
    scene: Scene,
    spp: int | None = None,
    threads: int = 0,
    seed: int | None = None,
    progress: Callable[[float], object] | None = None,
    *,
    samples: tuple[int, int] | None = None,
) -> RenderResult: ...
def texture_cache(max_bytes: int | None = None) -> dict[str, int]: ...
def write_exr(
    path: _Path,
    images: dict[str, npt.ArrayLike],
    metadata: dict[str, object] | None = None,
    *,
    channels: dict[str, Sequence[str]] | None = None,
    default_layer: str | None = "beauty",
) -> None: ...
def _test_panic(kind: str) -> RenderSession | None: ...
def _evaluate_pattern(
    nodes_json: str,
    output_json: str,
    n: int,
    uv: npt.NDArray[np.float32] | None = None,
    position: npt.NDArray[np.float32] | None = None,
    normal: npt.NDArray[np.float32] | None = None,
    uv_cov: npt.NDArray[np.float32] | None = None,
    position_cov: npt.NDArray[np.float32] | None = None,
    dpdu: npt.NDArray[np.float32] | None = None,
    dpdv: npt.NDArray[np.float32] | None = None,
    textures_json: str | None = None,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
