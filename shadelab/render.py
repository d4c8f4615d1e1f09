"""The render pipeline: progressive passes with independent seeds, accumulated, timed.

A render is split into passes of at most ``pass_spp`` samples per pixel, each with its
own seed, and the pass images are averaged with their spp as weights (the film already
normalises each pass by its filter weights, so this is the same estimator as one long
render). Passes let a long render show a progress bar and keep memory bounded.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

PROGRESS_AFTER_S = 1.0   # show a progress bar when the render is predicted to take longer


@dataclass
class RenderResult:
    image: np.ndarray          # H x W x C linear float32
    spp: int
    seconds: float
    passes: int
    width: int
    height: int


def pass_sizes(spp: int, pass_spp: int) -> list[int]:
    """spp split into passes of pass_spp (the last one may be smaller)."""
    return [pass_size(spp, pass_spp, i) for i in range(pass_count(spp, pass_spp))]


def pass_count(spp: int, pass_spp: int) -> int:
    return -(-spp // pass_spp)


def pass_size(spp: int, pass_spp: int, i: int) -> int:
    """The spp of pass i (computed, not listed: --spp may be up to 2^32 - 1)."""
    return min(pass_spp, spp - i * pass_spp)


def render(scene, spp: int | None = None, seed: int = 0, pass_spp: int = 16,
           progress: bool | None = None, sensor: int = 0, integrator=None) -> RenderResult:
    """Render ``scene`` with ``spp`` samples per pixel (default: the scene's sampler), with
    its own integrator or ``integrator`` (the effects plan's)."""
    import drjit as dr
    import mitsuba as mi

    sensor_obj = scene.sensors()[sensor]
    spp = spp or sensor_obj.sampler().sample_count()
    pass_spp = max(1, pass_spp)
    count = pass_count(spp, pass_spp)
    accum, bar = None, None
    start = time.perf_counter()
    for i in range(count):
        n = pass_size(spp, pass_spp, i)
        # Seeds far apart: Mitsuba derives each pixel's stream from (seed, pixel index);
        # modulo 2^32, since mi.render takes a uint32 seed.
        img = mi.render(scene, spp=n, seed=(seed * 1_000_003 + i) % 2**32, sensor=sensor,
                        integrator=integrator)
        dr.eval(img)
        img = np.array(img, dtype=np.float64)
        img *= n                                 # in place: one float64 copy at a time
        if accum is None:
            accum = img
        else:
            accum += img
        elapsed = time.perf_counter() - start
        if bar is None and i + 1 < count:
            predicted = elapsed / (i + 1) * count
            if progress or (progress is None and predicted > PROGRESS_AFTER_S and sys.stderr.isatty()):
                from tqdm import tqdm
                bar = tqdm(total=spp, initial=(i + 1) * pass_spp, unit="spp", file=sys.stderr,
                           leave=False, desc="rendering")
        elif bar is not None:
            bar.update(n)
    if bar is not None:
        bar.close()
    seconds = time.perf_counter() - start
    image = (accum / spp).astype(np.float32)
    h, w = image.shape[:2]
    return RenderResult(image, spp, seconds, count, w, h)


def summary_line(name: str, result: RenderResult, variant: str, outputs=()) -> str:
    import drjit as dr
    line = (f"{name}: {result.width}x{result.height}, {result.spp} spp, {variant}, "
            f"{dr.thread_count()} threads, {result.seconds:.2f} s")
    if outputs:
        line += " -> " + ", ".join(outputs)
    return line
