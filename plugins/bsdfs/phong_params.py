"""The parameters of the Phong family (``phong`` and ``blinnphong``, which share them).

A declarations module (see :mod:`shadelab.plugins.declare`): it imports no Mitsuba class, so
the validator, the docs and the explorer read it without a variant; ``phong.py`` and
``blinnphong.py`` take their ``PARAMS`` from here.
"""
from shadelab.plugins.declare import Param

PARAMS = (
    Param("diffuse_reflectance", "texture", 0.0, 1.0, 0.5, True,
          "k_d, the diffuse reflectance (mode classic: any value >= 0)"),
    Param("specular_reflectance", "texture", 0.0, 1.0, 0.2, True,
          "k_s, the specular reflectance (mode classic: any value >= 0)"),
    Param("exponent", "texture", 0.0, None, 30.0, True,
          "the cosine power; a float, or a bitmap with raw=true"),
    Param("mode", "string", None, None, "physical", False,
          "physical: normalised, reciprocal; classic: the course formula without 1/pi",
          ("physical", "classic")),
    Param("specular_sampling_weight", "float", 0.0, 1.0, None, False,
          "fraction of samples drawn from the specular lobe (Mitsuba 0.6's specularSamplingWeight); "
          "absent: from the estimated albedos"),
)

DECLARATIONS = {"phong": PARAMS, "blinnphong": PARAMS}
