"""The parameters of ``local``: where it shades, shadows, two-sidedness, the ambient term.

A declarations module (see :mod:`shadelab.plugins.declare`): no Mitsuba class is imported,
so it is read without a variant; ``local.py`` takes its ``PARAMS`` from here.
"""
from shadelab.plugins.declare import Param

PARAMS = (
    Param("shading", "string", None, None, "pixel", False,
          "where the lighting model is evaluated", ("pixel", "gouraud", "flat")),
    Param("shadows", "bool", None, None, True, False, "trace a shadow ray to every light"),
    Param("two_sided", "bool", None, None, False, False, "n.l := |n.l| for light and view"),
    Param("normalize_normals", "bool", None, None, True, False,
          "re-normalise vertex and interpolated normals"),
    Param("ambient", "spectrum", 0.0, None, 0.0, False, "I_a, multiplied by k_d"),
    Param("hide_emitters", "bool", None, None, False, False, "hide directly visible emitters"),
)

DECLARATIONS = {"local": PARAMS}
