"""Emitters (``cosspot``, ``goniometric``) in scalar variants, the fallback without libLLVM.

Scalar variants run the plugins one ray at a time with Python floats: each check computes
its reference in llvm_ad_rgb first (one vectorised call, into numpy), switches variant with
the ``variant`` fixture and repeats the same inputs there in a Python loop. Delta lights are
deterministic given the receiver and the samples, so the values agree to float precision.
"""
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from checks.lights import SCALAR_LIGHTS as LIGHTS

# Receivers: inside the beam, near and past its edge, beside and behind the light, and one
# at the light's position (no light, no NaN); each with 5 uniform samples.
RECEIVERS = np.array([[0.0, 0.0, 0.0], [0.3, 0.2, 0.1], [-0.5, 0.4, 0.0], [1.2, -0.8, 0.2],
                      [0.2, -0.1, 0.5], [2.0, 0.0, 1.5], [0.2, -0.1, 3.0], [-1.0, -1.0, -0.5],
                      [0.25, -0.05, 1.2], [0.2, -0.1, 1.5]])
EMITTER_INPUTS = np.hstack([RECEIVERS, np.random.default_rng(3).random((len(RECEIVERS), 5))])


def _rows(value, n):
    """A vectorised result as numpy (n, m): JIT arrays come as (m, n) or (n,), and a
    constant (width 1) stands for every row."""
    a = np.array(value, dtype=np.float64)
    a = a.T if a.ndim == 2 else a.reshape(-1, 1)
    return np.broadcast_to(a, (n, a.shape[1]))


def emitter_queries(emitter):
    """sample_direction, eval_direction, pdf_direction and sample_ray at EMITTER_INPUTS, as
    numpy rows: one vectorised call in JIT variants, a Python loop over the inputs in scalar."""
    def query(c):
        si = dr.zeros(mi.SurfaceInteraction3f)
        si.p = mi.Point3f(c[0], c[1], c[2])
        ds, weight = emitter.sample_direction(si, mi.Point2f(c[3], c[4]))
        ray, ray_weight = emitter.sample_ray(0.0, c[5], mi.Point2f(c[6], c[7]), mi.Point2f(c[3], c[4]))
        return {"d": ds.d, "dist": ds.dist, "pdf": ds.pdf, "weight": weight,
                "eval": emitter.eval_direction(si, ds), "pdf_direction": emitter.pdf_direction(si, ds),
                "ray_o": ray.o, "ray_d": ray.d, "ray_weight": ray_weight}

    if dr.is_jit_v(mi.Float):
        out = query([mi.Float(c) for c in EMITTER_INPUTS.T])
        return {k: _rows(v, len(EMITTER_INPUTS)) for k, v in out.items()}
    rows = [query([float(x) for x in row]) for row in EMITTER_INPUTS]
    return {k: np.stack([np.array(r[k], dtype=np.float64).reshape(-1) for r in rows]) for k in rows[0]}



@pytest.mark.parametrize("light", sorted(LIGHTS))
def test_emitter_queries_agree_with_llvm(variant, light):
    reference = emitter_queries(mi.load_dict(LIGHTS[light]))
    assert reference["weight"][:, 0].max() > 0, "no receiver is lit: the inputs test nothing"
    variant("scalar_rgb")
    scalar = emitter_queries(mi.load_dict(LIGHTS[light]))
    for name, expected in reference.items():
        assert np.all(np.isfinite(scalar[name])), name
        np.testing.assert_allclose(scalar[name], expected, rtol=1e-4, atol=1e-5, err_msg=name)
