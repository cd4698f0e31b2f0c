"""covray for Blender: a render engine that exports the evaluated depsgraph to a covray scene
description and renders it with covariance-traced antialiasing.

The extension registers the ``COVRAY`` render engine, its settings (``scene.covray``) and
its panels. Rendering needs the ``covray`` Python package (bundled as a wheel by
``build.py``); it is imported only when a render starts, so the engine registers without it.
"""

from . import engine, properties, ui

_MODULES = (properties, engine, ui)


def register() -> None:
    """Registers the settings, the engine and the panels."""
    for module in _MODULES:
        module.register()


def unregister() -> None:
    """Removes everything :func:`register` added, in reverse order."""
    for module in reversed(_MODULES):
        module.unregister()
