"""The losses of an image fit: what a step minimises, and what chooses between restarts.

Per pixel and channel, with x the render and y the target:
    "l2"           (x - y)^2
    "relative_l2"  (x - y)^2 / (y^2 + RELATIVE_EPS)     a highlight counts as much as a dim pixel
    "l1"           |x - y|
averaged over the masked pixels, the channels and the views (:func:`render_loss`). A
restart's final loss (:func:`final_loss`) is the same average at ``FINAL_SPP_FACTOR`` x the
fit's spp with fixed seeds, the squared losses without the render noise's variance.
"""
from __future__ import annotations

import drjit as dr
import mitsuba as mi

LOSSES = ("l2", "relative_l2", "l1")
# Relative L2: the target's squared value plus this, so that black pixels do not dominate.
RELATIVE_EPS = 0.01
# The final loss of a restart is measured at this multiple of spp, with fixed seeds (two
# renders: see final_loss; its own noise falls as 1 / spp, and it chooses between stages).
FINAL_SPP_FACTOR = 16
# Its renders' seeds start here: far from the small seeds a target rendered by the same
# sampler is likely to have used (sample streams that overlap the target's are correlated).
FINAL_SEED = 1 << 20


def pixel_loss(name, image, target):
    """The per-pixel, per-channel loss (Dr.Jit tensors)."""
    if name == "l2":
        return dr.square(image - target)
    if name == "relative_l2":
        return dr.square(image - target) / (dr.square(target) + RELATIVE_EPS)
    return dr.abs(image - target)


def _view_weight(view, views: int) -> float:
    """1 / (channels x masked pixels x views): the loss is a mean over all three."""
    return 1.0 / (3.0 * max(float(view.mask.sum()), 1.0) * views)


def render_loss(problem, loss, integrator, spp, seed, inputs=None):
    """The loss over every view of ``problem`` (an :class:`~.image_problem.ImageProblem`).
    ``inputs``: (scenes, params, targets, masks), passed explicitly inside a frozen step;
    None: the problem's own."""
    scenes, params, targets, masks = inputs or ([v.scene for v in problem.views], problem.scene_params,
                                                problem.targets, problem.masks)
    n, total = len(problem.views), 0.0
    for k, view in enumerate(problem.views):
        image = mi.render(scenes[k], params=params[problem.params_index(view)], sensor=view.sensor,
                          spp=spp, seed=seed * n + k, integrator=integrator)
        total += dr.sum(pixel_loss(loss, image, targets[k]) * masks[k], axis=None) * _view_weight(view, n)
    return total


def final_loss(problem, loss, integrator, spp, seed) -> float:
    """The loss of the current BSDF, for choosing between restarts: at spp, with fixed
    seeds. The squared losses are estimated without the render noise's variance, which
    would favour BSDFs that are merely easy to sample: E[(x1 - y)(x2 - y)] = (E[x] - y)^2
    for two independent renders x1, x2. (l1 has no such estimator: one render.)"""
    with dr.suspend_grad():
        if loss == "l1":
            return float(render_loss(problem, loss, integrator, spp, seed).array[0])
        n, total = len(problem.views), 0.0
        for k, view in enumerate(problem.views):
            renders = [mi.render(view.scene, sensor=view.sensor, spp=spp, integrator=integrator,
                                 seed=FINAL_SEED + 2 * (seed * n + k) + j) for j in (0, 1)]
            residual = (renders[0] - problem.targets[k]) * (renders[1] - problem.targets[k])
            if loss == "relative_l2":
                residual = residual / (dr.square(problem.targets[k]) + RELATIVE_EPS)
            total += float(dr.sum(residual * problem.masks[k], axis=None).array[0]) * _view_weight(view, n)
        return total
