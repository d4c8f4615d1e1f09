"""Phong BSDF (``phong``): a diffuse term plus a cosine-power lobe around the mirror direction.

    physical (default, Lafortune & Willems 1994, the normalised "modified Phong"):
        f = k_d / pi + k_s (p + 2) / (2 pi) max(0, r.l)^p,     r = reflect(e)
    classic (the course / OpenGL formula I = k_d I_a + sum_j (k_d cos(Phi_j) + k_s cos^p(Theta_j)) I_j):
        f = k_d + k_s max(0, r.l)^p / cos(theta_l)

Physical mode conserves energy for k_d + k_s <= 1 and is reciprocal. Classic mode is
neither: it has no 1/pi and divides by the light's cosine so that a light of irradiance
E gives exactly k_d E cos(Phi) + k_s E cos^p(Theta), the textbook and GLSL pictures
(theta_l is the angle of Mitsuba's wo, the light side in radiance transport).

    <bsdf type="phong">
        <rgb name="diffuse_reflectance" value="0.5, 0.1, 0.1"/>   <!-- k_d, or a texture -->
        <float name="specular_reflectance" value="0.2"/>          <!-- k_s, or a texture -->
        <float name="exponent" value="30"/>                       <!-- p, or a raw texture -->
        <string name="mode" value="physical"/>                    <!-- or "classic" -->
    </bsdf>

Sampled as a mixture of cosine-weighted diffuse sampling and a cosine-power lobe around
r, weighted by their estimated albedos (k_d and k_s cos(theta_e)); with k_s = 0 it samples
and weights exactly as Mitsuba's ``diffuse``. Front side only; wrap in ``twosided``.
"""
from . import lobes, phong_params

from ._lobe_bsdf import PhongFamilyBSDF, SamplingLobe, channel_mean


class PhongBSDF(PhongFamilyBSDF):
    """Phong (``mode`` physical or classic); parameters as in the module docstring."""

    NAME = "phong"
    PARAMS = phong_params.PARAMS       # declared in phong_params.py, beside this file

    def _specular_f(self, params, wi, wo):
        return lobes.phong_specular_f(wi, wo, params["ks"], params["exponent"], self.mode)

    def _sampling_lobe(self, params, wi):
        p = params["exponent"]
        ks = channel_mean(params["ks"])
        # Albedo of the lobe: about k_s cos(theta_e) when normalised (the part of the lobe
        # below the horizon and the cosine shrink it at grazing angles), k_s 2 pi / (p + 1)
        # in classic mode, where f cos(theta_l) is the bare lobe.
        albedo = ks * (lobes.cos_power_integral(p) if self.mode == "classic" else wi.z)
        return SamplingLobe(albedo, lobes.reflect(wi), p)


PLUGINS = {"phong": PhongBSDF}
