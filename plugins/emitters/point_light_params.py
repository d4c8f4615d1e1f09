"""The placement parameters every point light shares (``cosspot``, ``goniometric``):
``to_world`` or ``position``/``target``/``up``, and the ``intensity``.

A declarations module (see :mod:`shadelab.plugins.declare`) with no ``DECLARATIONS`` of its
own: ``cosspot_params`` and ``goniometric_params`` build on ``PLACEMENT``, and
``_point_light.py`` reads these names for either light.
"""
from shadelab.plugins.declare import Param

PLACEMENT = (
    Param("to_world", "matrix", None, None, None, False,
          "local-to-world transform (+z is the light's axis); or position/target/up"),
    Param("position", "point", None, None, None, False,
          "where the light is (instead of to_world); it points down without a target"),
    Param("target", "point", None, None, None, False, "the point the axis aims at (with position)"),
    Param("up", "vector", None, None, None, False, "up direction of the lookat (with position)"),
    Param("intensity", "spectrum", 0.0, None, 1.0, True,
          "I_0, radiant intensity on the axis (a spectrum or RGB value, no bitmap)"),
)
