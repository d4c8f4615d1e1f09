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

import gc
import time
import warnings
from dataclasses import dataclass, field

import drjit as dr
import mitsuba as mi
import numpy as np

from shadelab.errors import ShadelabError

from .image_models import check_model, default_names, start_dict
from .image_params import fit_parameters, lafortune_axes, load_dict_value, parameter_name, python_value
from .image_scene import make_views, object_mask, replace_bsdf, shapes_with, load_scene
from .optimize import FitResult

LOSSES = ("l2", "relative_l2", "l1")
# Relative L2: the target's squared value plus this, so that black pixels do not dominate.
RELATIVE_EPS = 0.01
# The learning rate decays exponentially to this fraction of lr over the iterations, in
# steps of WINDOW iterations (each new rate is a new recording of the frozen step).
LR_DECAY_TO = 0.1
WINDOW = 25
# The final loss of a restart is measured at this multiple of spp, with a fixed seed.
FINAL_SPP_FACTOR = 4


@dataclass
class ImageFitResult(FitResult):
    """:class:`FitResult` of an image fit. Fitted bitmap textures are in ``textures``
    (name -> H x W x C array) and named in ``params`` as ``{"type": "bitmap", "filename":
    "<name>.exr"}``: :meth:`texture_writers` writes them there."""

    textures: dict = field(default_factory=dict)
    views: int = 0

    def to_json(self) -> str:
        import json
        d = {k: v for k, v in self.__dict__.items() if k != "textures"}
        return json.dumps(d, indent=2)

    def to_xml(self) -> str:
        plain = FitResult(**{k: v for k, v in self.__dict__.items() if k not in ("textures", "views")})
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
    prefix = str(bsdf).split("[", 1)[0].strip()
    for name in ("diffuse", "principled", "roughconductor", "conductor", "roughplastic", "plastic",
                 "dielectric", "roughdielectric", "thindielectric", "principledthin"):
        try:
            if str(mi.load_dict({"type": name})).split("[", 1)[0].strip() == prefix:
                return name
        except Exception:
            continue
    return prefix


class _Problem:
    """The views, the BSDF objects that take the fitted values, and the fitted parameters."""

    def __init__(self, scene, target, bsdf_id, model, names, lobes, mask, restart):
        scene = load_scene(scene)
        self.views = make_views(scene, target)
        self.model, self.lobes = model, lobes
        scenes = []
        for view in self.views:
            if all(view.scene is not s for s in scenes):
                scenes.append(view.scene)
        if model is None:
            # One BSDF object per scene (several views of one scene share it).
            self.bsdfs = [shapes_with(s, bsdf_id)[0].bsdf() for s in scenes]
            self.plugin = plugin_name(self.bsdfs[0])
        else:
            # One new BSDF shared by every scene: the fit sees nothing of the old one.
            new = mi.load_dict(start_dict(model, lobes, restart))
            for s in scenes:
                replace_bsdf(s, bsdf_id, new)
            self.bsdfs = [new]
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
                view.mask = (object_mask(view.scene, view.sensor, self.bsdfs) > 0).astype(np.float32)
                if not view.mask.any():
                    raise ShadelabError(f"{view.name}: sensor {view.sensor} sees no surface with the "
                                        f"BSDF '{bsdf_id}'; check the camera or the BSDF id")
            elif mask is not None:
                view.mask = np.asarray(mask, dtype=np.float32).reshape(view.target.shape[:2])
        self.targets = [mi.TensorXf(v.target) for v in self.views]
        self.masks = [mi.TensorXf(np.repeat(v.mask[:, :, None], 3, axis=2)) for v in self.views]

    def restart_values(self, restart, rng):
        """Starting values of the fitted parameters (traverse key -> Dr.Jit value)."""
        if self.model is not None:
            params = mi.traverse(mi.load_dict(start_dict(self.model, self.lobes, restart)))
            return {p.key: type(params[p.key])(params[p.key]) for p in self.parameters}
        values = dict(self.start)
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
    opt.set_learning_rate(lr)
    scaled = {p.key: lr * p.lr_scale for p in problem.parameters if p.lr_scale != 1.0}
    if scaled:
        opt.set_learning_rate(scaled)


def fit_image(scene, target, bsdf, model=None, params=None, lobes=2, spp=16, iterations=200,
              loss="l2", seed=0, progress=False, *, restarts=1, lr=0.05, mask="object",
              integrator=None, max_depth=6, frozen=True) -> ImageFitResult:
    """Fit the BSDF ``bsdf`` (an id) of ``scene`` to ``target`` images by differentiable rendering.

    ``scene``: a loaded scene or a scene file; ``target``: an H x W x 3 array or EXR path (seen
    by sensor 0), or a list of (sensor index or scene, image) pairs, one per view or
    lighting. ``model``: None fits the scene's BSDF itself, starting from its values; a model
    name (phong, blinnphong, lafortune with ``lobes``, disney, principled) replaces it, starting
    from the model's defaults. ``params``: the XML names to fit (default: all of the model's,
    or every differentiable parameter of the scene's BSDF). ``mask``: "object" (pixels where
    the BSDF is seen), None (all pixels), or an H x W array. ``integrator``: a Mitsuba
    integrator (default ``prb`` with ``max_depth``). ``frozen``: record the step once with
    ``dr.freeze`` (False: trace it anew each step). The scene's BSDF keeps the fitted values.
    """
    if loss not in LOSSES:
        raise ShadelabError(f"unknown loss '{loss}': choose one of {', '.join(LOSSES)}")
    if int(restarts) < 1 or int(iterations) < 1 or int(spp) < 1:
        raise ShadelabError("fit_image needs restarts, iterations and spp >= 1")
    if model is not None:
        check_model(model, lobes)
    names = None if params is None else [params] if isinstance(params, str) else list(params)
    problem = _Problem(scene, target, bsdf, model, names, lobes, mask, 0)
    if integrator is None:
        integrator = mi.load_dict({"type": "prb", "max_depth": int(max_depth)})
    rng = np.random.default_rng([seed, 3])
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=int(restarts) * int(iterations), desc=f"fit-image {problem.plugin}",
                   unit="it", leave=False)
    start = time.perf_counter()
    best, restart_losses = None, []
    windows = -(-int(iterations) // WINDOW)
    decay = LR_DECAY_TO ** (1.0 / windows)
    # A replayed step that updates a bitmap texture crashes Dr.Jit 1.5.0 (segmentation
    # fault reading the loss back): textures are traced every step.
    textured = any(isinstance(problem.scene_params[0][p.key], mi.TensorXf) for p in problem.parameters)
    step = _step_function(problem, loss, integrator, int(spp), int(restarts) * windows,
                          frozen and not textured)
    scenes = [v.scene for v in problem.views]
    # No cyclic garbage collection while the frozen step may be recording: Dr.Jit arrays
    # released by the collector inside a recording abort the process (as in fit()).
    gc.collect()
    gc.disable()
    frozen = frozen and not textured
    try:
        restart = 0
        while restart < int(restarts):
            values = problem.restart_values(restart, rng)
            opt = mi.ad.Adam(lr=lr)
            for p in problem.parameters:
                opt[p.key] = p.latent(values[p.key])
            _set_learning_rates(opt, problem, lr)
            history = []
            try:
                for it in range(int(iterations)):
                    seed_it = (seed * 7919 + restart) * 100_003 + it
                    value = step(opt, scenes, problem.scene_params, problem.targets, problem.masks,
                                 mi.UInt32(seed_it % 2 ** 31))
                    if (it + 1) % WINDOW == 0:
                        _set_learning_rates(opt, problem, lr * decay ** ((it + 1) // WINDOW))
                    history.append(float(value.array[0]))
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix(loss=f"{history[-1]:.4g}")
                    if not np.isfinite(history[-1]):
                        break
            except RuntimeError as e:
                # dr.freeze refuses a step that reads a Dr.Jit value made before its recording
                # and not passed in (seen after other Mitsuba work in the same process, e.g.
                # the explorer's): the freeze only saves time, so this restart starts again
                # with the step traced anew.
                if not frozen or "record()" not in str(e):
                    raise
                warnings.warn(f"fit_image: the frozen step could not be recorded ({str(e).splitlines()[0][:120]}); "
                              "tracing each step instead (slower, same result)")
                frozen = False
                step = _step_function(problem, loss, integrator, int(spp), 0, False)
                if bar is not None:
                    bar.reset()
                continue
            fitted = {k: dr.detach(v) for k, v in problem.values(opt).items()}
            problem.assign(fitted)
            with dr.suspend_grad():
                final = float(_loss(problem, loss, integrator, FINAL_SPP_FACTOR * int(spp), seed).array[0])
            restart_losses.append(final)
            if np.isfinite(final) and (best is None or final < best[0]):
                best = (final, {k: type(v)(v) for k, v in fitted.items()}, history)
            restart += 1
    finally:
        gc.enable()
        if bar is not None:
            bar.close()
    seconds = time.perf_counter() - start
    if best is None:
        raise ShadelabError(f"every {problem.plugin} image fit diverged (non-finite loss); check "
                            "the targets' exposure and the lights")
    final, fitted, history = best
    problem.assign(fitted)
    return _result(problem, fitted, final, history, seconds, loss, restart_losses)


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
