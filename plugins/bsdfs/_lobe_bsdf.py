"""Plumbing shared by the lobe BSDFs (phong, blinnphong, lafortune).

A lobe BSDF is a diffuse term plus specular lobes. Each plugin says three things:
``_params`` (its textures evaluated at the hit), ``_terms`` (the diffuse f and each
lobe's f, from the math in lobes.py) and ``_mixture`` (how to sample it: the diffuse
albedo and one ``SamplingLobe`` per specular lobe). This class turns them into
``sample``, ``eval``, ``pdf``, ``eval_pdf`` and ``eval_diffuse_reflectance``, all through
one helper, ``_eval_pdf``, so that they cannot disagree.

Sampling is a one-sample mixture (Veach's balance heuristic, as in Mitsuba's plastic):
``sample1`` picks the diffuse term (cosine-weighted hemisphere, exactly as Mitsuba's
``diffuse``) or a lobe with probability proportional to its estimated albedo; the pdf
is the whole mixture, so the weight f cos / pdf is the same whichever term was picked.
"""
from __future__ import annotations

from typing import NamedTuple

import drjit as dr
import mitsuba as mi

from shadelab.plugins.reader import Reader, put_all

from . import lobes, phong_params
from .numerics import as_point2, as_vector


class SamplingLobe(NamedTuple):
    """A cosine-power lobe used to sample one specular term.

    ``axis`` (unit) is the lobe's centre: the mirror direction (Phong), the normal for
    a lobe over the half vector (Blinn-Phong, ``over_half_vector=True``), or
    normalize(C wi) (Lafortune). ``albedo`` is the estimate that sets its mixture weight.
    """
    albedo: mi.Float
    axis: mi.Vector3f
    exponent: mi.Float
    over_half_vector: bool = False


def sample_lobe(lobe: SamplingLobe, wi, u):
    """A direction wo drawn from the lobe (density lobe_pdf)."""
    w = mi.Frame3f(lobe.axis).to_world(lobes.square_to_cos_power(u, lobe.exponent))
    return lobes.reflect_about(wi, w) if lobe.over_half_vector else w


def lobe_pdf(lobe: SamplingLobe, wi, wo):
    """Solid-angle density of sample_lobe at wo."""
    if not lobe.over_half_vector:
        return lobes.cos_power_pdf(dr.dot(lobe.axis, wo), lobe.exponent)
    h = lobes.half_vector_or_zero(wi, wo)
    wi_dot_h = dr.dot(wi, h)
    # Jacobian of wo = reflect(wi, h): d(omega_h) / d(omega_o) = 1 / (4 wi.h).
    pdf = lobes.cos_power_pdf(dr.dot(lobe.axis, h), lobe.exponent) / dr.maximum(4.0 * wi_dot_h, lobes.EPS)
    return dr.select(wi_dot_h > 0, pdf, 0.0)


def channel_mean(value):
    """Mean over colour channels (a Float stays a Float): drives mixture weights.

    A colour is one level deeper than mi.Float, which is 1 in JIT variants and 0 (a Python
    float) in scalar ones, where a Color3f has depth 1 like a JIT Float.
    """
    return dr.mean(value, axis=0) if dr.depth_v(value) > dr.depth_v(mi.Float) else value


def opaque(value):
    """A literal parameter made opaque: a ``mi.Float`` attribute holding a literal is resized
    in place by an expression such as ``x * self.p`` (Dr.Jit 1.5), which ``dr.make_opaque`` prevents."""
    dr.make_opaque(value)
    return value


class LobeBSDF(mi.BSDF):
    """Base class: a diffuse term and ``n_lobes`` glossy lobes, front side only.

    A model class provides four methods, which everything here is built from:

    - ``_params(si, active)``: its parameters evaluated at si (textures looked up once);
    - ``_terms(params, wi, wo)``: (diffuse f, [f of each lobe]) without the cosine, for unit
      wi and wo;
    - ``_mixture(params, wi)``: (estimated diffuse albedo, [SamplingLobe for each lobe]);
    - ``_diffuse_albedo(params)``: hemispherical albedo of the diffuse term
      (eval_diffuse_reflectance).
    """

    def __init__(self, props, n_lobes):
        mi.BSDF.__init__(self, props)
        self._component_types = [mi.BSDFFlags.DiffuseReflection] + [mi.BSDFFlags.GlossyReflection] * n_lobes
        self.m_components = [t | mi.BSDFFlags.FrontSide for t in self._component_types]
        flags = mi.BSDFFlags.FrontSide
        for t in self._component_types:
            flags = flags | t
        self.m_flags = flags

    # -- the shared helper ------------------------------------------------------------
    def mixture_weights(self, ctx, params, wi):
        """Mixture weights of the diffuse term and each lobe; disabled components get 0.

        Public: the weights by which ``sample`` picks a term and ``pdf`` mixes them, which a
        subclass may replace (benchmarks/bench_lobes.py samples by the diffuse term alone).
        """
        diffuse_albedo, sampling = self._mixture(params, wi)
        albedos = [lobes.clamp_albedo_estimate(diffuse_albedo)] + \
                  [lobes.clamp_albedo_estimate(lobe.albedo) for lobe in sampling]
        albedos = [a if self._enabled(ctx, i) else mi.Float(0.0) for i, a in enumerate(albedos)]
        total = sum(albedos[1:], albedos[0])
        # Nothing to reflect (k_d = k_s = 0): sample the diffuse term, f is 0 anyway.
        weights = [dr.select(total > 0, a / dr.maximum(total, lobes.EPS), 1.0 if i == 0 else 0.0)
                   for i, a in enumerate(albedos)]
        return weights, sampling

    def _enabled(self, ctx, component):
        return ctx.is_enabled(self._component_types[component], component)

    def _eval_pdf(self, ctx, params, wi, wo, weights, sampling, active):
        """f cos(theta_o) and the mixture pdf at wo; the one place both are computed."""
        active = active & lobes.front_facing(wi, wo)
        diffuse_f, lobe_fs = self._terms(params, wi, wo)
        f = diffuse_f if self._enabled(ctx, 0) else 0.0 * diffuse_f
        for i, lobe_f in enumerate(lobe_fs):
            if self._enabled(ctx, i + 1):
                f = f + lobe_f
        pdf = weights[0] * dr.inv_pi * wo.z
        for weight, lobe in zip(weights[1:], sampling):
            pdf = pdf + weight * lobe_pdf(lobe, wi, wo)
        return dr.select(active, f * wo.z, 0.0), dr.select(active, pdf, 0.0)

    def _setup(self, ctx, si, active):
        params = self._params(si, active)
        wi = lobes.safe_normalize(si.wi)
        weights, sampling = self.mixture_weights(ctx, params, wi)
        return params, wi, weights, sampling

    # -- Mitsuba's interface ----------------------------------------------------------
    def sample(self, ctx, si, sample1, sample2, active=True):
        sample2 = as_point2(sample2)   # a list, as the C++ plugins accept
        params, wi, weights, sampling = self._setup(ctx, si, active)

        # 1. Pick a term with sample1 (cdf over the weights), draw wo from it with sample2.
        wo = mi.warp.square_to_cosine_hemisphere(sample2)
        sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
        component = mi.UInt32(0)
        cdf = weights[0]
        for i, (weight, lobe) in enumerate(zip(weights[1:], sampling)):
            chosen = (sample1 >= cdf) & (weight > 0)
            wo = dr.select(chosen, sample_lobe(lobe, wi, sample2), wo)
            sampled_type = dr.select(chosen, mi.UInt32(+mi.BSDFFlags.GlossyReflection), sampled_type)
            component = dr.select(chosen, mi.UInt32(i + 1), component)
            cdf = cdf + weight

        # 2. Weight by the whole mixture's pdf.
        wo = lobes.safe_normalize(wo)
        value, pdf = self._eval_pdf(ctx, params, wi, wo, weights, sampling, active)
        bs = dr.zeros(mi.BSDFSample3f)
        bs.wo = wo
        bs.pdf = pdf
        bs.eta = 1.0
        bs.sampled_type = sampled_type
        bs.sampled_component = component
        valid = active & (pdf > 0)
        return bs, dr.select(valid, value / dr.maximum(pdf, lobes.EPS), 0.0)

    def eval(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[0]

    def pdf(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[1]

    def eval_pdf(self, ctx, si, wo, active=True):
        params, wi, weights, sampling = self._setup(ctx, si, active)
        wo = lobes.safe_normalize(as_vector(wo))   # a list, as the C++ plugins accept
        return self._eval_pdf(ctx, params, wi, wo, weights, sampling, active)

    def eval_diffuse_reflectance(self, si, active=True):
        return self._diffuse_albedo(self._params(si, active))


class PhongFamilyBSDF(LobeBSDF):
    """The parameters phong and blinnphong share: k_d, k_s, the exponent and the mode.

    A subclass supplies ``_specular_f(params, wi, wo)`` and ``_sampling_lobe(params, wi)``.
    """

    NAME = "phong"          # the XML type, whose declarations are read
    PARAMS = phong_params.PARAMS       # declared in phong_params.py, beside this file

    def __init__(self, props):
        LobeBSDF.__init__(self, props, n_lobes=1)
        read = Reader(props, self.NAME)
        self.mode = read.value("mode")
        # Classic mode is no energy-conserving model: any reflectance >= 0.
        reflectance = {} if self.mode == "physical" else {"high": None}
        self.kd = read.texture("diffuse_reflectance", **reflectance)
        self.ks = read.texture("specular_reflectance", **reflectance)
        # Unbounded: an exponent is no reflectance (bitmaps for it need raw=true, linear).
        self.exponent = read.texture("exponent")
        # Mitsuba 0.6's fixed share of specular samples; None: from the albedo estimates.
        self.specular_sampling_weight = read.value("specular_sampling_weight")

    def _params(self, si, active):
        return {"kd": self.kd.eval(si, active), "ks": self.ks.eval(si, active),
                # Bilinear lookups of a non-negative texture cannot go below 0; the clamp
                # keeps a hand-edited exponent from turning pow into Inf.
                "exponent": dr.maximum(self.exponent.eval_1(si, active), 0.0)}

    def _terms(self, params, wi, wo):
        return lobes.diffuse_f(params["kd"], self.mode), [self._specular_f(params, wi, wo)]

    def _mixture(self, params, wi):
        lobe = self._sampling_lobe(params, wi)
        w = self.specular_sampling_weight
        if w is None:
            return channel_mean(self._diffuse_albedo(params)), [lobe]
        return mi.Float(1.0 - w), [lobe._replace(albedo=mi.Float(w))]

    def _diffuse_albedo(self, params):
        # Classic f_d = k_d (no 1/pi) reflects pi k_d.
        return params["kd"] * (dr.pi if self.mode == "classic" else 1.0)

    def traverse(self, callback):
        put_all(callback, self.NAME, {"diffuse_reflectance": self.kd,
                                             "specular_reflectance": self.ks,
                                             "exponent": self.exponent})

    def parameters_changed(self, keys):
        pass

    def to_string(self):
        return (f"{type(self).__name__}[mode={self.mode}, diffuse_reflectance={self.kd}, "
                f"specular_reflectance={self.ks}, exponent={self.exponent}]")
