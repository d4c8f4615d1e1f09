"""Every plugin parameter declared once: the public entry to the declarations and what reads them.

A plugin's parameters (kind, allowed range, default, differentiability, doc) are declared by
its family, in the declarations module beside it (``bsdfs/phong_params.py``, ...; see
:mod:`shadelab.plugins.declare`). Everything else derives from them, one module per job:

- :mod:`shadelab.plugins.declare`: the :class:`Param` type and the lookup
  (:func:`plugin_names`, :func:`declarations`, :func:`find`, :func:`defaults`, ``MEASURED``);
- :mod:`shadelab.plugins.checks`: the value checks (NaN, infinities, float32 overflow, the
  range) and the one-line refusal (:func:`check_values`, :func:`refuse`);
- :mod:`shadelab.plugins.textures`: a texture's values, sampled and checked;
- :mod:`shadelab.plugins.reader`: the plugins read their properties through the
  declarations (:class:`Reader`), and ``traverse`` exposes what they mark differentiable
  (:func:`put_all`);
- :mod:`shadelab.plugins.tables`: the site's plugin pages print them (:func:`parameter_table`);
- :mod:`shadelab.plugins.builtin_params`: Mitsuba's built-ins that the fitter and the
  explorer set, declared the same way, and :func:`declared_range` across all of them.

This module gathers those names for the code that reads declarations (the validator, the
explorer, the docs generator, the tests); it defines nothing itself and no PLUGINS dict.
"""
from __future__ import annotations

from .builtin_params import BUILTINS, builtin_declarations, declared_range
from .bsdfs.lafortune_params import MAX_LOBE_COEFFICIENT
from .checks import FLOAT32_MAX, allowed_text, check_values, refuse
from .declare import KINDS, Param, declarations, defaults, find, measured, plugin_names
from .reader import Reader, put_all
from .tables import parameter_table
from .textures import (TEXTURE_TOLERANCE, check_texture, texture_range, texture_samples,
                       texture_values)

# Plugins that render a measured data file and so have nothing to show at their defaults
# (each says so in its declarations module: merl_params.MEASURED).
MEASURED = measured()

__all__ = ["BUILTINS", "FLOAT32_MAX", "KINDS", "MAX_LOBE_COEFFICIENT", "MEASURED", "Param",
           "Reader", "TEXTURE_TOLERANCE", "allowed_text", "builtin_declarations",
           "check_texture", "check_values", "declarations", "declared_range", "defaults",
           "find", "measured", "parameter_table", "plugin_names", "put_all", "refuse",
           "texture_range", "texture_samples", "texture_values"]
