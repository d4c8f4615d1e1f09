"""shadelab's Mitsuba plugins (imported as ``shadelab.plugins``).

Every module in ``bsdfs/``, ``emitters/`` and ``integrators/`` that defines a ``PLUGINS``
dict (XML type name -> class) is registered by :func:`register_all`. Modules without one
hold shared math and are imported only by the plugins that use them. Adding a plugin is
adding a file: nothing here needs to change.
"""
from __future__ import annotations

import importlib
import pkgutil
import sys

_KINDS = ("bsdfs", "emitters", "integrators")
_registered: dict[str, str] = {}   # name -> kind
_names: dict[str, str] = {}        # "module.Class" -> name (classes are redefined per variant)


def _modules(kind: str):
    """Every module of a plugin folder, private helpers (``_name``) included."""
    pkg = importlib.import_module(f"{__name__}.{kind}")
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        yield f"{pkg.__name__}.{info.name}"


def _import_for_variant(names: list[str]) -> list:
    """Import the modules, re-importing those already loaded under another variant.

    Plugin classes derive from the variant's mi.BSDF/mi.Emitter/mi.Integrator, so after a
    switch they must be defined again. Shared modules (private helpers and math modules,
    which define no PLUGINS) are reloaded first, so that the plugin modules reloaded after
    them bind to the new definitions.
    """
    loaded = [n for n in names if n in sys.modules]
    shared = [n for n in loaded if not hasattr(sys.modules[n], "PLUGINS")]
    for name in shared + [n for n in loaded if n not in shared]:
        importlib.reload(sys.modules[name])
    return [importlib.import_module(n) for n in names]


def register_all() -> list[str]:
    """(Re-)import every plugin module for the active variant and register its classes."""
    import mitsuba as mi

    register = {"bsdfs": mi.register_bsdf, "emitters": mi.register_emitter,
                "integrators": mi.register_integrator}
    _registered.clear()
    _names.clear()
    for kind in _KINDS:
        for module in _import_for_variant(list(_modules(kind))):
            for plugin_name, cls in getattr(module, "PLUGINS", {}).items():
                register[kind](plugin_name, lambda props, _cls=cls: _cls(props))
                _registered[plugin_name] = kind
                _names[_class_key(cls)] = plugin_name
    return registered()


def registered(kind: str | None = None) -> list[str]:
    """Names of the registered shadelab plugins (all kinds, or one of bsdfs/emitters/integrators)."""
    return sorted(n for n, k in _registered.items() if kind is None or k == kind)


def _class_key(cls) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def type_of(obj) -> str | None:
    """The XML type name of a loaded shadelab plugin object (``fog`` for a FogIntegrator), or
    None when it is not one. Mitsuba reports a Python plugin's class by its base class
    (``SamplingIntegrator``); the registry knows which name each class was registered under."""
    for cls in type(obj).__mro__:
        name = _names.get(_class_key(cls))
        if name is not None:
            return name
    return None
