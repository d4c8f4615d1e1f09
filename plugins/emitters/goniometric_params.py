"""The parameters of ``goniometric``: the shared placement, the intensity the table is
multiplied by, and the table (an IES file or inline angles and values).

A declarations module (see :mod:`shadelab.plugins.declare`): no Mitsuba class is imported,
so it is read without a variant; ``goniometric.py`` takes its ``PARAMS`` from here.
"""
from shadelab.plugins.declare import Param

from .point_light_params import PLACEMENT

PARAMS = PLACEMENT[:4] + (
    Param("intensity", "spectrum", 0.0, None, 1.0, True,
          "colour or spectrum the table is multiplied by (no bitmap)"),
    Param("filename", "string", None, None, None, False, "an IES LM-63 file (or the inline table)"),
    Param("theta", "string", None, None, None, False, "inline table: vertical angles in degrees"),
    Param("phi", "string", None, None, None, False, "inline table: horizontal angles in degrees"),
    Param("values", "string", None, None, None, False,
          "inline table: len(phi) rows of len(theta) candela values"),
    Param("scale", "float", 0.0, None, 1.0, False, "multiplies the candela values"),
    Param("units", "string", None, None, "candela", False,
          "candela: 1 cd is 1 W/sr; watts: divided by 683 lm/W", ("candela", "watts")),
    Param("tilt_angle", "float", -180.0, 180.0, 0.0, False,
          "the luminaire's tilt in degrees: scales by the file's TILT factor"),
)

DECLARATIONS = {"goniometric": PARAMS}
