"""The parameters of ``merl``: the measured table it renders, nothing else.

A declarations module (see :mod:`shadelab.plugins.declare`): no Mitsuba class is imported,
so it is read without a variant; ``merl.py`` takes its ``PARAMS`` from here.
"""
from shadelab.plugins.declare import Param

PARAMS = (
    Param("filename", "string", None, None, None, False,
          "the MERL .binary table (Matusik et al. 2003: 90 x 90 x 180 RGB bins); required"),
)

DECLARATIONS = {"merl": PARAMS}
# Renders a measured data file (its required filename): nothing to show at its defaults.
MEASURED = ("merl",)
