"""The parameters of ``disney``: the base colour, the eleven unit weights, ``eta``, ``fresnel``.

A declarations module (see :mod:`shadelab.plugins.declare`): no Mitsuba class is imported,
so it is read without a variant; ``disney.py`` takes its ``PARAMS`` from here and
``disney_math`` its defaults (those of Mitsuba's ``principled``).
"""
from shadelab.plugins.declare import Param

# name, default, doc of the weights in [0, 1]
_UNIT = (("roughness", 0.5, "perceptual roughness; alpha = roughness^2"),
         ("metallic", 0.0, "blend from dielectric to metal"),
         ("specular", 0.5, "f0 = 0.08 specular for the dielectric part (or give eta)"),
         ("spec_tint", 0.0, "tints the dielectric specular towards the base colour"),
         ("anisotropic", 0.0, "aspect of the GGX lobe: sqrt(1 - 0.9 anisotropic)"),
         ("sheen", 0.0, "grazing retro-reflective sheen"),
         ("sheen_tint", 0.0, "tints the sheen towards the base colour"),
         ("clearcoat", 0.0, "weight of the GTR1 clear coat"),
         ("clearcoat_gloss", 0.0, "gloss of the clear coat: alpha from 0.1 to 0.001"),
         ("subsurface", 0.0, "blend from Burley diffuse to the fake subsurface"),
         ("spec_trans", 0.0, "weight of the rough dielectric transmission"))

PARAMS = (
    (Param("base_color", "texture", 0.0, 1.0, 0.5, True, "C_d, the base colour"),)
    + tuple(Param(name, "texture", 0.0, 1.0, default, True, doc) for name, default, doc in _UNIT)
    + (Param("eta", "float", 0.0, None, None, True,
             "relative IOR of the interior, instead of specular", low_open=True),
       Param("fresnel", "string", None, None, "schlick", False,
             "schlick (Burley 2012) or dielectric (as Mitsuba's principled)",
             ("schlick", "dielectric")))
)

DECLARATIONS = {"disney": PARAMS}
