"""The descent of an image fit: Adam on the fitted parameters' latents, one frozen step.

Each step renders every view at ``spp`` with the fit's integrator, backpropagates the loss
(:func:`~.image_losses.render_loss`), updates and projects. The learning rate decays
exponentially to ``LR_DECAY_TO`` of ``lr``, once per ``WINDOW`` steps (each new rate is a new
recording of the frozen step). A descent ends with its final loss
(:func:`~.image_losses.final_loss`), which chooses between restarts.
"""
from __future__ import annotations

import time
import warnings

import drjit as dr
import mitsuba as mi
import numpy as np

from .image_losses import final_loss, render_loss
from .image_params import axis_lr_scale

# The learning rate decays exponentially to this fraction of lr over the iterations, in
# steps of WINDOW iterations (each new rate is a new recording of the frozen step).
LR_DECAY_TO = 0.1
WINDOW = 25


class Run:
    """What every descent of one fit_image call shares: the options, the integrator, the
    progress bar, and whether the step is frozen (it falls back to tracing once for all)."""

    def __init__(self, options, integrator, bar):
        self.loss, self.spp, self.iterations = options.loss, int(options.spp), int(options.iterations)
        self.seed, self.lr = options.seed, options.lr
        self.integrator, self.frozen, self.bar = integrator, options.frozen, bar
        self.windows = -(-self.iterations // WINDOW)
        self.decay = LR_DECAY_TO ** (1.0 / self.windows)
        self.descents = 0
        self.step_times = []


def step_function(problem, run, recordings, frozen=True):
    """One Adam step: render every view, backpropagate, update, project.

    Frozen (``dr.freeze``): the traced renders (a Python plugin is traced again at every
    call otherwise, most of a step's time), backward pass and update are recorded once and
    replayed. A new learning rate is a new recording, hence it changes once per window.
    """
    loss, integrator, spp = run.loss, run.integrator, run.spp   # the step's closure: these, not run

    def step(opt, scenes, params, targets, masks, seed):
        values = problem.values(opt)
        for bsdf_params in params:
            for key, value in values.items():
                bsdf_params[key] = value
            bsdf_params.update()
        total = render_loss(problem, loss, integrator, spp, seed, (scenes, params, targets, masks))
        dr.backward(total)
        opt.step()
        for p in problem.parameters:
            opt[p.key] = p.project(opt[p.key])
        return total

    return dr.freeze(step, enabled=frozen, warn_after=2 * recordings + 4)


def set_learning_rates(opt, problem, lr):
    """lr for every latent; a Lafortune axis entry's scaled by its lobe's exponent now
    (see image_params.C_LR_SCALE)."""
    opt.set_learning_rate(lr)
    axes = [p for p in problem.parameters if p.lobe is not None]
    if axes:
        with dr.suspend_grad():
            values = problem.values(opt)
        params = problem.scene_params[0]
        scaled = {}
        for p in axes:
            key = f"{p.lobe}_exponent"
            exponent = values[key] if key in values else params[key]
            scaled[p.key] = lr * axis_lr_scale(float(np.array(exponent).ravel()[0]))
        opt.set_learning_rate(scaled)


def descend(problem, run, starts, rng) -> list[tuple]:
    """Adam from each start (None: the model's restart k; a dict: those XML values over the
    model's defaults); for each, (final loss, fitted values, loss history). A start listed
    as ("evaluate", dict) is only evaluated (the parent a nested stage must not end above)."""
    # A replayed step that updates a bitmap texture crashes Dr.Jit 1.5.0 (segmentation
    # fault reading the loss back): textures are traced every step.
    textured = any(isinstance(problem.scene_params[0][p.key], mi.TensorXf) for p in problem.parameters)
    frozen = run.frozen and not textured
    step = step_function(problem, run, len(starts) * run.windows, frozen)
    scenes = [v.scene for v in problem.views]
    ends = []
    k = 0
    while k < len(starts):
        start = starts[k]
        evaluate_only = isinstance(start, tuple)
        values = problem.restart_values(k, rng, start[1] if evaluate_only else start)
        opt = mi.ad.Adam(lr=run.lr)
        for p in problem.parameters:
            opt[p.key] = p.latent(values[p.key])
        set_learning_rates(opt, problem, run.lr)
        history = []
        try:
            for it in range(0 if evaluate_only else run.iterations):
                seed_it = (run.seed * 7919 + run.descents) * 100_003 + it
                began = time.perf_counter()
                value = step(opt, scenes, problem.scene_params, problem.targets, problem.masks,
                             mi.UInt32(seed_it % 2 ** 31))
                history.append(float(value.array[0]))
                if it % WINDOW:          # a window's first step may be a new recording
                    run.step_times.append(time.perf_counter() - began)
                if (it + 1) % WINDOW == 0:
                    set_learning_rates(opt, problem, run.lr * run.decay ** ((it + 1) // WINDOW))
                if run.bar is not None:
                    run.bar.update(1)
                    run.bar.set_postfix({f"step loss at {run.spp} spp": f"{history[-1]:.4g}"})
                if not np.isfinite(history[-1]):
                    break
        except RuntimeError as e:
            # dr.freeze refuses a step that reads a Dr.Jit value made before its recording
            # and not passed in (seen after other Mitsuba work in the same process, e.g.
            # the explorer's): the freeze only saves time, so this start is run again with
            # the step traced anew, as is every later one.
            if not frozen or "record()" not in str(e):
                raise
            warnings.warn(f"fit_image: the frozen step could not be recorded ({str(e).splitlines()[0][:120]}); "
                          "tracing each step instead (slower, same result)")
            frozen = run.frozen = False
            step = step_function(problem, run, 0, False)
            continue
        run.descents += 1
        fitted = {key: dr.detach(v) for key, v in problem.values(opt).items()}
        problem.assign(fitted)
        final = final_loss(problem, run.loss, run.integrator, problem.final_spp, run.seed)
        if run.bar is not None:     # what the result will report, beside the noisy step loss
            run.bar.set_postfix({f"step loss at {run.spp} spp": f"{history[-1]:.4g}" if history else "-",
                                 f"loss at {problem.final_spp} spp": f"{final:.4g}"})
        ends.append((final, {key: type(v)(v) for key, v in fitted.items()}, history))
        k += 1
    return ends


def best_end(ends):
    """The end of least final loss among the finite ones, or None when every one diverged."""
    finite = [e for e in ends if np.isfinite(e[0])]
    return min(finite, key=lambda e: e[0]) if finite else None
