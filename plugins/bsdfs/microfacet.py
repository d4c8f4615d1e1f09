"""Microfacet building blocks: distributions D, Smith masking-shadowing G, Fresnel F, sampling.

The microfacet BRDF (Cook-Torrance; Walter et al. 2007) is

    f(wi, wo) = F(wi.h) D(h) G(wi, wo, h) / (4 (n.wi)(n.wo)),    h = normalize(wi + wo)

Every factor is one small function below, named after its symbol in the literature (as
Filament's surface_brdf.fs does). All directions are in the local shading frame (n = +z,
the tangent is +x, so ``alpha_x`` is the roughness along the tangent). Inputs are Dr.Jit
arrays; nothing here needs a Mitsuba object, so the functions serve the plugins, the fitter
and tests alike. Conventions: a direction below the surface gets D = 0 and G = 0; every
division and ``pow`` is guarded, so hard cases (grazing angles, alpha -> 0) stay finite
with finite gradients; every term is written without catastrophic cancellation in float32
(sin^2 from h_x^2 + h_y^2, differences of nearly equal numbers rewritten as quotients), checked
against float64 transcriptions in tests/bsdfs/test_precision.py. The half vector (``half_vector_up``)
and the mirror direction (``reflect_about``) live in ``numerics``, shared with the Phong family.
"""
import drjit as dr
import mitsuba as mi

from shadelab.plugins.bsdfs.numerics import (
    COS_EPS, DIV_FLOOR, GTR1_MAX_A2, GTR1_MIN_A2, GTR1_SERIES_BELOW, MIN_NORMAL_Z, SQUARE_FLOOR,
    TINY_BASE, expm1, safe_div, sin2_theta)


# ---------------------------------------------------------------------------------------
# Normal distribution functions D(h), normalised so that  int D(h) (n.h) dh = 1
# ---------------------------------------------------------------------------------------
# Each takes the microfacet normal h itself, not cos(theta_h): near the peak sin^2(theta_h)
# must come from h_x^2 + h_y^2. As 1 - cos^2 it is lost in float32 (cos_theta_h rounds to a
# multiple of 6e-8, next to alpha^2 = 1e-6 at alpha = 0.001: 27 % error in D_GTR1).

def _one_plus_a2_minus_1_cos2(a2, h):
    """1 + (alpha^2 - 1) cos^2(theta_h), written alpha^2 cos^2 + sin^2 with sin^2 from h's
    components: the first form cancels near the normal (Filament's D_GGX avoids it likewise)."""
    return a2 * dr.square(h.z) + sin2_theta(h)


def D_GGX(alpha, h):
    """GGX / Trowbridge-Reitz (= GTR2), isotropic (Walter et al. 2007, eq. 33):
    D = alpha^2 / (pi ((alpha^2 - 1) cos^2 + 1)^2)."""
    a2 = dr.square(alpha)
    t = _one_plus_a2_minus_1_cos2(a2, h)
    return dr.select(h.z > 0, safe_div(a2, dr.pi * dr.square(t)), 0)


def D_GGX_aniso(alpha_x, alpha_y, h):
    """Anisotropic GGX (Burley 2012, eq. 13; Heitz 2014, eq. 85):
    D = 1 / (pi ax ay (hx^2/ax^2 + hy^2/ay^2 + hz^2)^2)."""
    t = dr.square(h.x / alpha_x) + dr.square(h.y / alpha_y) + dr.square(h.z)
    return dr.select(h.z > 0, safe_div(1, dr.pi * alpha_x * alpha_y * dr.square(t)), 0)


def gtr1_ratio(alpha):
    """(alpha^2 - 1) / ln(alpha^2), GTR1's normalisation, in [0, 1]: 1 at alpha = 1.

    ln(alpha^2) is 2 ln(alpha) (no rounding of alpha^2 inside the log); near alpha = 1,
    where both sides lose their digits, the Taylor series 1 + x/2 - x^2/12 (x = alpha^2 - 1)."""
    alpha = dr.minimum(alpha, 1)
    x = (alpha - 1) * (alpha + 1)   # alpha^2 - 1 without cancellation
    series = dr.abs(x) < GTR1_SERIES_BELOW
    log_a2 = 2 * dr.log(dr.select(series, 0.5, dr.maximum(alpha, TINY_BASE)))
    return dr.select(series, 1 + x * (0.5 - x / 12), x / log_a2)


def D_GTR1(alpha, h):
    """Generalized Trowbridge-Reitz with gamma = 1 (Burley 2012, eq. 4), the clearcoat lobe:
    D = (alpha^2 - 1) / (pi ln(alpha^2) (1 + (alpha^2 - 1) cos^2))."""
    a2 = dr.minimum(dr.square(alpha), 1)
    t = _one_plus_a2_minus_1_cos2(a2, h)
    return dr.select(h.z > 0, safe_div(gtr1_ratio(alpha), dr.pi * t), 0)


def D_Beckmann(alpha, h):
    """Beckmann (Walter et al. 2007, eq. 25):
    D = exp(-tan^2 / alpha^2) / (pi alpha^2 cos^4),  tan^2 = (h_x^2 + h_y^2) / h_z^2."""
    # In the log domain: the quotient of two underflowing terms near grazing stays finite.
    c2 = dr.maximum(dr.square(h.z), SQUARE_FLOOR)
    a2 = dr.maximum(dr.square(alpha), SQUARE_FLOOR)
    log_d = -sin2_theta(h) / (c2 * a2) - dr.log(dr.pi * a2) - 2 * dr.log(c2)
    return dr.select(h.z > 0, dr.exp(log_d), 0)


# ---------------------------------------------------------------------------------------
# Smith masking-shadowing for GGX (Heitz 2014, "Understanding the masking-shadowing function")
# ---------------------------------------------------------------------------------------

def _tan2_alpha(alpha_x, alpha_y, v):
    """alpha^2 tan^2(theta_v) for the anisotropic roughness projected onto v's azimuth."""
    xy = dr.square(alpha_x * v.x) + dr.square(alpha_y * v.y)
    return safe_div(xy, dr.maximum(dr.square(v.z), COS_EPS * COS_EPS))


def Lambda_GGX(alpha_x, alpha_y, v):
    """Smith's Lambda for GGX (Heitz 2014, eq. 86): (-1 + sqrt(1 + alpha^2 tan^2)) / 2,
    written alpha^2 tan^2 / (2 (1 + sqrt(1 + alpha^2 tan^2))): the difference would cancel
    for small alpha^2 tan^2 (Lambda ~ alpha^2 tan^2 / 4 near the normal)."""
    t = _tan2_alpha(alpha_x, alpha_y, v)
    return 0.5 * t / (1 + dr.sqrt(1 + t))


def _visible_side(v, h, two_sided=False):
    # A microfacet seen from v must face v on the same side as the macro-surface does; a
    # BRDF also needs v above the surface, a BSDF (two_sided) takes v on either side.
    same_side = dr.dot(v, h) * v.z > 0
    return same_side if two_sided else same_side & (v.z > 0)


def G1_Smith_GGX(alpha_x, alpha_y, v, h, two_sided=False):
    """Smith masking G1 = 1 / (1 + Lambda(v)) = 2 / (1 + sqrt(1 + alpha^2 tan^2)).
    ``two_sided``: v may lie below the surface (transmission, or seen from inside)."""
    g1 = 2 / (1 + dr.sqrt(1 + _tan2_alpha(alpha_x, alpha_y, v)))
    return dr.select(_visible_side(v, h, two_sided), g1, 0)


def G_Smith_separable(alpha_x, alpha_y, wi, wo, h, two_sided=False):
    """Separable masking-shadowing G = G1(wi) G1(wo) (used by Burley 2012 and principled)."""
    return (G1_Smith_GGX(alpha_x, alpha_y, wi, h, two_sided)
            * G1_Smith_GGX(alpha_x, alpha_y, wo, h, two_sided))


def G_Smith_correlated(alpha_x, alpha_y, wi, wo, h):
    """Height-correlated masking-shadowing G = 1 / (1 + Lambda(wi) + Lambda(wo))
    (Heitz 2014, eq. 99)."""
    g = 1 / (1 + Lambda_GGX(alpha_x, alpha_y, wi) + Lambda_GGX(alpha_x, alpha_y, wo))
    return dr.select(_visible_side(wi, h) & _visible_side(wo, h), g, 0)


# ---------------------------------------------------------------------------------------
# Fresnel
# ---------------------------------------------------------------------------------------

def schlick_weight(cos_theta):
    """(1 - cos)^5, the Schlick interpolation weight, with cos clamped to [0, 1]. 1 - cos is
    exact for cos >= 0.5 (Sterbenz), so the weight is as precise as the cosine given."""
    m = dr.clip(1 - cos_theta, 0, 1)
    return dr.square(dr.square(m)) * m


def F_Schlick(f0, cos_theta):
    """Schlick's approximation (Schlick 1994): F = f0 + (1 - f0) (1 - cos)^5.
    ``f0`` may be a colour (mi.Spectrum) or a Float."""
    return dr.lerp(f0, 1, schlick_weight(cos_theta))


def FT_dielectric(cos_theta_i, eta):
    """(F, T = 1 - F) of a dielectric interface, each without cancellation (F_dielectric,
    T_dielectric), in one evaluation."""
    outside = cos_theta_i >= 0
    # 1 - eta^2 and 1 / eta^2 of the side's eta, from the given eta: from inside, 1 - 1/eta^2
    # is (eta^2 - 1) / eta^2 (with a rounded 1/eta it would lose 1e-4 near the critical angle).
    eta2_minus_1 = (eta - 1) * (eta + 1)
    inv_eta2 = dr.rcp(dr.square(eta))
    one_minus_eta2 = dr.select(outside, -eta2_minus_1, eta2_minus_1 * inv_eta2)
    inv_eta2 = dr.select(outside, inv_eta2, dr.square(eta))
    eta = dr.select(outside, eta, dr.rcp(eta))
    c_i = dr.abs(cos_theta_i)
    s2_i = dr.fma(-c_i, c_i, 1)
    # c_t^2 = 1 - sin_i^2 / eta^2 = (c_i^2 - (1 - eta^2)) / eta^2: two positive terms for
    # eta > 1 (the first form cancels at grazing incidence when eta is near 1).
    c_t2 = (dr.square(c_i) - one_minus_eta2) * inv_eta2
    c_t = dr.sqrt(dr.maximum(c_t2, 0))
    d_s, d_p = dr.square(c_i + eta * c_t), dr.square(c_t + eta * c_i)
    r_s = safe_div(one_minus_eta2, d_s)
    r_p = safe_div(one_minus_eta2 * (1 - s2_i * (1 + dr.square(eta)) * inv_eta2), d_p)
    F = 0.5 * (dr.square(r_s) + dr.square(r_p))
    # 1 - r^2 = 4 eta c_i c_t / d for both polarisations: exact where F is near 1.
    T = 2 * eta * c_i * c_t * (safe_div(1, d_s) + safe_div(1, d_p))
    tir = c_t2 < 0
    return (dr.select(tir, 1, dr.select(F <= 0.5, F, 1 - T)),
            dr.select(tir, 0, dr.select(T <= 0.5, T, 1 - F)))


def F_dielectric(cos_theta_i, eta):
    """Exact unpolarised Fresnel reflectance of a dielectric interface, relative IOR eta =
    eta_t / eta_i for cos_theta_i >= 0 and 1 / eta from the other side (Mitsuba's ``fresnel``
    convention; Walter et al. 2007, eq. 22): F = (r_s^2 + r_p^2) / 2 with

        r_s = (c_i - eta c_t) / (c_i + eta c_t) = (1 - eta^2) / (c_i + eta c_t)^2
        r_p = (c_t - eta c_i) / (c_t + eta c_i) = (1 - eta^2) (1 - sin_i^2 (1 + eta^2) / eta^2)
                                                  / (c_t + eta c_i)^2

    The second forms (from c_t^2 = 1 - sin_i^2 / eta^2) do not cancel where c_i ~ eta c_t
    (eta near 1, e.g. principled's 1.001); mi.fresnel's first forms lose 1e-4 there. Where F
    is near 1 it is 1 - T_dielectric. sin_i^2 is the fused 1 - c_i^2. Total internal
    reflection gives 1, eta = 1 gives 0. Near the critical angle (eta < 1) F has a
    square-root singularity: there no float32 form is exact."""
    return FT_dielectric(cos_theta_i, eta)[0]


def T_dielectric(cos_theta_i, eta):
    """1 - F_dielectric without cancellation where F is near 1 (grazing incidence):
    (t_s + t_p) / 2 with 1 - r^2 = 4 eta c_i c_t / (c_i + eta c_t)^2, resp. (c_t + eta c_i)^2."""
    return FT_dielectric(cos_theta_i, eta)[1]


def f0_from_eta(eta):
    """Reflectance at normal incidence: ((eta - 1) / (eta + 1))^2."""
    return dr.square(safe_div(eta - 1, eta + 1))


# ---------------------------------------------------------------------------------------
# Geometry and sampling
# ---------------------------------------------------------------------------------------

def reflection_jacobian(wo, h):
    """dh/dwo for reflection, 1 / (4 |wo.h|) (Walter et al. 2007, eq. 14), guarded."""
    return safe_div(1, 4 * dr.abs(dr.dot(wo, h)))


def refraction_half_vector(wi, wo, eta):
    """The generalised half vector of refraction, normalize(wi + eta wo), turned into the
    upper hemisphere (Walter et al. 2007, eq. 16); eta = eta_o / eta_i along the path."""
    h = dr.normalize(wi + eta * wo)
    return dr.mulsign(h, h.z)


def refraction_jacobian(wi, wo, h, eta):
    """dh/dwo for refraction, eta^2 |wo.h| / (wi.h + eta wo.h)^2 (Walter et al. 2007, eq. 17),
    guarded."""
    return safe_div(dr.square(eta) * dr.abs(dr.dot(wo, h)),
                     dr.square(dr.dot(wi, h) + eta * dr.dot(wo, h)))


def f_transmission(T, D, G, wi, wo, h, eta):
    """The rough dielectric BTDF (Walter et al. 2007, eq. 21), without the cosine factor:
    |wi.h| |wo.h| / (|n.wi| |n.wo|)  eta^2 T D G / (wi.h + eta wo.h)^2, T = 1 - F.
    Its dh/dwo part is refraction_jacobian, so the two cannot disagree."""
    return safe_div(dr.abs(dr.dot(wi, h)) * T * D * G * refraction_jacobian(wi, wo, h, eta),
                     dr.abs(wi.z * wo.z))


def sample_vndf_GGX(wi, alpha_x, alpha_y, u):
    """Sample a GGX normal visible from wi (Heitz 2018, "Sampling the GGX Distribution of
    Visible Normals", listing 1). ``u`` is a mi.Point2f in [0, 1)^2; wi must be above the
    surface. Returns h with density pdf_vndf_GGX(wi, h, ...)."""
    # 1. The view direction in the hemisphere configuration (alpha = 1).
    vh = dr.normalize(mi.Vector3f(alpha_x * wi.x, alpha_y * wi.y, wi.z))
    # 2. An orthonormal basis around vh (T1 = x when vh is the normal).
    len2 = dr.square(vh.x) + dr.square(vh.y)
    inv_len = dr.rsqrt(dr.maximum(len2, DIV_FLOOR))
    t1 = dr.select(len2 > 0, mi.Vector3f(-vh.y * inv_len, vh.x * inv_len, 0),
                   mi.Vector3f(1, 0, 0))
    t2 = dr.cross(vh, t1)
    # 3. A point on the projected disk, warped to the visible half.
    r = dr.sqrt(u.x)
    sin_phi, cos_phi = dr.sincos(dr.two_pi * u.y)
    p1 = r * cos_phi
    s = 0.5 * (1 + vh.z)
    p2 = dr.lerp(dr.safe_sqrt(1 - dr.square(p1)), r * sin_phi, s)
    # 4. Reproject onto the hemisphere and back to the ellipsoid configuration.
    nh = p1 * t1 + p2 * t2 + dr.safe_sqrt(1 - dr.square(p1) - dr.square(p2)) * vh
    return dr.normalize(mi.Vector3f(alpha_x * nh.x, alpha_y * nh.y, dr.maximum(nh.z, MIN_NORMAL_Z)))


def pdf_vndf_GGX(wi, h, alpha_x, alpha_y):
    """Density of visible normals: D_wi(h) = G1(wi, h) max(0, wi.h) D(h) / (n.wi)."""
    return safe_div(G1_Smith_GGX(alpha_x, alpha_y, wi, h) * dr.maximum(dr.dot(wi, h), 0)
                     * D_GGX_aniso(alpha_x, alpha_y, h), wi.z)


def sample_GTR1(alpha, u):
    """Sample h with density D_GTR1(h) (n.h) (Burley 2012, appendix B.2, eq. 2):
    cos^2 theta_h = (1 - alpha^2^(1 - u)) / (1 - alpha^2), phi = 2 pi u'.

    sin^2 = 1 - cos^2 is formed directly, alpha^2 (alpha^2^(-u) - 1) / (1 - alpha^2) with
    expm1: as 1 - cos^2 it would round to a few values near the peak at high gloss."""
    a2 = dr.clip(dr.square(alpha), GTR1_MIN_A2, GTR1_MAX_A2)
    sin2 = dr.clip(a2 * expm1(-u.x * dr.log(a2)) / (1 - a2), 0, 1)
    sin_theta = dr.sqrt(sin2)
    sin_phi, cos_phi = dr.sincos(dr.two_pi * u.y)
    return mi.Vector3f(sin_theta * cos_phi, sin_theta * sin_phi, dr.sqrt(1 - sin2))


def pdf_GTR1(alpha, h):
    """Density of sample_GTR1 over microfacet normals: D_GTR1(h) (n.h)."""
    return D_GTR1(alpha, h) * dr.maximum(h.z, 0)
