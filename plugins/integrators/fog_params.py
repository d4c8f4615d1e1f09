"""The parameters of ``fog``: the fog colour and the fog factor s(z) (linear, exp, exp2).

A declarations module (see :mod:`shadelab.plugins.declare`): no Mitsuba class is imported,
so it is read without a variant; ``fog.py`` takes its ``PARAMS`` from here.
"""
from shadelab.plugins.declare import Param

PARAMS = (
    Param("color", "spectrum", 0.0, None, 0.5, False, "I_fog, the fog colour"),
    Param("mode", "string", None, None, "linear", False, "the fog factor s(z)",
          ("linear", "exp", "exp2")),
    Param("z_f", "float", None, None, 0.0, False, "linear: eye-space depth of the front plane"),
    Param("z_b", "float", None, None, 10.0, False,
          "linear: eye-space depth of the back plane, > z_f"),
    Param("s_f", "float", 0.0, 1.0, 1.0, False, "linear: fraction of the colour kept at z_f"),
    Param("s_b", "float", 0.0, 1.0, 0.0, False, "linear: fraction of the colour kept at z_b"),
    Param("density", "float", 0.0, None, 0.1, False, "exp, exp2: fog density per unit depth"),
)

DECLARATIONS = {"fog": PARAMS}
