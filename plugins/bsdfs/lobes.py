"""Cosine-power lobes: the math of the Phong, Blinn-Phong and Lafortune BRDFs.

Directions live in the local shading frame (normal = +z). ``wi`` points to the viewer
(Mitsuba's convention, the course's e) and ``wo`` to the light (the course's l). Both
are expected to be unit vectors in the upper hemisphere; every BRDF here is zero when
either lies on or below the horizon.

    Phong, physical  (Lafortune & Willems 1994, "modified Phong"):
        f = k_d / pi + k_s (p + 2) / (2 pi) max(0, r.l)^p,       r = reflect(e)
    Blinn-Phong, physical  (Blinn 1977; normalisation as in Akenine-Moeller et al., RTR):
        f = k_d / pi + k_s (q + 8) / (8 pi) max(0, n.h)^q,       h = (e + l) / |e + l|
    classic (the course / OpenGL formula I = k_d cos(Phi) + k_s cos^p(Theta) per light):
        f = k_d + k_s lobe / cos(theta_l)          -- not energy-conserving, no 1/pi
    Lafortune (Lafortune et al. 1997, "Non-linear approximation of reflectance functions"):
        f = k_d / pi + sum_i k_s,i max(0, l.C_i.e)^p_i

Parameters may be ``mi.Float`` or ``mi.Color3f``/``mi.Spectrum`` (per-channel values):
Dr.Jit broadcasts a Float against a colour. Every ``pow``, division and normalisation
is guarded so that the hard cases (horizon, exponent 0 or 1e4, zero vectors) give
finite values and finite gradients.

The sampling half of this module describes a cosine-power lobe around an axis a,
pdf(w) = (p + 1) / (2 pi) max(0, a.w)^p, which integrates to one over the hemisphere
around a; the plugins mix such lobes with cosine-weighted diffuse sampling.
"""
import drjit as dr
import mitsuba as mi

# The tolerances (one table, with their reasons) and the shared geometry live in numerics;
# they are re-exported here for the plugins built on this module.
from shadelab.plugins.bsdfs.numerics import (  # noqa: F401
    EPS, MAX_ALBEDO_ESTIMATE, TINY_BASE, half_vector_or_zero, log1m, one_minus_cos_theta,
    one_minus_dot, pow_one_minus, reflect_about, safe_normalize)


# ---------------------------------------------------------------------------- geometry

def reflect(w):
    """Mirror direction of w about the local normal +z: r = 2 (n.w) n - w (exact in float32).
    ``reflect_about(w, h)`` mirrors about any unit vector h."""
    return mi.Vector3f(-w.x, -w.y, w.z)


def front_facing(wi, wo):
    """Mask of pairs with both directions strictly above the horizon (front side only)."""
    return (wi.z > 0) & (wo.z > 0)


# ---------------------------------------------------------------------------- lobes

def cos_power(c, p):
    """max(0, c)^p, defined as 0 for c <= 0 (also when p = 0, where pow(0, 0) is NaN).

    For densities and estimates. The BRDF lobes below use cos_power_near_one: at c = cos(1e-5)
    the cosine itself rounds to 1 in float32, and c's rounding (6e-8) costs p 6e-8 of the
    value (6e-4 at p = 1e4).

    The base is clamped to TINY_BASE before pow, so value, d/dc and d/dp stay finite;
    the clamped branch is discarded by the select.
    """
    return dr.select(c > 0, dr.power(dr.maximum(c, TINY_BASE), p), 0.0)


def cos_power_near_one(x, p):
    """(1 - x)^p for 1 - x > 0, else 0: the cosine power given x = 1 - cos (computed without
    cancellation by the caller), as exp(p log(1 - x)). Finite value and gradients at p = 0
    and p = 1e4, at the peak (x = 0) and at the horizon (x = 1)."""
    return dr.select(x < 1, pow_one_minus(x, p), 0.0)


def phong_norm(p):
    """(p + 2) / (2 pi): makes the modified Phong lobe's albedo 1 at normal incidence."""
    return (p + 2.0) * (0.5 * dr.inv_pi)


def blinn_phong_norm(q):
    """(q + 8) / (8 pi), the usual approximation of the Blinn-Phong normalisation.

    It overshoots slightly: at normal incidence (theta_o = 2 theta_h, theta_h <= 45 deg) the
    lobe's albedo is (q + 8) [2 (1 - 2^-(q+4)/2) / (q + 4) - (1 - 2^-(q+2)/2) / (q + 2)]:
    1 at q = 0, at most 1.0752 (q = 9), 1 again for q -> infinity. So energy is conserved
    for k_d + BLINN_PHONG_OVERSHOOT k_s <= 1.
    """
    return (q + 8.0) * (0.125 * dr.inv_pi)


BLINN_PHONG_OVERSHOOT = 1.076


def phong_lobe(wi, wo, p):
    """max(0, r.wo)^p with r the mirror direction of wi; 1 - r.wo as |r - wo|^2 / 2."""
    return cos_power_near_one(one_minus_dot(reflect(wi), wo), p)


def blinn_phong_lobe(wi, wo, q):
    """max(0, n.h)^q with h the half vector of wi and wo; 1 - n.h from the components of
    wi + wo (no normalisation, no cancellation); 0 when wo = -wi."""
    m = wi + wo
    return dr.select(m.z > 0, cos_power_near_one(one_minus_cos_theta(m), q), 0.0)


def lafortune_lobe(wi, wo, cx, cy, cz, p):
    """max(0, cx wi.x wo.x + cy wi.y wo.y + cz wi.z wo.z)^p: a lobe with diagonal C.

    cx, cy, cz and p may each be a Float or a colour (per-channel lobes). C = diag(-1, -1, 1)
    is the Phong lobe; diag(-a, -a, b) with a > b moves the peak off-specular towards the
    horizon (Lafortune et al. 1997, Cz < -Cx = -Cy; a < b moves it towards the normal);
    cx, cy, cz > 0 reflect back towards the viewer (retro-reflection).

    With v = C wi and unit wi, wo: 1 - wo.v = |v - wo|^2 / 2 - sum_k (c_k^2 - 1) wi_k^2 / 2,
    both terms free of cancellation (c_k^2 - 1 as (c_k - 1)(c_k + 1); exactly 0 for the
    mirror lobe), so the lobe keeps its digits next to its peak at p = 1e4.
    """
    x = 0.5 * (dr.square(cx * wi.x - wo.x) + dr.square(cy * wi.y - wo.y)
               + dr.square(cz * wi.z - wo.z)) \
        - 0.5 * (_square_minus_one(cx) * dr.square(wi.x) + _square_minus_one(cy) * dr.square(wi.y)
                 + _square_minus_one(cz) * dr.square(wi.z))
    return cos_power_near_one(x, p)


def _square_minus_one(c):
    return (c - 1.0) * (c + 1.0)


def lafortune_lobe_matrix(wi, wo, M, p):
    """max(0, wo . (M wi))^p for a general mi.Matrix3f M (row-major, local frame).

    Convention l.C.e: the matrix acts on wi (the viewer direction e) and the result is
    dotted with wo (the light direction l), so the lobe peaks at wo along M wi, which is
    where the plugin samples it. Reciprocal only when M is symmetric; for diagonal M
    this is lafortune_lobe.

    Written (|v| / |wi|)^p (v_hat . wo)^p with v = M wi: the first factor from the ratio of
    squared lengths (exactly 1 for an orthogonal M such as the mirror), the second from
    |v_hat - wo|^2 / 2, so neither rounds to 1 next to the peak.
    """
    v = M @ wi
    length2 = dr.squared_norm(v)
    x = one_minus_dot(safe_normalize(v), wo)
    log_scale = 0.5 * dr.log(dr.maximum(length2, TINY_BASE) / dr.maximum(dr.squared_norm(wi), EPS))
    return dr.select((x < 1) & (length2 > 0), dr.exp(p * (log_scale + log1m(dr.minimum(x, 1)))), 0.0)


MODES = ("physical", "classic")


def _check_mode(mode):
    if mode not in MODES:
        raise ValueError(f"mode must be 'physical' or 'classic', not {mode!r}")


def diffuse_f(kd, mode="physical"):
    """The diffuse term: k_d / pi (physical) or k_d (classic, the course's k_d cos(Phi))."""
    _check_mode(mode)
    return kd if mode == "classic" else kd * dr.inv_pi


def _specular_f(ks, norm, lobe, wo, mode):
    _check_mode(mode)
    if mode == "classic":
        # The course's k_s cos^p(Theta) multiplies the light's intensity directly, while a
        # BRDF's reflected radiance is f E cos(theta_l): dividing by cos(theta_l) undoes it.
        return ks * lobe / dr.maximum(wo.z, EPS)
    return ks * norm * lobe


def phong_specular_f(wi, wo, ks, p, mode="physical"):
    """Specular term of phong_f (no front-side mask)."""
    return _specular_f(ks, phong_norm(p), phong_lobe(wi, wo, p), wo, mode)


def blinn_phong_specular_f(wi, wo, ks, q, mode="physical"):
    """Specular term of blinn_phong_f (no front-side mask)."""
    return _specular_f(ks, blinn_phong_norm(q), blinn_phong_lobe(wi, wo, q), wo, mode)


def phong_f(wi, wo, kd, ks, p, mode="physical"):
    """Phong BRDF f (without the cosine) for mode "physical" or "classic" (module docstring)."""
    f = diffuse_f(kd, mode) + phong_specular_f(wi, wo, ks, p, mode)
    return dr.select(front_facing(wi, wo), f, 0.0)


def blinn_phong_f(wi, wo, kd, ks, q, mode="physical"):
    """Blinn-Phong BRDF f (without the cosine) for mode "physical" or "classic"."""
    f = diffuse_f(kd, mode) + blinn_phong_specular_f(wi, wo, ks, q, mode)
    return dr.select(front_facing(wi, wo), f, 0.0)


def lafortune_lobe_value(wi, wo, lobe):
    """One lobe of lafortune_f (a dict described there), without k_s."""
    if "matrix" in lobe:
        return lafortune_lobe_matrix(wi, wo, lobe["matrix"], lobe["exponent"])
    return lafortune_lobe(wi, wo, lobe["cx"], lobe["cy"], lobe["cz"], lobe["exponent"])


def lafortune_f(wi, wo, kd, lobes):
    """Lafortune BRDF f = k_d / pi + sum_i k_s,i lobe_i (without the cosine).

    ``lobes`` is a list of dicts, one per lobe: ``{"ks", "cx", "cy", "cz", "exponent"}``
    for a diagonal C, or ``{"ks", "matrix", "exponent"}`` with an mi.Matrix3f (convention
    of lafortune_lobe_matrix). Each value may be a Float or a colour.
    """
    f = kd * dr.inv_pi
    for lobe in lobes:
        f = f + lobe["ks"] * lafortune_lobe_value(wi, wo, lobe)
    return dr.select(front_facing(wi, wo), f, 0.0)


# ---------------------------------------------------------------------------- sampling

def square_to_cos_power(u, p):
    """Direction around +z with density (p + 1) / (2 pi) cos^p(alpha) (p: Float).

    Inverts the cdf 1 - cos^(p+1): cos(alpha) = u^(1/(p+1)). Mitsuba's warp module has
    only the p = 1 case (square_to_cosine_hemisphere), hence this one.
    """
    cos_alpha = dr.power(dr.maximum(u.x, TINY_BASE), dr.rcp(p + 1.0))
    sin_alpha = dr.safe_sqrt(1.0 - cos_alpha * cos_alpha)
    sin_phi, cos_phi = dr.sincos(dr.two_pi * u.y)
    return mi.Vector3f(sin_alpha * cos_phi, sin_alpha * sin_phi, cos_alpha)


def cos_power_pdf(cos_alpha, p):
    """Density of square_to_cos_power at a direction whose cosine to the axis is cos_alpha."""
    return (p + 1.0) * (0.5 * dr.inv_pi) * cos_power(cos_alpha, p)


def cos_power_integral(p):
    """Integral of max(0, cos(alpha))^p over the sphere: 2 pi / (p + 1)."""
    return dr.two_pi / (p + 1.0)


def clamp_albedo_estimate(a):
    """Keeps a lobe's albedo estimate in [0, MAX_ALBEDO_ESTIMATE] (finite mixture weights)."""
    return dr.clip(a, 0.0, MAX_ALBEDO_ESTIMATE)
