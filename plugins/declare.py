"""What a parameter declaration is (:class:`Param`), and where each plugin's are found.

A plugin's parameters are declared once, by the plugin family itself: beside each plugin
module of ``bsdfs/``, ``emitters/`` and ``integrators/`` sits a declarations module named
``<family>_params.py`` (``bsdfs/phong_params.py`` for ``phong`` and ``blinnphong``) whose
``DECLARATIONS`` dict maps XML type names to their tuples of :class:`Param`. The plugin
module reads its tuple from there (``PARAMS``), and so does everything that needs the
parameters without a Mitsuba variant: the validator, the docs generator, the explorer's
controls, the fitter's ranges.

Why a sibling module and not a section of the plugin module: a plugin class subclasses the
variant's ``mi.BSDF``/``mi.Emitter``/``mi.Integrator`` when its module is imported (and
``shadelab.plugins.register_all`` re-imports it on a variant switch), so a plugin module
cannot be imported before a variant is set. A declarations module imports nothing but this
one; it defines no ``PLUGINS`` dict, so it registers nothing, and the fitter may read it.

The declarations are discovered as ``register_all`` discovers plugins: every ``*_params``
module of the three folders is imported (in folder and file order) and its ``DECLARATIONS``
read. Adding a plugin's parameters is adding its declarations module; nothing here changes.
"""
from __future__ import annotations

import functools
import importlib
import math
import pkgutil
import re
from dataclasses import dataclass

KINDS = ("float", "colour", "spectrum", "texture", "string", "int", "bool", "point", "vector",
         "matrix")
# The plugin folders, in the registry's order (shadelab.plugins registers the same three).
FOLDERS = ("bsdfs", "emitters", "integrators")
# How a declarations module is named: <family>_params.py.
SUFFIX = "_params"


@dataclass(frozen=True)
class Param:
    """One plugin parameter as a user writes it in XML."""
    name: str            # XML name, e.g. "base_color"; repeated lobes as a template, "lobe{i}_ks"
    kind: str            # one of KINDS
    low: float | None    # inclusive allowed range (None = unbounded); for colours per channel
    high: float | None
    default: object      # the value the plugin uses when absent (None: absent means off/required)
    differentiable: bool  # exposed as differentiable in traverse
    doc: str             # one line
    choices: tuple = ()  # allowed strings for kind "string"
    low_open: bool = False   # low itself is excluded: (low, high]

    def matches(self, name: str) -> bool:
        """Whether an XML name is this parameter (a template matches every lobe index)."""
        if "{i}" not in self.name:
            return name == self.name
        return re.fullmatch(re.escape(self.name).replace(r"\{i\}", r"\d+"), name) is not None

    def range_text(self) -> str:
        """The allowed values in words: '[0, 1]', '>= 0', '(0, 90]', 'any finite value'."""
        if self.kind == "string":
            return "one of " + ", ".join(self.choices) if self.choices else "a string"
        if self.kind == "bool":
            return "true or false"
        lo = None if self.low is None else f"{self.low:g}"
        hi = None if self.high is None else f"{self.high:g}"
        if lo is None and hi is None:
            return "any finite value"
        if hi is None:
            return f"{'>' if self.low_open else '>='} {lo}"
        if lo is None:
            return f"<= {hi}"
        return f"{'(' if self.low_open else '['}{lo}, {hi}]"

    def allows(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        above = self.low is None or (value > self.low if self.low_open else value >= self.low)
        return above and (self.high is None or value <= self.high)


def declaration_modules() -> list[str]:
    """The dotted names of every declarations module, in folder and file order."""
    names = []
    for folder in FOLDERS:
        package = importlib.import_module(f"shadelab.plugins.{folder}")
        names += [f"{package.__name__}.{info.name}"
                  for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda i: i.name)
                  if info.name.endswith(SUFFIX)]
    return names


@functools.cache
def _discovered() -> tuple[dict[str, tuple[Param, ...]], tuple[str, ...]]:
    """(plugin name -> declarations, the measured plugins), from every declarations module."""
    found, measured = {}, []
    for name in declaration_modules():
        module = importlib.import_module(name)
        for plugin, params in getattr(module, "DECLARATIONS", {}).items():
            if plugin in found:
                raise RuntimeError(f"{plugin} is declared twice (again in {name})")
            found[plugin] = params
        measured += getattr(module, "MEASURED", ())
    return found, tuple(measured)


def plugin_names() -> tuple[str, ...]:
    """The shadelab plugins that declare their parameters."""
    return tuple(_discovered()[0])


def measured() -> tuple[str, ...]:
    """Plugins that render a measured data file (their required ``filename``) and so have
    nothing to show at their defaults: each declares itself in its declarations module's
    ``MEASURED``. The explorer takes them as sources, not as models with controls, and the
    default scene has no sphere for them."""
    return _discovered()[1]


def declarations(plugin_name: str) -> tuple[Param, ...]:
    """The declared parameters of a plugin (KeyError on an unknown plugin name)."""
    return _discovered()[0][plugin_name]


def find(plugin_name: str, name: str) -> Param:
    """The declaration an XML name belongs to (templates included); KeyError if none."""
    for param in declarations(plugin_name):
        if param.matches(name):
            return param
    raise KeyError(f"{plugin_name} has no parameter {name}")


def defaults(plugin_name: str) -> dict[str, object]:
    """name -> default of every non-template parameter that has one."""
    return {p.name: p.default for p in declarations(plugin_name)
            if p.default is not None and "{i}" not in p.name}
