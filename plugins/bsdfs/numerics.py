"""The one table of tolerances the BSDF math uses, and the guarded float32 operations built on it.

Shared by ``lobes`` (Phong family), ``microfacet`` and ``disney_math``; nothing here needs a
Mitsuba plugin object. Every constant says why it has its value. Each function is written to
avoid catastrophic cancellation in float32 (the precision tests in tests/bsdfs/test_precision.py
compare them with float64 transcriptions of the papers' formulas):

- 1 - cos(angle between a and b) is |a - b|^2 / 2, not 1 - a.b: near a = b the dot product
  rounds to 1 (cos(1e-5) = 1 in float32) and the difference keeps every digit. Scale errors
  of near-unit inputs (|a| = 1 + 1e-7) change it only relatively.
- 1 - cos(theta) of a vector v is (v_x^2 + v_y^2) / (|v| (|v| + v_z)) from its components.
- log(1 - x) and exp(x) - 1 use Goldberg's and Kahan's correction (Goldberg 1991, "What every
  computer scientist should know about floating-point arithmetic", thm. 4), since Dr.Jit 1.5
  has no log1p / expm1.
"""
import drjit as dr
import mitsuba as mi

# ---------------------------------------------------------------------------------------
# Tolerances, each with its reason
# ---------------------------------------------------------------------------------------

# Smallest denominator of a guarded division: far below any value a BSDF produces and far
# above float32's smallest normal (1.2e-38), so the quotient of two zeros is 0, not NaN.
DIV_FLOOR = 1e-30
# Smallest squared length normalised, and floor of mixture-weight sums and pdfs: a zero
# vector normalises to the zero vector (not NaN), an all-zero mixture gets finite weights.
EPS = 1e-12
# Smallest cosine used in a denominator (squared: COS_EPS^2 = 1e-24, still > DIV_FLOOR):
# keeps tan^2 finite at exactly grazing directions.
COS_EPS = 1e-12
# Smallest base handed to pow or log: log2(1e-30) is finite, so are pow's value and gradients.
TINY_BASE = 1e-30
# Floor of a squared cosine or alpha inside Beckmann's log-domain D: ln(1e-20) = -46 keeps
# exp(-tan^2 / alpha^2) / cos^4 finite where both parts underflow (exactly grazing h).
SQUARE_FLOOR = 1e-20
# Largest f0 = 0.08 specular turned into an IOR, (1 + sqrt(f0)) / (1 - sqrt(f0)): 0.99 is
# eta = 399, far beyond any material, and keeps the denominator >= 0.005.
MAX_F0_FOR_ETA = 0.99
# Largest value of one lobe's estimated albedo used for mixture weights: a Lafortune lobe
# with |C wi| > 1 grows like |C wi|^p and would otherwise overflow the weights.
MAX_ALBEDO_ESTIMATE = 1e6
# Floor of a probability total or a luminance before dividing by it: 1e-20 keeps the
# quotient below 1e20 (finite in float32) where the numerator is at most 1.
PROB_FLOOR = 1e-20
# Floor of n.wi + n.wo in Burley's fake subsurface (1 / (n.l + n.v)): the active set has the
# sum > 0; the floor keeps the masked-out rest finite for gradients.
COS_SUM_FLOOR = 1e-7
# Least z of a sampled microfacet normal: keeps it strictly in the upper hemisphere.
MIN_NORMAL_Z = 1e-7
# GTR1's alpha^2 is clipped to [GTR1_MIN_A2, GTR1_MAX_A2] where its sampler divides by
# 1 - alpha^2 or takes ln(alpha^2): 1e-12 is alpha = 1e-6, far below the plugin's 0.001;
# 0.9999 keeps 1 - alpha^2 >= 1e-4 (alpha = 1 is the uniform D, sampled as alpha^2 = 0.9999).
GTR1_MIN_A2 = 1e-12
GTR1_MAX_A2 = 0.9999
# Below this |alpha^2 - 1|, (alpha^2 - 1) / ln(alpha^2) uses its Taylor series
# 1 + x/2 - x^2/12 (x = alpha^2 - 1): truncation error x^3/24 < 5e-11, where the quotient
# would divide two numbers of a few significant digits.
GTR1_SERIES_BELOW = 1e-3


# ---------------------------------------------------------------------------------------
# Guarded scalar operations
# ---------------------------------------------------------------------------------------

def safe_div(a, b):
    """a / b for b >= 0, the denominator floored at DIV_FLOOR."""
    return a / dr.maximum(b, DIV_FLOOR)


def log1m(x):
    """log(1 - x) for x < 1 without cancellation (Goldberg 1991, thm. 4): with u = 1 - x
    rounded, log(u) x / (1 - u) is exact to a few ulps even where u rounds to 1."""
    u = 1 - x
    exact = u == 1
    # The guarded denominator and base keep the discarded branch (and its gradient) finite.
    return dr.select(exact, -x, dr.log(dr.maximum(u, TINY_BASE)) * x
                     / dr.select(exact, 1, 1 - u))


def expm1(x):
    """exp(x) - 1 without cancellation (Kahan's correction): with u = exp(x) rounded,
    (u - 1) x / log(u) is exact to a few ulps even where u rounds to 1."""
    u = dr.exp(x)
    exact = u == 1
    return dr.select(exact, x, (u - 1) * x / dr.select(exact, 1, dr.log(dr.maximum(u, TINY_BASE))))


def pow_one_minus(x, p):
    """(1 - x)^p for x <= 1 as exp(p log(1 - x)): no cancellation when 1 - x rounds to 1
    (a cosine 1e-5 rad from its peak) and no overflow of the base's rounding at p = 1e4."""
    return dr.exp(p * log1m(dr.minimum(x, 1)))


# ---------------------------------------------------------------------------------------
# Vectors in the local shading frame (normal +z)
# ---------------------------------------------------------------------------------------

def safe_normalize(v):
    """v / |v|, or the zero vector when |v| = 0 (instead of NaN)."""
    return v * dr.rsqrt(dr.maximum(dr.squared_norm(v), EPS))


def one_minus_dot(a, b):
    """1 - cos of the angle between near-unit vectors a and b, as |a - b|^2 / 2: exact where
    a.b rounds to 1. In [0, 2]; 1 at right angles."""
    return 0.5 * dr.squared_norm(a - b)


def sin2_theta(v):
    """v_x^2 + v_y^2: sin^2(theta) of a unit v from its components (1 - v_z^2 cancels)."""
    return dr.square(v.x) + dr.square(v.y)


def one_minus_cos_theta(v):
    """1 - cos(theta) of any vector v (not necessarily unit): (v_x^2 + v_y^2) / (|v| (|v| + v_z))
    in the upper hemisphere, where 1 - v_z / |v| would cancel; 1 - v_z / |v| below it."""
    r = dr.norm(v)
    upper = safe_div(sin2_theta(v), r * (r + v.z))
    return dr.select(v.z >= 0, upper, 1 - safe_div(v.z, r))


def reflect_about(w, h):
    """Mirror direction of w about the unit vector h: 2 (w.h) h - w."""
    return 2 * dr.dot(w, h) * h - w


def half_vector_or_zero(wi, wo):
    """h = (wi + wo) / |wi + wo|, not reoriented; the zero vector when wo = -wi."""
    return safe_normalize(wi + wo)


def half_vector_up(wi, wo):
    """h = (wi + wo) / |wi + wo| turned into the upper hemisphere (the microfacet normal of a
    reflection, wherever wi and wo are); the zero vector when wo = -wi."""
    h = half_vector_or_zero(wi, wo)
    return dr.mulsign(h, h.z)


def as_vector(v):
    """A direction given as a Python list, tuple or numpy array as mi.Vector3f, as Mitsuba's
    C++ plugins convert it through their bindings; a Dr.Jit vector passes unchanged."""
    return v if dr.is_array_v(v) else mi.Vector3f(v)


def as_point2(u):
    """A 2D sample given as a Python sequence as mi.Point2f; a Dr.Jit value unchanged."""
    return u if dr.is_array_v(u) else mi.Point2f(u)
