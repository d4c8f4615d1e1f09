"""Every plugin parameter declared once: kind, allowed range, default, differentiability, doc.

The declarations below are the one source of truth for a shadelab plugin's parameters. The
plugins read their properties through them (:class:`Reader`: the default and the kind come
from here, every value is validated here), ``traverse`` exposes what they mark
differentiable (:func:`put_all`), the site's plugin pages print them
(:func:`parameter_table`), and the explorer's controls read them (:func:`declarations`).

Validation is the same for every plugin and every form Mitsuba accepts for a value: a
float, an integer, ``<rgb>``, ``<spectrum>`` (one value, wavelength:value pairs or a file:
its raw values are checked), a bitmap (every texel, from its data), any other texture
(checkerboard, ...: its parameters must be finite and its values, evaluated on a grid,
in range) and a ``<ref>`` to any of these. NaN and infinities are refused everywhere. A
refusal is one line naming the plugin, the parameter, the value, the allowed range and a
valid value; the CLI adds the XML file and line (shadelab.errors.unwrap_plugin_error).

This module defines no PLUGINS dict: it is shared plumbing, not a plugin.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

import numpy as np

from shadelab.errors import ShadelabError

KINDS = ("float", "colour", "spectrum", "texture", "string", "int", "bool", "point", "vector",
         "matrix")
# Lafortune's C entries: a larger |C| makes |C e|^p overflow float32 for any useful exponent
# (100^20 = 1e40); the lobe weight belongs in lobeI_ks instead.
MAX_LOBE_COEFFICIENT = 100.0
# Tolerance of range checks on evaluated textures: bilinear filtering and sRGB decoding
# round by a few ulps (a texel of exactly 1 may read 1.0000001).
TEXTURE_TOLERANCE = 1e-4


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


def _p(name, kind, low, high, default, differentiable, doc, choices=(), low_open=False):
    return Param(name, kind, low, high, default, differentiable, doc, tuple(choices), low_open)


# ---------------------------------------------------------------------------------------
# The declarations
# ---------------------------------------------------------------------------------------

_PHONG_FAMILY = (
    _p("diffuse_reflectance", "texture", 0.0, 1.0, 0.5, True,
       "k_d, the diffuse reflectance (mode classic: any value >= 0)"),
    _p("specular_reflectance", "texture", 0.0, 1.0, 0.2, True,
       "k_s, the specular reflectance (mode classic: any value >= 0)"),
    _p("exponent", "texture", 0.0, None, 30.0, True,
       "the cosine power; a float, or a bitmap with raw=true"),
    _p("mode", "string", None, None, "physical", False,
       "physical: normalised, reciprocal; classic: the course formula without 1/pi",
       ("physical", "classic")),
    _p("specular_sampling_weight", "float", 0.0, 1.0, None, False,
       "fraction of samples drawn from the specular lobe (Mitsuba 0.6's specularSamplingWeight); "
       "absent: from the estimated albedos"),
)

_PLACEMENT = (
    _p("to_world", "matrix", None, None, None, False,
       "local-to-world transform (+z is the light's axis); or position/target/up"),
    _p("position", "point", None, None, None, False,
       "where the light is (instead of to_world); it points down without a target"),
    _p("target", "point", None, None, None, False, "the point the axis aims at (with position)"),
    _p("up", "vector", None, None, None, False, "up direction of the lookat (with position)"),
    _p("intensity", "spectrum", 0.0, None, 1.0, True,
       "I_0, radiant intensity on the axis (a spectrum or RGB value, no bitmap)"),
)

_DISNEY_UNIT = (("roughness", 0.5, "perceptual roughness; alpha = roughness^2"),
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

_DECLARATIONS = {
    "phong": _PHONG_FAMILY,
    "blinnphong": _PHONG_FAMILY,
    "lafortune": (
        _p("diffuse_reflectance", "texture", 0.0, 1.0, 0.5, True, "k_d, the diffuse reflectance"),
        _p("lobe{i}_ks", "texture", 0.0, None, 1.0, True, "weight k_s of lobe i (colour or texture)"),
        _p("lobe{i}_cx", "colour", -MAX_LOBE_COEFFICIENT, MAX_LOBE_COEFFICIENT, None, True,
           "C_x of lobe i's diagonal C (float or RGB per channel)"),
        _p("lobe{i}_cy", "colour", -MAX_LOBE_COEFFICIENT, MAX_LOBE_COEFFICIENT, None, True,
           "C_y of lobe i's diagonal C"),
        _p("lobe{i}_cz", "colour", -MAX_LOBE_COEFFICIENT, MAX_LOBE_COEFFICIENT, None, True,
           "C_z of lobe i's diagonal C"),
        _p("lobe{i}_matrix", "matrix", -MAX_LOBE_COEFFICIENT, MAX_LOBE_COEFFICIENT, None, True,
           "lobe i's general C: nine floats, row by row (instead of cx, cy, cz)"),
        _p("lobe{i}_exponent", "colour", 0.0, None, None, True,
           "exponent p of lobe i (float or RGB per channel; required)"),
    ),
    "disney": (
        (_p("base_color", "texture", 0.0, 1.0, 0.5, True, "C_d, the base colour"),)
        + tuple(_p(name, "texture", 0.0, 1.0, default, True, doc)
                for name, default, doc in _DISNEY_UNIT)
        + (_p("eta", "float", 0.0, None, None, True,
              "relative IOR of the interior, instead of specular", low_open=True),
           _p("fresnel", "string", None, None, "schlick", False,
              "schlick (Burley 2012) or dielectric (as Mitsuba's principled)",
              ("schlick", "dielectric")))
    ),
    "merl": (
        _p("filename", "string", None, None, None, False,
           "the MERL .binary table (Matusik et al. 2003: 90 x 90 x 180 RGB bins); required"),
    ),
    "cosspot": _PLACEMENT + (
        _p("exponent", "float", 0.0, None, 1.0, True, "n of the cos^n falloff"),
        _p("cutoff_angle", "float", 0.0, 90.0, 30.0, True, "cutoff angle theta in degrees",
           low_open=True),
    ),
    "goniometric": _PLACEMENT[:4] + (
        _p("intensity", "spectrum", 0.0, None, 1.0, True,
           "colour or spectrum the table is multiplied by (no bitmap)"),
        _p("filename", "string", None, None, None, False, "an IES LM-63 file (or the inline table)"),
        _p("theta", "string", None, None, None, False, "inline table: vertical angles in degrees"),
        _p("phi", "string", None, None, None, False, "inline table: horizontal angles in degrees"),
        _p("values", "string", None, None, None, False,
           "inline table: len(phi) rows of len(theta) candela values"),
        _p("scale", "float", 0.0, None, 1.0, False, "multiplies the candela values"),
        _p("units", "string", None, None, "candela", False,
           "candela: 1 cd is 1 W/sr; watts: divided by 683 lm/W", ("candela", "watts")),
        _p("tilt_angle", "float", -180.0, 180.0, 0.0, False,
           "the luminaire's tilt in degrees: scales by the file's TILT factor"),
    ),
    "local": (
        _p("shading", "string", None, None, "pixel", False,
           "where the lighting model is evaluated", ("pixel", "gouraud", "flat")),
        _p("shadows", "bool", None, None, True, False, "trace a shadow ray to every light"),
        _p("two_sided", "bool", None, None, False, False, "n.l := |n.l| for light and view"),
        _p("normalize_normals", "bool", None, None, True, False,
           "re-normalise vertex and interpolated normals"),
        _p("ambient", "spectrum", 0.0, None, 0.0, False, "I_a, multiplied by k_d"),
        _p("hide_emitters", "bool", None, None, False, False, "hide directly visible emitters"),
    ),
    "fog": (
        _p("color", "spectrum", 0.0, None, 0.5, False, "I_fog, the fog colour"),
        _p("mode", "string", None, None, "linear", False, "the fog factor s(z)",
           ("linear", "exp", "exp2")),
        _p("z_f", "float", None, None, 0.0, False, "linear: eye-space depth of the front plane"),
        _p("z_b", "float", None, None, 10.0, False,
           "linear: eye-space depth of the back plane, > z_f"),
        _p("s_f", "float", 0.0, 1.0, 1.0, False, "linear: fraction of the colour kept at z_f"),
        _p("s_b", "float", 0.0, 1.0, 0.0, False, "linear: fraction of the colour kept at z_b"),
        _p("density", "float", 0.0, None, 0.1, False, "exp, exp2: fog density per unit depth"),
    ),
}


# Plugins that render a measured data file (their required ``filename``) and so have nothing to
# show at their defaults: the explorer takes them as sources, not as models with controls, and
# the default scene has no sphere for them.
MEASURED = ("merl",)


def plugin_names() -> tuple[str, ...]:
    """The plugins that declare their parameters here."""
    return tuple(_DECLARATIONS)


def declarations(plugin_name: str) -> tuple[Param, ...]:
    """The declared parameters of a plugin (KeyError on an unknown plugin name)."""
    return _DECLARATIONS[plugin_name]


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


# ---------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------

FLOAT32_MAX = float(np.finfo(np.float32).max)      # 3.4028235e38


def _fmt(value: float) -> str:
    return f"{value:g}"


def allowed_text(param: Param) -> str:
    """'finite values in [0, 1]', 'finite values >= 0', 'one of a, b': for messages."""
    text = param.range_text()
    if param.kind in ("string", "bool"):
        return text
    if text == "any finite value":
        return "any finite value"
    return f"finite values {'in ' if text[0] in '[(' else ''}{text}"


def refuse(plugin: str, param: Param, name: str, shown: str, problem: str) -> ShadelabError:
    """The one-line error for a refused value: plugin, parameter, value, range, a fix."""
    example = param.default
    if example is None:
        example = next((v for v in (1.0, 0.0, (param.low or 0.0) + 1.0) if param.allows(v)), 1.0)
    if isinstance(example, float):
        example = _fmt(example)
    doc = f" ({name}: {param.doc})" if param.doc else ""
    return ShadelabError(f"{plugin}: {name} = {shown} {problem}; {name} takes "
                         f"{allowed_text(param)}: give e.g. {example}{doc}")


def check_values(plugin: str, param: Param, name: str, values, what: str = "",
                 tolerance: float = 0.0) -> None:
    """Refuse NaN, infinities and values outside the declared range among ``values``.

    ``what`` describes where the values come from ("a bitmap texture's texel"); the error
    shows the first offending value (the extreme one for a range error).
    """
    values = np.asarray(values)
    values = (values if values.dtype.kind == "f" else values.astype(np.float64)).ravel()
    if values.size == 0:
        return
    suffix = f" ({what})" if what else ""
    if not np.isfinite(values).all():
        nan = np.isnan(values)
        if nan.any():
            raise refuse(plugin, param, name, "nan", "is not a number" + suffix)
        raise refuse(plugin, param, name, _fmt(values[np.isinf(values)][0]), "is not finite" + suffix)
    # The plugin holds float32: 1e39 is a finite double and an infinite float32.
    big = np.abs(values) > FLOAT32_MAX
    if big.any():
        raise refuse(plugin, param, name, _fmt(values[big][0]), "overflows float32 (max 3.4e38)" + suffix)
    slack = tolerance * max(1.0, abs(param.high or 0.0), abs(param.low or 0.0))
    # Compared as float32 on both sides, as the plugin will hold value and bound: 1e-50 is 0
    # there, outside (0, 90], while 0.1 stays inside [0, 0.1].
    lo, hi = values.min(), values.max()
    lo32, hi32 = float(np.float32(lo)), float(np.float32(hi))
    problem = (f"is outside {param.range_text()}" if None not in (param.low, param.high) else
               "is negative" if param.low == 0 and not param.low_open else
               f"is not {param.range_text()}")
    low = None if param.low is None else float(np.float32(param.low))
    high = None if param.high is None else float(np.float32(param.high))
    if low is not None and (lo32 <= low if param.low_open else lo32 < low - slack):
        raise refuse(plugin, param, name, _fmt(lo) + ("" if _fmt(lo32) == _fmt(lo) else f" ({lo32:g} as float32)"),
                     problem + suffix)
    if high is not None and hi32 > high + slack:
        raise refuse(plugin, param, name, _fmt(hi), problem + suffix)


def texture_values(texture, uv) -> np.ndarray:
    """A texture's values (every channel; several wavelengths in spectral variants) at the
    uv points of an n x 2 numpy array."""
    import drjit as dr
    import mitsuba as mi

    def lookup(si):
        if mi.is_spectral:
            si.wavelengths = mi.Spectrum(450, 520, 590, 660)
        return texture.eval(si)

    if dr.is_jit_v(mi.Float):
        si = dr.zeros(mi.SurfaceInteraction3f, len(uv))
        si.uv = mi.Point2f(uv[:, 0], uv[:, 1])
        return np.ravel(np.array(lookup(si)))
    # Scalar variants take one point per call: about 0.1 s for 16k points.
    si = dr.zeros(mi.SurfaceInteraction3f)
    values = []
    for u, v in uv:
        si.uv = mi.Point2f(float(u), float(v))
        values.append(np.ravel(np.array(lookup(si))))
    return np.concatenate(values)


def _grid(n: int, m: int | None = None) -> np.ndarray:
    """uv points at the centres of an n x m grid of cells (the texel centres of a bitmap)."""
    m = m or n
    u, v = (np.arange(n) + 0.5) / n, (np.arange(m) + 0.5) / m
    return np.stack(np.meshgrid(u, v), axis=-1).reshape(-1, 2)


def texture_range(texture) -> tuple[float, float]:
    """(min, max) of a texture's values: at every texel of a bitmap, on a grid otherwise."""
    values = texture_samples(texture)
    return float(values.min()), float(values.max())


def texture_samples(texture) -> np.ndarray:
    """The values a texture takes, for validation.

    A bitmap is evaluated at every texel centre (at most 512 x 512 of them, evenly spread),
    so a single bad texel is found; other textures (checkerboard, ...) on a 64 x 64 grid,
    which sees every cell of a checkerboard.
    """
    import mitsuba as mi
    if "Bitmap" in texture.class_name():
        w, h = (int(x) for x in texture.resolution())
        return texture_values(texture, _grid(min(w, 512), min(h, 512)))
    return texture_values(texture, _grid(64))


def _parameter_values(obj):
    """Every floating-point number among an object's traversed parameters (data, value ...)."""
    import mitsuba as mi
    found = []
    for key, value in mi.traverse(obj).items():
        try:
            array = np.asarray(value)
        except (TypeError, ValueError, RuntimeError):
            continue
        if array.dtype.kind == "f":     # 8-bit texels cannot be NaN: not copied
            found.append(array.ravel())
    return np.concatenate(found) if found else np.zeros(0)


def _stores_values(texture) -> bool:
    """Whether a texture's traversed data are its values: bitmaps and constants in RGB and
    monochrome variants (spectral ones store upsampling coefficients instead)."""
    import mitsuba as mi
    return not mi.is_spectral and ("Bitmap" in texture.class_name()
                                   or not texture.is_spatially_varying())


def check_texture(plugin: str, param: Param, name: str, texture) -> None:
    """Refuse a texture whose parameters are not finite or whose values leave the range.

    Bitmaps and constants are checked on their data (every texel, no kernel); 8-bit texels
    decode into [0, 1] and need no range check where [0, 1] is allowed. Other textures
    (checkerboard, ...) and spectral variants are evaluated (texture_samples).
    """
    import mitsuba as mi
    kind = texture.class_name()
    label = "a bitmap texture's texel" if "Bitmap" in kind else f"a {kind} texture's value"
    # The raw data first: a NaN texel of a bitmap nested in a checkerboard is found here
    # even where the evaluation grid does not fall on it.
    raw = _parameter_values(texture)
    check_values(plugin, dataclasses.replace(param, low=None, high=None), name, raw, label)
    stored, key = mi.traverse(texture), "data" if "Bitmap" in kind else "value"
    if _stores_values(texture) and key in stored.keys():
        data = np.asarray(stored[key])
        if data.dtype.kind == "f":
            check_values(plugin, param, name, data, label, TEXTURE_TOLERANCE)
            return
        if param.allows(0.0) and param.allows(1.0):
            return
    check_values(plugin, param, name, texture_samples(texture), label, TEXTURE_TOLERANCE)


# ---------------------------------------------------------------------------------------
# Reading properties through the declarations
# ---------------------------------------------------------------------------------------

class Reader:
    """A plugin's Mitsuba Properties, read and validated through its declarations.

        read = Reader(props, "phong")
        kd = read.texture("diffuse_reflectance")       # default, kind and range declared
    """

    def __init__(self, props, plugin: str):
        self.props = props
        self.plugin = plugin

    def __contains__(self, name: str) -> bool:
        return name in self.props

    def param(self, name: str, **override) -> Param:
        param = find(self.plugin, name)
        return dataclasses.replace(param, **override) if override else param

    def _type(self, name):
        import mitsuba as mi
        return self.props.type(name), mi.Properties.Type

    def check(self, name: str, **override) -> None:
        """Validate a present property in whatever form it was given."""
        import mitsuba as mi
        if name not in self.props:
            return
        param = self.param(name, **override)
        kind, T = self._type(name)
        value = self.props[name]
        if kind in (T.Float, T.Integer):
            check_values(self.plugin, param, name, [float(value)])
        elif kind == T.Color:
            check_values(self.plugin, param, name, [float(v) for v in value])
        elif kind == T.Spectrum:
            what = "a uniform spectrum" if value.is_uniform() else "a spectrum's value"
            check_values(self.plugin, param, name, list(value.values), what)
        elif kind == T.Vector:
            check_values(self.plugin, param, name, [float(v) for v in value])
        elif kind == T.Transform:
            check_values(self.plugin, param, name, np.array(value.matrix), "a matrix entry")
        elif isinstance(value, mi.Texture):
            check_texture(self.plugin, param, name, value)

    def texture(self, name: str, **override):
        """A colour/float texture: bounded (get_texture) when the range ends at 1 or below,
        else unbounded (an exponent, a lobe weight)."""
        self.check(name, **override)
        param = self.param(name)
        reader = self.props.get_texture if param.high is not None and param.high <= 1 \
            else self.props.get_unbounded_texture
        return reader(name, param.default)

    def spectrum(self, name: str, default=None):
        """An emitted spectrum (intensity, ambient, fog colour); ``default`` None: absent -> None."""
        self.check(name)
        if name not in self.props:
            return None if default is None else self.props.get_emissive_texture(name, default)
        texture = self.props.get_emissive_texture(name)
        if texture.is_spatially_varying():
            raise ShadelabError(f"{self.plugin}: '{name}' must be a spectrum or RGB value, not a "
                                f"bitmap or other texture that varies over the surface")
        return texture

    def value(self, name: str, **override):
        """A float, int, bool or string property (its declared default when absent)."""
        param = self.param(name, **override)
        if name not in self.props:
            return param.default
        kind, T = self._type(name)
        expected = {"float": (T.Float, T.Integer), "int": (T.Integer,), "bool": (T.Bool,),
                    "string": (T.String,)}[param.kind]
        if kind not in expected:
            raise ShadelabError(f"{self.plugin}: {name} must be a {param.kind} "
                                f"({param.range_text()}), not a {kind.name.lower()}; "
                                f"give e.g. <{_XML_TAG[param.kind]} name=\"{name}\" value=\"...\"/>")
        value = self.props[name]
        if param.kind == "string":
            if param.choices and value not in param.choices:
                raise ShadelabError(f"{self.plugin}: {name} = '{value}' is unknown; "
                                    f"use one of {', '.join(param.choices)}")
            return value
        if param.kind == "bool":
            return bool(value)
        self.check(name, **override)
        return float(value) if param.kind == "float" else int(value)


def put_all(callback, plugin: str, values: dict) -> None:
    """traverse(): every held parameter (name -> value), flagged as its declaration says."""
    import mitsuba as mi
    for name, value in values.items():
        flags = mi.ParamFlags.Differentiable if find(plugin, name).differentiable \
            else mi.ParamFlags.NonDifferentiable
        callback.put(name, value, flags)


# ---------------------------------------------------------------------------------------
# The parameter tables of the site's plugin pages
# ---------------------------------------------------------------------------------------

def _default_text(param: Param) -> str:
    if param.default is None:
        return "—"
    if isinstance(param.default, bool):
        return str(param.default).lower()
    if isinstance(param.default, float):
        return _fmt(param.default)
    return str(param.default)


def parameter_table(plugin: str) -> str:
    """The plugin's parameters as one Markdown table, from its declarations: the table of its
    reference page (written by shadelab.docgen when the site is built)."""
    lines = ["| parameter | kind | allowed | default | ∂ | meaning |", "|---|---|---|---|---|---|"]
    for p in declarations(plugin):
        allowed = p.range_text() if p.kind in ("string", "bool") else (
            "finite" if p.range_text() == "any finite value" else p.range_text())
        doc = p.doc.replace("|", r"\|")      # a bare pipe (|n.l|) would end the cell
        lines.append(f"| `{p.name}` | {p.kind} | {allowed} | {_default_text(p)} | "
                     f"{'yes' if p.differentiable else ''} | {doc} |")
    return "\n".join(lines)
