"""Blinn-Phong BSDF (``blinnphong``): a diffuse term plus a cosine-power lobe over the half vector.

    physical (default, Blinn 1977; normalisation as in Akenine-Moeller et al., RTR):
        f = k_d / pi + k_s (q + 8) / (8 pi) max(0, n.h)^q,     h = (e + l) / |e + l|
    classic (the course / OpenGL formula with (n.h)^q in place of cos^p(Theta)):
        f = k_d + k_s max(0, n.h)^q / cos(theta_l)

Physical mode is reciprocal; its usual normalisation (q + 8) / (8 pi) is an approximation
that overshoots by up to 7.5 % (lobes.blinn_phong_norm), so energy is conserved for
k_d + 1.076 k_s <= 1. Classic mode is not energy-conserving: it reproduces the textbook
and GLSL pictures (see ``phong``).

    <bsdf type="blinnphong">
        <rgb name="diffuse_reflectance" value="0.1, 0.1, 0.5"/>
        <float name="specular_reflectance" value="0.3"/>
        <float name="exponent" value="100"/>
        <string name="mode" value="physical"/>
    </bsdf>

Sampled as a mixture of cosine-weighted diffuse sampling and a cosine-power distribution
of half vectors around the normal (pdf_o = pdf_h / (4 e.h)), weighted by estimated albedos.
Front side only; wrap in ``twosided``.
"""
import mitsuba as mi

from . import lobes, phong_params

from ._lobe_bsdf import PhongFamilyBSDF, SamplingLobe, channel_mean


class BlinnPhongBSDF(PhongFamilyBSDF):
    """Blinn-Phong (``mode`` physical or classic); parameters as in the module docstring."""

    NAME = "blinnphong"
    PARAMS = phong_params.PARAMS       # declared in phong_params.py, beside this file

    def _specular_f(self, params, wi, wo):
        return lobes.blinn_phong_specular_f(wi, wo, params["ks"], params["exponent"], self.mode)

    def _sampling_lobe(self, params, wi):
        q = params["exponent"]
        ks = channel_mean(params["ks"])
        # In classic mode the bare lobe integrates over wo to about 4 cos(theta_e) times its
        # integral over h (the Jacobian 4 e.h at h ~ n).
        albedo = ks * wi.z * (4.0 * lobes.cos_power_integral(q) if self.mode == "classic" else 1.0)
        return SamplingLobe(albedo, mi.Vector3f(0.0, 0.0, 1.0), q, over_half_vector=True)


PLUGINS = {"blinnphong": BlinnPhongBSDF}
