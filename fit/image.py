"""Fitting a BSDF to images: differentiable rendering (``prb``) of the scene, Adam on the
BSDF's ``mi.traverse`` parameters.

    result = fit_image("sphere.xml", "photo.exr", bsdf="mat", model="disney")
    mi.load_dict({"type": result.model, **result.params})     # the fitted BSDF
    open("fitted.xml", "w").write(result.to_xml())

Each Adam step renders every view at ``spp`` samples per pixel with path replay
backpropagation (Vicini et al. 2021, Mitsuba's ``prb``), compares it with its target by the
loss, averaged over the masked pixels, channels and views:
    "l2"           (x - y)^2
    "relative_l2"  (x - y)^2 / (y^2 + 0.01)     a highlight counts as much as a dim pixel
    "l1"           |x - y|
with x the render and y the target. By default only pixels where the fitted BSDF is seen
count (``mask="object"``): the background says nothing about the material. Each restart
starts from another point (:mod:`.image_models`) and runs ``iterations`` steps, the
learning rate decaying to 1/10 (once per 25 steps); the restart whose final loss, on a
render at 4 x ``spp`` with a fixed seed, is least wins. The step is recorded once with
``dr.freeze`` and replayed (bitmap textures excepted: see :func:`fit_image`).
"""
from __future__ import annotations

import functools
import gc
import re
import time
import warnings
from dataclasses import dataclass, field, fields

import drjit as dr
import mitsuba as mi
import numpy as np

from shadelab.errors import ShadelabError

from .image_models import check_model, default_names, lafortune_children, lafortune_from_phong, start_dict
from .image_params import (axis_lr_scale, fit_parameters, lafortune_axes, lafortune_gauge, load_dict_value,
                           parameter_name, python_value)
from .image_scene import load_scene, make_views, material_of, object_mask, replace_bsdf, shapes_with
from .models import new_lobe_shapes
from .optimize import FitResult

LOSSES = ("l2", "relative_l2", "l1")
# Relative L2: the target's squared value plus this, so that black pixels do not dominate.
RELATIVE_EPS = 0.01
# The learning rate decays exponentially to this fraction of lr over the iterations, in
# steps of WINDOW iterations (each new rate is a new recording of the frozen step).
LR_DECAY_TO = 0.1
WINDOW = 25
# The final loss of a restart is measured at this multiple of spp, with fixed seeds (two
# renders: see _final_loss; its own noise falls as 1 / spp, and it chooses between stages).
FINAL_SPP_FACTOR = 16
# Its renders' seeds start here: far from the small seeds a target rendered by the same
# sampler is likely to have used (sample streams that overlap the target's are correlated).
FINAL_SEED = 1 << 20


@dataclass
class ImageFitResult(FitResult):
    """:class:`FitResult` of an image fit. Fitted bitmap textures are in ``textures``
    (name -> H x W x C array) and named in ``params`` as ``{"type": "bitmap", "filename":
    "<name>.exr"}``: :meth:`texture_writers` writes them there."""

    textures: dict = field(default_factory=dict)
    views: int = 0
    # Median wall time of an Adam step (render, backward pass, update), a window's first
    # step apart (it may record the frozen step anew); 0 when no such step ran.
    step_seconds: float = 0.0
    # Samples per pixel of the renders that give ``loss`` (the steps' own loss, at the fit's
    # spp, adds their render noise: ``history`` is that noisier loss).
    final_spp: int = 0

    def to_json(self) -> str:
        import json
        d = {k: v for k, v in self.__dict__.items() if k != "textures"}
        return json.dumps(d, indent=2)

    def to_xml(self) -> str:
        plain = FitResult(**{f.name: getattr(self, f.name) for f in fields(FitResult)})
        plain.params = {k: v for k, v in self.params.items() if k not in self.textures}
        lines = plain.to_xml().splitlines()
        lines[1] = (f"    <!-- shadelab fit-image: {self.loss_name} loss {self.loss:.6g} on "
                    f"{self.samples} pixels of {self.views} view(s) -->")
        textures = [f'    <texture type="bitmap" name="{k}"><string name="filename" '
                    f'value="{self.params[k]["filename"]}"/><boolean name="raw" value="true"/></texture>'
                    for k in self.textures]
        return "\n".join(lines[:-1] + textures + lines[-1:]) + "\n"

    def texture_writers(self, folder: str) -> list:
        """(path in ``folder``, write(temporary path)) of every fitted texture, to be
        committed with the fit's other outputs by ``shadelab.imageio.commit``."""
        import os
        return [(os.path.join(folder, self.params[name]["filename"]),
                 mi.Bitmap(np.ascontiguousarray(data, dtype=np.float32)).write)
                for name, data in self.textures.items()]


def pixel_loss(name, image, target):
    """The per-pixel, per-channel loss (Dr.Jit tensors)."""
    if name == "l2":
        return dr.square(image - target)
    if name == "relative_l2":
        return dr.square(image - target) / (dr.square(target) + RELATIVE_EPS)
    return dr.abs(image - target)


def plugin_name(bsdf) -> str:
    """The XML type name of a loaded BSDF (a shadelab plugin or a Mitsuba built-in)."""
    from shadelab.plugins import type_of
    name = type_of(bsdf)
    if name is not None:
        return name
    # A built-in by its C++ class (its string form depends on its textures: principled's
    # begins with its base colour's type).
    return _builtin_names(mi.variant()).get(bsdf.class_name(), bsdf.class_name())


@functools.lru_cache(maxsize=None)
def _builtin_names(variant: str) -> dict[str, str]:
    """{C++ class name: XML type} of the built-in BSDFs a fit may meet, loaded once per variant."""
    names = {}
    for name in ("diffuse", "principled", "roughconductor", "conductor", "roughplastic", "plastic",
                 "dielectric", "roughdielectric", "thindielectric", "principledthin"):
        try:
            names.setdefault(mi.load_dict({"type": name}).class_name(), name)
        except Exception:       # a plugin this variant lacks
            continue
    return names


def load_start(d: dict):
    """The starting BSDF of a model (``start_dict`` with the user's start values over it); a
    value the model refuses or does not have is one line, not Mitsuba's traceback."""
    from shadelab.errors import unwrap_plugin_error
    try:
        return mi.load_dict(d)
    except Exception as e:
        known = unwrap_plugin_error(e)
        if known is not None:
            raise known from None
        # Mitsuba's own parser: "[file:line] While loading ...: Found 1 unreferenced
        # property ...:" then "- integer "shininess": 3"; or a wrong type.
        lines = [line.strip() for line in str(e).splitlines()
                 if line.strip() and not line.strip().startswith(("File ", "Traceback"))]
        text = " ".join(lines[-2:] if len(lines) > 1 and lines[-1].startswith("- ") else lines[-1:])
        text = re.sub(r"^\w+Error: ", "", re.sub(r"\[[^\]]*\.cpp:\d+\]\s*", "", text))
        text = re.sub(r'(While loading dictionary node|At dictionary node) "root":\s*', "", text)
        text = text.replace("unknown plugin of type", "plugin")
        raise ShadelabError(f"the start values are not a {d['type']}'s: {text}; give only its parameters "
                            "with their types (see the README's parameter tables)") from None


class _Problem:
    """The views, the BSDF objects that take the fitted values, and the fitted parameters."""

    def __init__(self, scene, target, bsdf_id, model, names, lobes, mask, start=None, spp=1):
        scene = load_scene(scene)
        self.views = make_views(scene, target)
        from shadelab import memory
        pixels = [int(np.prod(v.target.shape[:2])) for v in self.views]
        memory.check_image_fit(pixels, spp)
        # The final loss renders at FINAL_SPP_FACTOR x spp, within Dr.Jit's wavefront.
        self.final_spp = max(1, min(FINAL_SPP_FACTOR * int(spp), memory.MAX_WAVEFRONT // max(pixels)))
        self.model, self.lobes = model, lobes
        scenes, scene_names = [], []
        for view in self.views:
            if all(view.scene is not s for s in scenes):
                scenes.append(view.scene)
                scene_names.append(view.scene_name)
        if model is None:
            # One BSDF object per scene (several views of one scene share it).
            # The material inside a wrapper (twosided) is fitted; the mask finds the wrapper.
            self.shape_bsdfs = [shapes_with(s, bsdf_id, n)[0].bsdf() for s, n in zip(scenes, scene_names)]
            self.bsdfs = [material_of(b, bsdf_id) for b in self.shape_bsdfs]
            self.plugin = plugin_name(self.bsdfs[0])
        else:
            # One new BSDF shared by every scene: the fit sees nothing of the old one.
            new = load_start(self.start_dict(model, lobes, 0, start))
            for s, n in zip(scenes, scene_names):
                replace_bsdf(s, bsdf_id, new, n)
            self.bsdfs = self.shape_bsdfs = [new]
            self.plugin = model
        self.scene_params = [mi.traverse(b) for b in self.bsdfs]
        if names is None and model is not None:
            names = default_names(model, lobes)
        self.parameters = fit_parameters(self.scene_params[0], names)
        self._bsdf_of_scene = {id(s): k for k, s in enumerate(scenes)} if model is None else None
        self.start = {p.key: type(self.scene_params[0][p.key])(self.scene_params[0][p.key])
                      for p in self.parameters}
        for view in self.views:
            if isinstance(mask, str) and mask == "object":
                view.mask = (object_mask(view.scene, view.sensor, self.shape_bsdfs) > 0).astype(np.float32)
                if not view.mask.any():
                    raise ShadelabError(f"{view.name}: sensor {view.sensor} sees no surface with the "
                                        f"BSDF '{bsdf_id}'; check the camera or the BSDF id")
            elif mask is not None:
                view.mask = np.asarray(mask, dtype=np.float32).reshape(view.target.shape[:2])
            seen = view.mask > 0                # a photograph's clipped or alpha-0 pixels are no data
            view.mask = view.mask * view.measured
            if seen.any() and not view.mask.any():
                raise ShadelabError(f"{view.name}: every pixel of the object is clipped (a channel at "
                                    "the top code value) or transparent (alpha 0); give a shorter "
                                    "exposure or an HDR (EXR) target, with alpha 1 on the object")
        self.targets = [mi.TensorXf(v.target) for v in self.views]
        self.masks = [mi.TensorXf(np.repeat(v.mask[:, :, None], 3, axis=2)) for v in self.views]

    @staticmethod
    def start_dict(model, lobes, restart, start=None):
        """The model's start for this restart, with the given start values over it."""
        return {**start_dict(model, lobes, restart), **(start or {})}

    def restart_values(self, restart, rng, start=None):
        """Starting values of the fitted parameters (traverse key -> Dr.Jit value): the
        model's restart ``restart``, or ``start`` (XML names -> values) over the model's
        defaults; Lafortune axes in the fit's gauge (:func:`lafortune_gauge`)."""
        if self.model is not None:
            params = mi.traverse(load_start(self.start_dict(self.model, self.lobes, restart, start)))
            values = lafortune_gauge({k: type(params[k])(params[k]) for k in params.keys()})
            return {p.key: values[p.key] for p in self.parameters}
        values = lafortune_gauge(dict(self.start))
        if restart > 0:
            # The scene's BSDF at restart 0; later restarts anywhere in the ranges.
            for p in self.parameters:
                v = values[p.key]
                shape = dr.shape(v) if isinstance(v, mi.TensorXf) else None
                if p.projected:
                    u = rng.uniform(0.1, 0.9, dr.width(v) if shape is None else int(np.prod(shape)))
                    u = p.low + (p.high - p.low) * u
                else:
                    u = np.array(v).ravel() * np.exp(rng.normal(0, 0.5, dr.width(v)))
                values[p.key] = mi.TensorXf(u.astype(np.float32), shape) if shape is not None \
                    else type(v)(*u) if isinstance(v, mi.Color3f) else type(v)(u)
        return values

    def values(self, opt):
        """The parameter values of Adam's latents (traced)."""
        return lafortune_axes({p.key: p.value(opt[p.key]) for p in self.parameters})

    def assign(self, values):
        for params in self.scene_params:
            for key, value in values.items():
                params[key] = value
            params.update()

    def params_index(self, view):
        return 0 if self._bsdf_of_scene is None else self._bsdf_of_scene[id(view.scene)]


def _loss(problem, loss, integrator, spp, seed, scenes=None, params=None, targets=None, masks=None):
    """The loss over every view (the arrays passed explicitly inside a frozen step)."""
    scenes = [v.scene for v in problem.views] if scenes is None else scenes
    params = problem.scene_params if params is None else params
    targets = problem.targets if targets is None else targets
    masks = problem.masks if masks is None else masks
    n, total = len(problem.views), 0.0
    for k, view in enumerate(problem.views):
        image = mi.render(scenes[k], params=params[problem.params_index(view)], sensor=view.sensor,
                          spp=spp, seed=seed * n + k, integrator=integrator)
        weight = 1.0 / (3.0 * max(float(view.mask.sum()), 1.0) * n)
        total += dr.sum(pixel_loss(loss, image, targets[k]) * masks[k], axis=None) * weight
    return total


def _final_loss(problem, loss, integrator, spp, seed) -> float:
    """The loss of the current BSDF, for choosing between restarts: at spp, with fixed
    seeds. The squared losses are estimated without the render noise's variance, which
    would favour BSDFs that are merely easy to sample: E[(x1 - y)(x2 - y)] = (E[x] - y)^2
    for two independent renders x1, x2. (l1 has no such estimator: one render.)"""
    with dr.suspend_grad():
        if loss == "l1":
            return float(_loss(problem, loss, integrator, spp, seed).array[0])
        n, total = len(problem.views), 0.0
        for k, view in enumerate(problem.views):
            renders = [mi.render(view.scene, sensor=view.sensor, spp=spp, integrator=integrator,
                                 seed=FINAL_SEED + 2 * (seed * n + k) + j) for j in (0, 1)]
            residual = (renders[0] - problem.targets[k]) * (renders[1] - problem.targets[k])
            if loss == "relative_l2":
                residual = residual / (dr.square(problem.targets[k]) + RELATIVE_EPS)
            weight = 1.0 / (3.0 * max(float(view.mask.sum()), 1.0) * n)
            total += float(dr.sum(residual * problem.masks[k], axis=None).array[0]) * weight
        return total


def _step_function(problem, loss, integrator, spp, recordings, frozen=True):
    """One Adam step: render every view, backpropagate, update, project.

    Frozen (``dr.freeze``): the traced renders (a Python plugin is traced again at every
    call otherwise, most of a step's time), backward pass and update are recorded once and
    replayed. A new learning rate is a new recording, hence it changes once per window.
    """
    def step(opt, scenes, params, targets, masks, seed):
        values = problem.values(opt)
        for bsdf_params in params:
            for key, value in values.items():
                bsdf_params[key] = value
            bsdf_params.update()
        total = _loss(problem, loss, integrator, spp, seed, scenes, params, targets, masks)
        dr.backward(total)
        opt.step()
        for p in problem.parameters:
            opt[p.key] = p.project(opt[p.key])
        return total

    return dr.freeze(step, enabled=frozen, warn_after=2 * recordings + 4)


def _set_learning_rates(opt, problem, lr):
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


class _Run:
    """What every descent of one fit_image call shares: the options, the integrator, the
    progress bar, and whether the step is frozen (it falls back to tracing once for all)."""

    def __init__(self, loss, spp, iterations, seed, lr, integrator, frozen, bar):
        self.loss, self.spp, self.iterations, self.seed, self.lr = loss, int(spp), int(iterations), seed, lr
        self.integrator, self.frozen, self.bar = integrator, frozen, bar
        self.windows = -(-self.iterations // WINDOW)
        self.decay = LR_DECAY_TO ** (1.0 / self.windows)
        self.descents = 0
        self.step_times = []


def _descend(problem, run, starts, rng) -> list[tuple]:
    """Adam from each start (None: the model's restart k; a dict: those XML values over the
    model's defaults); for each, (final loss, fitted values, loss history). A start listed
    as ("evaluate", dict) is only evaluated (the parent a nested stage must not end above)."""
    # A replayed step that updates a bitmap texture crashes Dr.Jit 1.5.0 (segmentation
    # fault reading the loss back): textures are traced every step.
    textured = any(isinstance(problem.scene_params[0][p.key], mi.TensorXf) for p in problem.parameters)
    frozen = run.frozen and not textured
    step = _step_function(problem, run.loss, run.integrator, run.spp, len(starts) * run.windows, frozen)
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
        _set_learning_rates(opt, problem, run.lr)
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
                    _set_learning_rates(opt, problem, run.lr * run.decay ** ((it + 1) // WINDOW))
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
            step = _step_function(problem, run.loss, run.integrator, run.spp, 0, False)
            continue
        run.descents += 1
        fitted = {key: dr.detach(v) for key, v in problem.values(opt).items()}
        problem.assign(fitted)
        final = _final_loss(problem, run.loss, run.integrator, problem.final_spp, run.seed)
        if run.bar is not None:     # what the result will report, beside the noisy step loss
            run.bar.set_postfix({f"step loss at {run.spp} spp": f"{history[-1]:.4g}" if history else "-",
                                 f"loss at {problem.final_spp} spp": f"{final:.4g}"})
        ends.append((final, {key: type(v)(v) for key, v in fitted.items()}, history))
        k += 1
    return ends


def _best(ends):
    finite = [e for e in ends if np.isfinite(e[0])]
    return min(finite, key=lambda e: e[0]) if finite else None


def _nested_lafortune(scene, target, bsdf, lobes, mask, run, restarts, rng):
    """Phong, then Lafortune with 1, 2, ... lobes, each stage started from the last one's
    fit (see image_models); returns the last stage's problem and its best end, the history
    along the kept path and every stage's final losses."""
    problem = _Problem(scene, target, bsdf, "phong", None, lobes, mask, spp=run.spp)
    best = _best(_descend(problem, run, [None] * int(restarts), rng))
    if best is None:
        return problem, None, [], []
    history, losses = list(best[2]), [best[0]]
    for n in range(1, int(lobes) + 1):
        problem.assign(best[1])
        parent = _result(problem, best[1], best[0], [], 0.0, run.loss, []).params
        if n == 1:
            phong_start = lafortune_from_phong(parent)
            starts = [("evaluate", phong_start), phong_start]
        else:
            children = lafortune_children(parent, n - 1)
            starts = [("evaluate", children[0])] + children
        # The last stage's BSDF must be gone before this stage's step is recorded: a frozen
        # step that calls BSDFs refuses a live instance it cannot reach from its inputs, and
        # the stage's objects hold reference cycles (collected here, outside any recording).
        problem = None
        gc.collect()
        problem = _Problem(scene, target, bsdf, "lafortune", None, n, mask, starts[1], spp=run.spp)
        ends = _descend(problem, run, starts, rng)
        best = _best(ends)
        if best is None:
            return problem, None, history, losses
        # The evaluated parent has no history: its path ends at the parent.
        history += list(best[2])
        losses.append(best[0])
    return problem, best, history, losses


def fit_image(scene, target, bsdf, model=None, params=None, lobes=2, spp=16, iterations=200,
              loss="l2", seed=0, progress=False, *, restarts=1, lr=0.05, mask="object",
              integrator=None, max_depth=6, frozen=True, start=None, nested=None) -> ImageFitResult:
    """Fit the BSDF ``bsdf`` (an id) of ``scene`` to ``target`` images by differentiable rendering.

    ``scene``: a loaded scene or a scene file; ``target``: an H x W x 3 array or EXR path (seen
    by sensor 0), or a list of (sensor index or scene, image) pairs, one per view or
    lighting. ``model``: None fits the scene's BSDF itself, starting from its values; a model
    name (phong, blinnphong, lafortune with ``lobes``, disney, principled) replaces it, starting
    from the model's defaults, or from ``start`` (XML names -> values) where given.
    ``params``: the XML names to fit (default: all of the model's, or every differentiable
    parameter of the scene's BSDF). ``mask``: "object" (pixels where the BSDF is seen), None
    (all pixels), or an H x W array. ``integrator``: a Mitsuba integrator (default ``prb``
    with ``max_depth``). ``frozen``: record the step once with ``dr.freeze`` (False: trace it
    anew each step). ``nested``: fit a Lafortune model through Phong and 1, 2, ... lobes, as
    fit() does (default: for ``model="lafortune"`` with neither ``params`` nor ``start``);
    ``restarts`` then applies to the Phong stage, ``iterations`` to each descent; the
    result's ``history`` is the kept path's (Phong, 1 lobe, ...) and ``restart_losses`` each
    stage's best loss. The scene's BSDF keeps the fitted values.
    """
    if loss not in LOSSES:
        raise ShadelabError(f"unknown loss '{loss}': choose one of {', '.join(LOSSES)}")
    if int(restarts) < 1 or int(iterations) < 1 or int(spp) < 1:
        raise ShadelabError("fit_image needs restarts, iterations and spp >= 1")
    if not (isinstance(seed, (int, np.integer)) and 0 <= seed < 2 ** 32):
        raise ShadelabError(f"seed = {seed!r}: give an integer from 0 to 2^32-1")
    if params is not None and len(params) == 0:
        raise ShadelabError("params = [] names no parameter; give the names to fit, or None for all")
    if model is not None:
        check_model(model, lobes)
    if start is not None and model is None:
        raise ShadelabError("start values need a model to start (the scene's BSDF starts from its own values)")
    names = None if params is None else [params] if isinstance(params, str) else list(params)
    if nested is None:
        nested = model == "lafortune" and names is None and start is None
    elif nested and (model != "lafortune" or names is not None or start is not None):
        raise ShadelabError("a nested fit is of the whole Lafortune model: give model='lafortune' "
                            "and no params or start")
    if start is not None:
        start = {k: v for k, v in start.items() if k != "type"}
    scene = load_scene(scene)
    if integrator is None:
        integrator = mi.load_dict({"type": "prb", "max_depth": int(max_depth)})
    rng = np.random.default_rng([seed, 3])
    if nested:
        # Phong restarts, then each Lafortune stage: its parent evaluated, then its starts.
        descents = int(restarts) + 1 + (int(lobes) - 1) * (1 + len(new_lobe_shapes([1.0])))
        problem = None
    else:
        problem = _Problem(scene, target, bsdf, model, names, lobes, mask, start, spp=spp)
        descents = int(restarts)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=descents * int(iterations), unit="step", leave=False,
                   desc=f"fit-image {problem.plugin if problem is not None else model}")
    run = _Run(loss, spp, iterations, seed, lr, integrator, frozen, bar)
    started = time.perf_counter()
    # No cyclic garbage collection while the frozen step may be recording: Dr.Jit arrays
    # released by the collector inside a recording abort the process (as in fit()).
    gc.collect()
    gc.disable()
    try:
        if nested:
            problem, best, history, restart_losses = _nested_lafortune(scene, target, bsdf, lobes, mask, run,
                                                                       restarts, rng)
        else:
            ends = _descend(problem, run, [start] * int(restarts), rng)
            best = _best(ends)
            history = [] if best is None else best[2]
            restart_losses = [e[0] for e in ends]
    finally:
        gc.enable()
        if bar is not None:
            bar.close()
    seconds = time.perf_counter() - started
    if best is None:
        raise ShadelabError(f"every {problem.plugin} image fit diverged (non-finite loss); check "
                            "the targets' exposure and the lights")
    final, fitted = best[0], best[1]
    problem.assign(fitted)
    result = _result(problem, fitted, final, history, seconds, loss, restart_losses)
    result.step_seconds = float(np.median(run.step_times)) if run.step_times else 0.0
    result.final_spp = int(problem.final_spp)
    return result


def _result(problem, fitted, final, history, seconds, loss, restart_losses) -> ImageFitResult:
    """The BSDF's parameters (fitted and fixed) as ``mi.load_dict`` values, bitmaps apart."""
    params, textures = {}, {}
    bsdf_params = problem.scene_params[0]
    for key in bsdf_params.keys():
        name = parameter_name(key)
        if name is None or name in params or name in textures:
            continue
        value = python_value(bsdf_params[key])
        if isinstance(value, np.ndarray):
            textures[name] = value
            params[name] = {"type": "bitmap", "filename": f"{name}.exr", "raw": True}
        else:
            params[name] = load_dict_value(value)
    fresnel = getattr(problem.bsdfs[0], "fresnel", None)
    if isinstance(fresnel, str):                  # disney's Fresnel mode (not traversed)
        params["fresnel"] = fresnel
    # theta: the fitted values, flattened (bitmaps apart: they are in textures).
    theta = [float(x) for p in problem.parameters if not isinstance(fitted[p.key], mi.TensorXf)
             for x in np.array(fitted[p.key]).ravel()]
    pixels = int(sum(v.mask.sum() for v in problem.views))
    return ImageFitResult(model=problem.plugin, params=params, loss=final, history=history,
                          seconds=seconds, iterations=len(history), loss_name=loss, samples=pixels,
                          theta=theta, restart_losses=restart_losses, textures=textures,
                          views=len(problem.views))
