"""Checks of a loaded scene before it is rendered: what shadelab's plugins cannot check.

shadelab's own plugins validate their parameters while they load (shadelab.plugins.params).
Mitsuba's built-in emitters and BSDFs (``point``, ``spot``, ``area``, ``envmap``, ``diffuse``,
...) accept NaN, infinities and negative radiance and render garbage; shadelab cannot change
their C++ code, so ``check_scene`` reads their values through ``mi.traverse`` after the load
(``-D`` values included, since they reach the scene through its ``$name`` parameters) and
refuses the same values the declarations refuse: one line naming the object, the parameter
and the value.
"""
from __future__ import annotations

import numpy as np

from shadelab.plugins.params import Param, check_values

# Parameters of built-in emitters that hold emitted light or its scale: also >= 0.
_RADIANT = ("intensity", "radiance", "irradiance", "scale", "data", "value", "power")
_FINITE = Param("value", "float", None, None, None, False, "")
_RADIANCE = Param("value", "float", 0.0, None, None, False, "")


def _floats(value) -> np.ndarray | None:
    try:
        array = np.asarray(value)
    except (TypeError, ValueError, RuntimeError):
        return None
    return array.ravel() if array.dtype.kind == "f" else None


def _label(obj, kind: str) -> str:
    return f"{kind} '{obj.id()}' ({obj.class_name()})" if obj.id() else f"{kind} {obj.class_name()}"


def check_object(obj, kind: str) -> None:
    """Refuse non-finite parameters of a scene object (negative ones for emitted light)."""
    import mitsuba as mi
    for key, value in mi.traverse(obj).items():
        values = _floats(value)
        if values is None:
            continue
        radiant = kind == "emitter" and key.split(".")[0] in _RADIANT
        name = key[:-len(".value")] if key.endswith(".value") else key
        check_values(_label(obj, kind), _RADIANCE if radiant else _FINITE, name, values)


def _is_shadelab(obj) -> bool:
    """shadelab's own plugins validated their parameters while loading."""
    return type(obj).__module__.startswith("shadelab.plugins.")


def check_scene(scene) -> None:
    """ShadelabError on the first built-in emitter or BSDF of ``scene`` with a value it
    cannot render.

    Costs one traverse per built-in emitter and BSDF (about 0.1 ms each; an environment
    map's texels are read once, a few ms per megapixel).
    """
    objects = [("emitter", e) for e in scene.emitters()]
    objects += [("bsdf", shape.bsdf()) for shape in scene.shapes() if shape.bsdf() is not None]
    for kind, obj in objects:
        if not _is_shadelab(obj):
            check_object(obj, kind)
