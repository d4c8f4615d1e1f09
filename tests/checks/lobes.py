"""Helpers for the lobe BSDF tests (phong, blinnphong, lafortune): model dicts, the hard
cases, and small renders. The generic BSDF checks live in checks.bsdf.py."""
import drjit as dr
import mitsuba as mi
import numpy as np

from checks.bsdf import direction, eval_pairs, sample_weights

ANGLES = (0, 30, 60, 85)
EXPONENTS = (1, 10, 100, 1000)


def chi2_ires(exponent):
    """pdf integration resolution for mitsuba.chi2: sharper lobes need finer integration
    (a p = 1000 lobe at the pole of the spherical domain needs 64)."""
    return 10 if exponent < 100 else 24 if exponent < 1000 else 64


def phong(kd=0.3, ks=0.5, exponent=30.0, mode="physical", kind="phong"):
    return {"type": kind, "diffuse_reflectance": kd, "specular_reflectance": ks,
            "exponent": float(exponent), "mode": mode}


def blinnphong(kd=0.3, ks=0.5, exponent=30.0, mode="physical"):
    return phong(kd, ks, exponent, mode, kind="blinnphong")


def lafortune(kd=0.3, lobes=()):
    """A lafortune dict from a list of per-lobe dicts (cx, cy, cz, exponent, ks or matrix)."""
    d = {"type": "lafortune", "diffuse_reflectance": kd}
    for i, lobe in enumerate(lobes):
        for key, value in lobe.items():
            d[f"lobe{i}_{key}"] = value
    return d


def lobe(cx=-1.0, cy=-1.0, cz=1.0, exponent=30.0, ks=0.5):
    if not isinstance(exponent, dict):
        exponent = float(exponent)   # an int would not load as a float property
    return {"cx": cx, "cy": cy, "cz": cz, "exponent": exponent, "ks": ks}


def phong_as_lafortune(kd, ks, exponent):
    """The lafortune dict equal to physical phong: C = diag(-1, -1, 1), k_s,L = k_s (p+2)/(2 pi)."""
    return lafortune(kd, [lobe(exponent=exponent, ks=ks * (exponent + 2) / (2 * np.pi))])


def rgb(*v):
    return {"type": "rgb", "value": list(v)}


def hard_directions():
    """(wi, wo) pairs at the hard cases: grazing (1e-7), horizon (0), below, unnormalised."""
    unit = [direction(t, phi) for t in (0, 30, 60, 85) for phi in (0, 180)]
    grazing = [[np.sqrt(1 - 1e-14), 0.0, 1e-7], [-np.sqrt(1 - 1e-14), 0.0, 1e-7]]
    horizon = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    below = [[0.3, 0.0, -0.95], [0.0, 0.6, -0.8]]
    scaled = [[0.0, 0.0, 3.0], [0.01, 0.0, 0.01], [0.0, 0.0, 1e-3]]
    pool = np.array(unit + grazing + horizon + below + scaled, dtype=np.float64)
    wi = np.repeat(pool, len(pool), axis=0)
    wo = np.tile(pool, (len(pool), 1))
    return wi, wo


def tiny_scene(bsdf, emitter, sensor_theta_deg=0.0, size=8, spp=4, integrator="direct"):
    """A unit rectangle (normal +z) with ``bsdf``, seen by an orthographic camera at
    ``sensor_theta_deg`` from the normal that sees nothing but the rectangle."""
    t = np.radians(sensor_theta_deg)
    origin = [float(3 * np.sin(t)), 0.0, float(3 * np.cos(t))]
    return {
        "type": "scene",
        "integrator": {"type": integrator},
        "sensor": {"type": "orthographic",
                   "to_world": mi.ScalarTransform4f().look_at(origin=origin, target=[0, 0, 0], up=[0, 1, 0])
                   @ mi.ScalarTransform4f().scale([0.2, 0.2, 1]),
                   "film": {"type": "hdrfilm", "width": size, "height": size,
                            "rfilter": {"type": "box"}, "pixel_format": "rgb"},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "plane": {"type": "rectangle", "bsdf": bsdf},
        "light": emitter,
    }


def render(scene, seed=0, spp=None):
    return np.array(mi.render(mi.load_dict(scene), seed=seed, spp=spp or 0))


def assert_sample_agrees_with_eval_pdf(bsdf_dict, wi, n=5000):
    """sample's pdf is pdf() at the sampled direction, its weight is eval / pdf there, and
    eval_pdf returns both: the one-helper rule (STYLE.md), for any BSDF dict."""
    wo, weight, pdf = sample_weights(bsdf_dict, wi, n=n)
    ok = pdf > 0
    assert ok.mean() > 0.5
    value, pdf_again, value2, pdf2 = eval_pairs(bsdf_dict, np.tile(wi, (ok.sum(), 1)), wo[ok])
    np.testing.assert_allclose(pdf_again, pdf[ok], rtol=1e-4)
    np.testing.assert_allclose(value, weight[ok] * pdf[ok, None], rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(value2, value, rtol=1e-6)
    np.testing.assert_allclose(pdf2, pdf_again, rtol=1e-6)


def grads_of(bsdf_dict, fn):
    """{key: d fn(bsdf) / d param[key]} for every differentiable parameter (mi.traverse), as
    numpy (fn returns a Dr.Jit value)."""
    bsdf = mi.load_dict(bsdf_dict)
    params = mi.traverse(bsdf)
    keys = [k for k in params.keys() if not params.flags(k) & mi.ParamFlags.NonDifferentiable]
    for key in keys:
        dr.enable_grad(params[key])
    params.update()
    out = fn(bsdf)
    dr.backward(dr.sum(out, axis=None))
    return {key: np.array(dr.grad(params[key])) for key in keys}
