"""Where an image fit of a model starts: the model's own defaults, never the replaced BSDF.

``start_dict(model, lobes, restart)`` is a ``mi.load_dict`` dictionary of the model with
every fitted parameter given explicitly (colours as RGB, so that each is fitted per
channel); restarts start from distinct points, as :func:`shadelab.fit.fit`'s do (the
same (roughness, metallic) cycle for Disney, the same Lafortune lobe kinds).
``default_names(model, lobes)`` is what is fitted when the user names nothing.
"""
from __future__ import annotations

import math

from shadelab.errors import ShadelabError

from .models import LOBE_KINDS, Disney

MODELS = ("phong", "blinnphong", "lafortune", "disney", "principled")
# Disney's scalar parameters as fit() fits them; principled calls subsurface flatness.
DISNEY_SCALARS = Disney.SCALARS
PRINCIPLED_SCALARS = tuple("flatness" if k == "subsurface" else k for k in Disney.SCALARS)
# Exponents of the Phong family's restarts: broad to sharp.
PHONG_EXPONENTS = (10.0, 50.0, 200.0, 1000.0)
# Lafortune's diffuse start per restart: an image does not say how much of the light the
# lobes reflect, so restarts try a dim, a middle and a bright base.
LAFORTUNE_KD = (0.2, 0.05, 0.4)


def _rgb(v):
    return {"type": "rgb", "value": [float(v)] * 3}


def check_model(model: str, lobes: int) -> None:
    if model not in MODELS:
        raise ShadelabError(f"unknown model '{model}': choose one of {', '.join(MODELS)} "
                            "(or none, to fit the BSDF in the scene)")
    if model == "lafortune" and int(lobes) < 1:
        raise ShadelabError(f"a Lafortune fit needs at least one lobe, not {lobes}")


def default_names(model: str, lobes: int = 2) -> list[str]:
    if model in ("phong", "blinnphong"):
        return ["diffuse_reflectance", "specular_reflectance", "exponent"]
    if model == "lafortune":
        # As fit(): C_x, C_y, C_z free per channel (params without lobeI_cy fit isotropic
        # lobes, C_y = C_x: see image_params.lafortune_axes).
        return ["diffuse_reflectance"] + [f"lobe{i}_{f}" for i in range(int(lobes))
                                          for f in ("ks", "cx", "cy", "cz", "exponent")]
    scalars = DISNEY_SCALARS if model == "disney" else PRINCIPLED_SCALARS
    return ["base_color", *scalars]


def start_dict(model: str, lobes: int = 2, restart: int = 0) -> dict:
    """The model's starting BSDF for restart number ``restart``."""
    check_model(model, lobes)
    if model in ("phong", "blinnphong"):
        return {"type": model, "diffuse_reflectance": _rgb(0.4), "specular_reflectance": _rgb(0.2),
                "exponent": PHONG_EXPONENTS[restart % len(PHONG_EXPONENTS)]}
    if model == "lafortune":
        d = {"type": "lafortune", "diffuse_reflectance": _rgb(LAFORTUNE_KD[restart % len(LAFORTUNE_KD)])}
        for i in range(int(lobes)):
            # Lobe 0 forward; the others cycle through the kinds of lobe, one combination
            # per restart (as fit()'s Lafortune.initial).
            kind = 0 if i == 0 else (restart + i - 1) % len(LOBE_KINDS)
            exponent = 10.0 ** (1.0 + 1.5 * i / max(int(lobes) - 1, 1)) if kind == 0 else 5.0
            cx, cy, cz = LOBE_KINDS[kind]
            # k_s for a lobe albedo of about 0.5 / lobes: the lobe integrates to about
            # k_s 2 pi / (p + 2), so a sharp lobe started at the broad one's k_s would be
            # invisible in the image and get no gradient.
            ks = 0.5 / int(lobes) * (exponent + 2) / (2 * math.pi)
            d.update({f"lobe{i}_ks": _rgb(ks), f"lobe{i}_cx": _rgb(cx),
                      f"lobe{i}_cy": _rgb(cy), f"lobe{i}_cz": _rgb(cz), f"lobe{i}_exponent": exponent})
        return d
    roughness, metallic = Disney.STARTS[restart % len(Disney.STARTS)]
    scalars = DISNEY_SCALARS if model == "disney" else PRINCIPLED_SCALARS
    d = {"type": model, "base_color": _rgb(0.5), **{k: 0.0 for k in scalars}}
    d.update(roughness=roughness, metallic=metallic, specular=0.5)
    return d
