"""covray for Blender: a render engine that exports the evaluated depsgraph to a covray scene
description and renders it with covariance-traced antialiasing.

The extension registers the ``COVRAY`` render engine, its settings (``scene.covray``) and
its panels. Rendering needs the ``covray`` Python package (bundled as a wheel by
``build.py``); it is imported only when a render starts, so the engine registers without it.

Registration is undone at interpreter exit if nothing else undid it first. Blender as a Python
module (the ``bpy`` wheel) frees the types of classes that are still registered only after the
interpreter has finalized: on 4.2 that crashes the process as it exits, on 4.5 it hangs there for
ever (a static destructor waits on a thread that is never woken), so a headless or farm job that
registered covray would never end. Unregistering from an ``atexit`` handler, which runs while
the interpreter is still alive, leaves nothing of covray for that late teardown.
"""

import atexit

from . import engine, properties, ui

_MODULES = (properties, engine, ui)
_registered = False


def register() -> None:
    """Registers the settings, the engine and the panels."""
    global _registered
    if _registered:
        return
    for module in _MODULES:
        module.register()
    _registered = True
    atexit.register(unregister)


def unregister() -> None:
    """Removes everything :func:`register` added, in reverse order. Safe to call twice: the
    exit handler may run after Blender (or a script) already unregistered the extension."""
    global _registered
    atexit.unregister(unregister)
    if not _registered:
        return
    _registered = False
    for module in reversed(_MODULES):
        module.unregister()
