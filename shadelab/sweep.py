"""Render sweeps on Dask: every combination of a scene's parameters, and a contact sheet.

    shadelab render scenes/chart.xml --sweep roughness=0.1,0.4,0.8 --sweep metallic=0,1 -o chart/

Each combination is set as ``-D`` sets it and rendered by one Dask task (:func:`render_combo`,
a pure function of the scene file's content, the parameters and the render options, that
returns the image). The client owns OUTDIR, the same way as :mod:`shadelab.batch`: each image
is written at once (``OUTDIR/images/<name>.exr|.png``, atomically) with a record under
``OUTDIR/combos/<key>.json``, ``key`` hashing the scene's content, the combination and the
options, so a rerun renders only what is missing. ``OUTDIR/sheet.png`` lays the images out
as a labelled grid: the first swept parameter across, the second down, any others in turn.
"""
from __future__ import annotations

import functools
import hashlib
import io
import itertools
import json
import os
import time

import numpy as np

from . import batch
from .errors import ShadelabError


def parse_sweeps(items: list[str]) -> dict[str, list[str]]:
    """``NAME=V1,V2,...`` items -> {name: values}, in the order given."""
    sweeps = {}
    for item in items:
        name, sep, values = item.partition("=")
        name = name.strip()
        values = [v.strip() for v in values.split(",") if v.strip()]
        if not sep or not name or not values:
            raise ShadelabError(f"--sweep {item}: expected NAME=V1,V2,..., e.g. --sweep roughness=0.1,0.5,0.9")
        if name in sweeps:
            raise ShadelabError(f"--sweep {name} is given twice; list every value in one --sweep")
        sweeps[name] = values
    return sweeps


def combinations(sweeps: dict[str, list[str]]) -> list[dict[str, str]]:
    """Every combination, the first parameter varying fastest (the contact sheet's rows)."""
    names = list(sweeps)[::-1]
    return [{n: v for n, v in zip(names, values)} for values in itertools.product(*(sweeps[n] for n in names))]


def scene_hash(spec: str, defines: dict | None = None) -> str:
    """The identity of a scene in a sweep: its file's content and the content of every file
    it names under these defines (a texture or mesh edited since is another scene): an XML
    scene's <string name="filename">s, a Python scene's "filename" entries of the dict its
    scene() returns (so the variant must be set; modules it imports are not covered); the
    name of a shipped scene that is no file."""
    from . import assets, scenes
    path = scenes.resolve(spec)
    if not os.path.isfile(path):
        return hashlib.sha256(spec.encode()).hexdigest()[:16]
    files = [path]
    if path.lower().endswith(".xml"):
        files += assets.scene_files(path, defines)
    elif path.lower().endswith(".py"):
        try:
            files += assets.dict_scene_files(scenes.scene_dict(path, defines), path)
        except ShadelabError:       # this combination's render reports it, as its record
            pass
    text = "\n".join(f"{os.path.basename(f)} {_file_hash(f, os.stat(f).st_size, os.stat(f).st_mtime_ns)}"
                     for f in files)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=256)
def _file_hash(path: str, size: int, mtime_ns: int) -> str:
    """content_hash, once per file version (a sweep hashes a scene's assets per combination)."""
    from shadelab.fit.sources import content_hash
    return content_hash(path)


def combo_key(content: str, combo: dict, options: dict) -> str:
    text = json.dumps({"scene": content, "parameters": combo, "options": options, "code": batch.code_digest()},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def combo_name(combo: dict) -> str:
    return "_".join(f"{k}-{v}" for k, v in combo.items()).replace(os.sep, "-")


def render_combo(spec: str, content: str, defines: dict, options: dict, threads: int | None = None) -> dict:
    """Render one combination (planned, as ``shadelab render`` does); a record with the image."""
    from . import planner, render as pipeline, scenes, set_variant
    set_variant(options.get("variant") or None)
    if threads:
        import drjit as dr
        dr.set_thread_count(int(threads))
    start = time.perf_counter()
    try:
        if scene_hash(spec, defines) != content:
            raise ShadelabError(f"{spec}: changed since the sweep began, or not visible on this worker")
        planned = planner.plan_scene(spec, defines, options.get("variant"))
        scene = planned.source.load(planned.plan.change) if planned.plan.change else planned.scene
        if options.get("res"):
            scenes.set_resolution(scene, *options["res"])
        result = pipeline.render(scene, spp=options.get("spp"), seed=options.get("seed", 0))
        return {"parameters": defines, "status": "ok", "image": np.asarray(result.image, dtype=np.float32),
                "seconds": time.perf_counter() - start}
    except Exception as e:                      # one combination's failure is its record
        return {"parameters": defines, "status": f"error: {batch.one_line(e)}", "image": None,
                "seconds": time.perf_counter() - start}


def run_sweep(spec: str, sweeps: dict, base_defines: dict, options: dict, outdir: str, workers=None,
              scheduler=None, progress=True, echo=print) -> list[dict]:
    from dask.distributed import as_completed
    from . import imageio

    for folder in (outdir, os.path.join(outdir, "images"), os.path.join(outdir, "combos")):
        if os.path.exists(folder) and not os.path.isdir(folder):
            raise ShadelabError(f"-o {outdir}: a sweep writes a folder, and {folder} is a file; give a folder")
    parent = os.path.dirname(os.path.abspath(outdir))
    if not os.path.isdir(parent):
        raise ShadelabError(f"-o {outdir}: folder {parent} does not exist; create it first")
    from . import scenes, set_variant
    path = scenes.resolve(spec)
    if path.lower().endswith(".py"):    # its module runs, and its scene() to name its files
        set_variant(options.get("variant") or None)
    if os.path.isfile(path):            # a swept name the scene lacks is one line, not N failed renders
        declared, accepts_any = scenes.declared_parameters(path)
        scenes.check_parameter_names(path, base_defines, declared, accepts_any)
        scenes.check_parameter_names(path, sweeps, declared, accepts_any, option="--sweep")
    for folder in ("images", "combos"):
        os.makedirs(os.path.join(outdir, folder), exist_ok=True)
    combos = combinations(sweeps)
    contents = [scene_hash(spec, {**base_defines, **c}) for c in combos]
    keys = [combo_key(h, {**base_defines, **c}, options) for h, c in zip(contents, combos)]
    content_of = dict(zip(keys, contents))
    records = {}
    for key in keys:
        try:
            with open(os.path.join(outdir, "combos", f"{key}.json")) as f:
                records[key] = json.load(f)
        except (OSError, ValueError):
            pass
    todo = [(k, c) for k, c in zip(keys, combos) if k not in records]
    echo(f"{len(combos)} combinations: reused {len(combos) - len(todo)} rendered, {len(todo)} to render")
    if todo:
        client, threads, close = batch.dask_client(workers, scheduler)
        try:
            futures = {client.submit(render_combo, spec, content_of[k], {**base_defines, **c}, options, threads,
                                     key=f"render-{k}", retries=batch.RETRIES, pure=False): (k, c) for k, c in todo}
            bar = None
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=len(todo), desc="renders", unit="image")
            for future in as_completed(list(futures)):
                key, combo = futures[future]
                record = future.result()
                image = record.pop("image")
                record["key"], record["sweep"] = key, combo
                if image is not None:
                    stem = os.path.join(outdir, "images", f"{combo_name(combo)}_{key[:8]}")
                    imageio.write_image(stem, image)
                    record["png"] = os.path.relpath(stem + ".png", outdir)
                batch.atomic_write(os.path.join(outdir, "combos", f"{key}.json"), json.dumps(record))
                records[key] = record
                if bar is not None:
                    bar.update(1)
            if bar is not None:
                bar.close()
        finally:
            close()
    rows = [records[k] for k in keys]
    contact_sheet(os.path.join(outdir, "sheet.png"), outdir, sweeps, rows, os.path.basename(spec))
    return rows


def contact_sheet(path: str, outdir: str, sweeps: dict, rows: list[dict], title: str) -> None:
    """A grid of the images: the first parameter across, the rest down; labelled axes."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    names = list(sweeps)
    across = sweeps[names[0]]
    ncols, nrows = len(across), max(1, len(rows) // len(across))
    fig, axes = plt.subplots(nrows, ncols, figsize=(2.2 * ncols + 0.6, 2.0 * nrows + 0.6), squeeze=False)
    for index, record in enumerate(rows):
        ax = axes[index // ncols][index % ncols]
        ax.set_xticks([])
        ax.set_yticks([])
        if record.get("png"):
            ax.imshow(mpimg.imread(os.path.join(outdir, record["png"])))
        else:
            ax.text(0.5, 0.5, record["status"][:60], ha="center", va="center", wrap=True, fontsize=6)
        sweep = record["sweep"]
        if index < ncols:
            ax.set_title(f"{names[0]} = {sweep[names[0]]}", fontsize=8)
        if index % ncols == 0 and len(names) > 1:
            ax.set_ylabel("\n".join(f"{n} = {sweep[n]}" for n in names[1:]), fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=110)
    plt.close(fig)
    batch.atomic_write(path, buffer.getvalue())


def run_command(args, defines: dict, resolution) -> int:
    if not args.output:
        raise ShadelabError("a sweep writes a folder: give it with -o OUTDIR")
    if args.deferred:
        raise ShadelabError("--sweep renders with the planned integrator; drop --deferred")
    sweeps = parse_sweeps(args.sweep)
    options = {"spp": args.spp, "res": list(resolution) if resolution else None, "seed": args.seed,
               "variant": getattr(args, "variant", None)}
    rows = run_sweep(args.scene, sweeps, defines, options, args.output, args.workers, args.scheduler,
                     progress=True)
    failed = [r for r in rows if r["status"] != "ok"]
    print(f"wrote {os.path.join(args.output, 'sheet.png')}: {len(rows) - len(failed)} images"
          + (f", {len(failed)} failed: {failed[0]['status']}" if failed else ""))
    return 1 if failed else 0       # the rest are kept; a script sees that not all rendered
