"""The parameters of ``cosspot``: the shared placement, the falloff exponent, the cutoff.

A declarations module (see :mod:`shadelab.plugins.declare`): no Mitsuba class is imported,
so it is read without a variant; ``cosspot.py`` takes its ``PARAMS`` from here.
"""
from shadelab.plugins.declare import Param

from .point_light_params import PLACEMENT

PARAMS = PLACEMENT + (
    Param("exponent", "float", 0.0, None, 1.0, True, "n of the cos^n falloff"),
    Param("cutoff_angle", "float", 0.0, 90.0, 30.0, True, "cutoff angle theta in degrees",
          low_open=True),
)

DECLARATIONS = {"cosspot": PARAMS}
