"""The parameters of ``lafortune``: a diffuse term and any number of lobes (``lobe{i}_*``).

A declarations module (see :mod:`shadelab.plugins.declare`): no Mitsuba class is imported,
so it is read without a variant; ``lafortune.py`` takes its ``PARAMS`` from here.
"""
from shadelab.plugins.declare import Param

# Lafortune's C entries: a larger |C| makes |C e|^p overflow float32 for any useful exponent
# (100^20 = 1e40); the lobe weight belongs in lobeI_ks instead.
MAX_LOBE_COEFFICIENT = 100.0

PARAMS = (
    Param("diffuse_reflectance", "texture", 0.0, 1.0, 0.5, True, "k_d, the diffuse reflectance"),
    Param("lobe{i}_ks", "texture", 0.0, None, 1.0, True, "weight k_s of lobe i (colour or texture)"),
    Param("lobe{i}_cx", "colour", -MAX_LOBE_COEFFICIENT, MAX_LOBE_COEFFICIENT, None, True,
          "C_x of lobe i's diagonal C (float or RGB per channel)"),
    Param("lobe{i}_cy", "colour", -MAX_LOBE_COEFFICIENT, MAX_LOBE_COEFFICIENT, None, True,
          "C_y of lobe i's diagonal C"),
    Param("lobe{i}_cz", "colour", -MAX_LOBE_COEFFICIENT, MAX_LOBE_COEFFICIENT, None, True,
          "C_z of lobe i's diagonal C"),
    Param("lobe{i}_matrix", "matrix", -MAX_LOBE_COEFFICIENT, MAX_LOBE_COEFFICIENT, None, True,
          "lobe i's general C: nine floats, row by row (instead of cx, cy, cz)"),
    Param("lobe{i}_exponent", "colour", 0.0, None, None, True,
          "exponent p of lobe i (float or RGB per channel; required)"),
)

DECLARATIONS = {"lafortune": PARAMS}
