"""cos^n spot light (`cosspot`): the course's spot light.

In its local frame the light sits at the origin and points along +z. With alpha the angle
between the axis and the emission direction, theta the cutoff angle and n the exponent,

    I(alpha) = 0                                           if cos(alpha) < cos(theta)
    I(alpha) = (cos^n(alpha) - cos(theta)) / (1 - cos(theta)) I_0     otherwise,

and the radiance arriving at a point P is I / |L - P|^2 (point-light law). For n > 1 the
bracket turns negative before the cone edge, where cos^n(alpha) < cos(theta); it is clamped
at 0, so the *effective* cone is cos(alpha) >= cos(theta)^(1/max(n, 1)). Its flux is

    Phi = 2 pi I_0 / (1 - cos theta) * [(1 - c_e^(n+1)) / (n + 1) - cos(theta) (1 - c_e)],
    c_e = cos(theta)^(1/max(n, 1))                                       (see `flux`).

`sample_ray` samples directions with density proportional to cos^n(alpha) inside the
effective cone (exactly invertible), so its weight I / pdf stays bounded for every n.

Precision: near a tiny cutoff (0.1 degrees: 1 - cos theta = 1.5e-6) float32 cosines lose
every digit that matters, so the model works with the versine s = 1 - cos(alpha), computed
from a direction as (x^2 + y^2) / (1 + z), and with log(cos) via log1p/expm1.

    <emitter type="cosspot">
        <rgb name="intensity" value="10"/>     <!-- I_0, radiant intensity on the axis -->
        <float name="exponent" value="8"/>     <!-- n >= 0, default 1 -->
        <float name="cutoff_angle" value="30"/>  <!-- theta in degrees, (0, 90], default 30 -->
        <transform name="to_world"> <lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/> </transform>
        <!-- or: <point name="position" .../> <point name="target" .../> -->
    </emitter>

Differentiable parameters: `intensity`, `exponent`, `cutoff_angle`.
"""
from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi

from shadelab.plugins.reader import Reader, put_all

from . import _point_light as pl
from . import cosspot_params

# The cutoff cosine is clamped at this from below so that log(cos theta) stays finite (and
# so do gradients) at a 90-degree cutoff; it changes I by at most 1e-7 I_0.
_MIN_COS_CUTOFF = 1e-7


def _log1p(x):
    """log(1 + x), accurate for tiny x (Dr.Jit has none; Goldberg's trick)."""
    u = 1.0 + x
    return dr.select(u == 1.0, x, dr.log(u) * x / dr.select(u == 1.0, 1.0, u - 1.0))


def _expm1(x):
    """exp(x) - 1, accurate for tiny x (Dr.Jit has none; Kahan's trick)."""
    u = dr.exp(x)
    safe = (u != 1.0) & (u != 0.0)
    return dr.select(u == 1.0, x,
                     dr.select(u == 0.0, -1.0, (u - 1.0) * x / dr.select(safe, dr.log(u), 1.0)))


def versine(d):
    """s = 1 - cos(alpha) of a unit local direction, without cancellation near the axis."""
    return dr.select(d.z > 0, (dr.square(d.x) + dr.square(d.y)) / dr.maximum(1.0 + d.z, 1.0), 1.0 - d.z)


class Cone:
    """The constants of the falloff for cutoff theta (radians) and exponent n.

    v = 1 - cos(theta), v_e = 1 - c_e (the effective cone), mass = 1 - c_e^(n+1).
    """

    def __init__(self, theta, n):
        self.n = n
        self.v = dr.maximum(2.0 * dr.square(dr.sin(0.5 * theta)), 1e-30)
        self.log_k = _log1p(-dr.minimum(self.v, 1.0 - _MIN_COS_CUTOFF))
        log_ce = self.log_k / dr.maximum(n, 1.0)
        self.v_e = -_expm1(log_ce)
        self.mass = -_expm1((n + 1.0) * log_ce)


def _log_cos(s):
    # Behind the light (s near 1) the falloff is 0 anyway; the clamp keeps log finite.
    return _log1p(-dr.minimum(s, 1.0 - _MIN_COS_CUTOFF))


def falloff(s, cone):
    """I / I_0 = max(cos^n - cos theta, 0) / (1 - cos theta) inside the cone, else 0."""
    # cos^n - cos theta = cos theta * (exp(n log cos - log cos theta) - 1)
    bracket = dr.exp(cone.log_k) * _expm1(cone.n * _log_cos(s) - cone.log_k)
    return dr.select(s <= cone.v, dr.maximum(bracket, 0.0) / cone.v, 0.0)


def pdf(s, cone):
    """Solid-angle density of `sample`: (n + 1) cos^n / (2 pi (1 - c_e^(n+1))) in the effective cone."""
    value = (cone.n + 1.0) * dr.exp(cone.n * _log_cos(s)) / (dr.two_pi * dr.maximum(cone.mass, 1e-30))
    return dr.select(s <= cone.v_e, value, 0.0)


def sample(u, cone):
    """A local direction with density `pdf` (cos^(n+1) uniform in [c_e^(n+1), 1]) and its versine."""
    w = (1.0 - u.x) * cone.mass              # 1 - cos^(n+1), uniform in [0, mass]
    s = -_expm1(_log1p(-w) / (cone.n + 1.0))
    s = dr.minimum(s, cone.v_e)              # rounding must not leave the cone
    sin_alpha = dr.sqrt(dr.maximum(s * (2.0 - s), 0.0))
    sin_phi, cos_phi = dr.sincos(dr.two_pi * u.y)
    return mi.Vector3f(sin_alpha * cos_phi, sin_alpha * sin_phi, 1.0 - s), s


def flux(cutoff_angle_deg: float, exponent: float, intensity: float = 1.0) -> float:
    """Analytic flux 2 pi int I(alpha) dcos(alpha) of the clamped falloff (float64, for checks)."""
    n = float(exponent)
    v = 2.0 * math.sin(0.5 * math.radians(cutoff_angle_deg)) ** 2     # 1 - cos theta
    k = 1.0 - v
    log_ce = math.log1p(-v) / max(n, 1.0) if v < 1 else -math.inf    # log c_e
    first = -math.expm1((n + 1.0) * log_ce) / (n + 1.0)              # int_{c_e}^1 c^n dc
    second = k * -math.expm1(log_ce)                                  # int_{c_e}^1 cos theta dc
    return 2.0 * math.pi * intensity * (first - second) / v


class CosSpot(pl.PointLight):
    """Spot light with the course's (cos^n alpha - cos theta) / (1 - cos theta) falloff."""

    NAME = "cosspot"
    PARAMS = cosspot_params.PARAMS     # declared in cosspot_params.py, beside this file

    def __init__(self, props):
        pl.PointLight.__init__(self, props, self.NAME)
        read = Reader(props, self.NAME)
        self.m_exponent = mi.Float(read.value("exponent"))
        self.m_cutoff_angle = mi.Float(read.value("cutoff_angle"))
        dr.make_opaque(self.m_exponent, self.m_cutoff_angle)

    def _cone(self):
        return Cone(dr.deg2rad(self.m_cutoff_angle), self.m_exponent)

    def local_intensity(self, d_local):
        return falloff(versine(d_local), self._cone())

    def local_pdf(self, d_local):
        return pdf(versine(d_local), self._cone())

    def sample_local(self, u):
        cone = self._cone()
        d_local, s = sample(u, cone)
        return d_local, falloff(s, cone), pdf(s, cone)

    def traverse(self, callback):
        pl.PointLight.traverse(self, callback)
        put_all(callback, self.NAME, {"exponent": self.m_exponent,
                                      "cutoff_angle": self.m_cutoff_angle})

    def parameters_changed(self, keys):
        dr.make_opaque(self.m_exponent, self.m_cutoff_angle)

    def to_string(self):
        return (f"CosSpot[exponent={self.m_exponent}, cutoff_angle={self.m_cutoff_angle}, "
                f"intensity={self.m_intensity}]")


PLUGINS = {"cosspot": CosSpot}
