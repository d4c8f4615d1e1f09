"""The explorer's web app: a FastAPI factory, its JSON API and the static page.

    GET  /api/models                      every shadelab BSDF, principled and the loaded sources
    POST /api/slice   {model, params, theta_i_deg, n}        -> {theta_o_deg, f: [[r, g, b], ...]}
    POST /api/lobe    {model, params, theta_i_deg, n_theta, n_phi} -> {x, y, z, r}
    POST /api/albedo  {model, params, n_theta, spp}          -> {theta_i_deg, albedo: [[r, g, b], ...]}
    POST /api/sphere  {model, params, width, light, spp, seed} -> image/png
    POST /api/difference {a: {model, params}, b: {...}, width, light, spp} -> image/png (|a - b|)
    POST /api/shading {model, params, n, shading, width, spp} -> image/png (the ``local`` integrator)
    POST /api/export  {model, params}                        -> {xml}
    POST /api/sources?filename=NAME  (the file as the body)  -> the new material's entry
    GET  /api/lights/spot?exponent=&cutoff_deg=&beam_width_deg=  cosspot and Mitsuba's spot
    GET  /api/lights/ies, GET /api/lights/ies/{name}, POST /api/lights/ies?filename=NAME

Bad requests get a 4xx status and ``{"error": "one line"}``. Bodies are limited to 1 MB
(uploads to 50 MB) before they are read; uploads are parsed by the project's readers only.

Mitsuba and Dr.Jit are not safe for building scenes from several threads at once, so every
call into them runs on one worker thread (worker.py): requests from any number of clients
queue there, one at a time, the slice and the fast sphere first, while the event loop keeps
serving.
"""
from __future__ import annotations

import asyncio
import os
import re
import shutil
import tempfile
from contextlib import asynccontextmanager
from typing import Any, Literal

from shadelab.errors import ShadelabError

from .worker import BACKGROUND, NORMAL, URGENT, Worker

STATIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "static")
BODY_LIMIT = 1 << 20          # 1 MB for JSON requests
UPLOAD_LIMIT = 50 << 20       # 50 MB for uploaded sources and IES files
UPLOAD_PATHS = ("/api/sources", "/api/lights/ies")
SOURCE_EXTENSIONS = (".binary", ".bsdf", ".json", ".xml")


def plotly_js() -> str:
    """plotly.min.js bundled in the ``plotly`` Python package (served by the app, no CDN)."""
    import plotly
    path = os.path.join(os.path.dirname(plotly.__file__), "package_data", "plotly.min.js")
    if not os.path.isfile(path):
        raise ShadelabError(f"plotly.min.js is missing from the plotly package ({path}); "
                            "reinstall it: pip install --force-reinstall plotly")
    return path


def _one_line(text: str) -> str:
    return " ".join(str(text).split())[:500]


class Explorer:
    """The app's state: materials by name, the caches, and the single Mitsuba worker thread."""

    def __init__(self, sources=(), variant: str | None = None):
        self.worker = Worker()
        self.upload_dir = tempfile.mkdtemp(prefix="shadelab-explore-")
        self.materials: dict = {}
        try:
            self.variant = self.worker.submit(self._start, variant, list(sources)).result()
        except BaseException:
            self.close()
            raise

    def _start(self, variant, sources):
        import mitsuba as mi
        import shadelab
        from shadelab import plugins
        from . import models, render
        # A process that already chose a variant and registered the plugins (a notebook, the
        # tests) keeps them: setting it again would re-import every plugin module.
        if variant is None and mi.variant() and plugins.registered("bsdfs"):
            chosen = mi.variant()
        else:
            chosen = shadelab.set_variant(variant)
        import drjit as dr
        if not dr.is_jit_v(mi.Float) or "rgb" not in chosen:
            # Slices and lobes evaluate thousands of directions per call, in RGB.
            raise ShadelabError(f"the explorer needs a JIT RGB variant (llvm_ad_rgb), not {chosen}: "
                                "install a libLLVM >= 16 (as root: `apt-get install -y libllvm19`)")
        self.bsdfs = models.BSDFCache()
        self.scenes = render.SceneCache()
        for material in models.analytic_materials():
            self.materials[material.name] = material
        for path in sources:
            self.add(models.load_source(path))
        return chosen

    def add(self, material):
        """Add a material under its name, numbered when the name is taken."""
        name, k = material.name, 2
        while name in self.materials:
            name, k = f"{material.name} ({k})", k + 1
        material.name = name
        self.materials[name] = material
        return material

    async def run(self, fn, *args, priority: int = NORMAL):
        """``fn(*args)`` on the Mitsuba thread, awaited without blocking the event loop."""
        return await asyncio.wrap_future(self.worker.submit(fn, *args, priority=priority))

    def material(self, name):
        if name not in self.materials:
            raise LookupError(f"unknown model '{name}'; GET /api/models lists them: "
                              f"{', '.join(self.materials)}")
        return self.materials[name]

    def bsdf(self, model, params):
        """The loaded plugin (or table) of a request, its values checked, and the values."""
        from . import models
        material = self.material(model)
        values = models.check_values(material, params)
        return material, self.bsdfs.get(material, values), values

    def renderable(self, model, params):
        """The loaded plugin of a request, for a scene (measured materials included)."""
        return self.bsdf(model, params)[1]

    def close(self):
        self.worker.shutdown()
        shutil.rmtree(self.upload_dir, ignore_errors=True)
        # Release the loaded plugins and scenes: while they live, their variables are in
        # Mitsuba's registry, and a dr.freeze recording later in the process (fit_image's
        # Adam step) refuses variables it did not see created.
        self.bsdfs = self.scenes = None
        self.materials.clear()


# --- request bodies (at module level, so that FastAPI resolves their annotations) ---------
from fastapi import Request  # noqa: E402
from pydantic import BaseModel, Field  # noqa: E402

from . import models, render  # noqa: E402

class Material(BaseModel):
    model: str
    params: dict[str, Any] = Field(default_factory=dict)

class Slice(Material):
    theta_i_deg: float = Field(30.0, ge=0.0, le=90.0)
    n: int = Field(256, ge=2, le=models.MAX_SLICE)

class Lobe(Material):
    theta_i_deg: float = Field(30.0, ge=0.0, le=90.0)
    n_theta: int = Field(32, ge=2, le=models.MAX_LOBE)
    n_phi: int = Field(64, ge=3, le=models.MAX_LOBE)

class Albedo(Material):
    n_theta: int = Field(46, ge=2, le=180)
    spp: int = Field(4096, ge=16, le=65536)

class Sphere(Material):
    width: int = Field(256, ge=8, le=render.MAX_WIDTH)
    light: Literal["point", "directional", "studio"] = "point"
    spp: int = Field(16, ge=1, le=render.MAX_SPP)
    seed: int = Field(0, ge=0, le=2**31 - 1)

class Difference(BaseModel):
    a: Material
    b: Material
    width: int = Field(256, ge=8, le=render.MAX_WIDTH)
    light: Literal["point", "directional", "studio"] = "point"
    spp: int = Field(16, ge=1, le=render.MAX_SPP)

class Shading(Material):
    n: int = Field(5, ge=1, le=64)
    shading: Literal["flat", "gouraud", "pixel"] = "gouraud"
    width: int = Field(256, ge=8, le=render.MAX_WIDTH)
    spp: int = Field(4, ge=1, le=64)


def create_app(sources=(), variant: str | None = None):
    """The FastAPI app serving the page and the API, with ``sources`` as extra materials."""
    import numpy as np
    from fastapi import FastAPI
    from fastapi.exceptions import RequestValidationError
    from fastapi.responses import FileResponse, JSONResponse, Response
    from fastapi.staticfiles import StaticFiles
    from starlette.exceptions import HTTPException

    explorer = Explorer(sources, variant)

    @asynccontextmanager
    async def lifespan(app):
        yield
        explorer.close()

    app = FastAPI(title="shadelab explore", lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.explorer = explorer

    # -- errors: one line of JSON, a 4xx for anything the request got wrong --------------
    def error(status, message):
        return JSONResponse({"error": _one_line(message)}, status_code=status)

    @app.exception_handler(ShadelabError)
    async def _bad_input(request, e):
        return error(400, str(e))

    @app.exception_handler(LookupError)
    async def _unknown(request, e):
        return error(404, e.args[0] if e.args else str(e))

    @app.exception_handler(RequestValidationError)
    async def _invalid(request, e):
        first = e.errors()[0] if e.errors() else {"loc": (), "msg": "invalid request"}
        where = ".".join(str(p) for p in first.get("loc", ()) if p != "body")
        return error(422, f"{where}: {first['msg']}" if where else first["msg"])

    @app.exception_handler(HTTPException)
    async def _http(request, e):
        return error(e.status_code, e.detail)

    @app.exception_handler(Exception)
    async def _internal(request, e):
        return error(500, f"internal error: {type(e).__name__}: {e}")

    # -- body limits, before the body is read ----------------------------------------------
    @app.middleware("http")
    async def _limit_body(request: Request, call_next):
        limit = UPLOAD_LIMIT if request.url.path.startswith(UPLOAD_PATHS) else BODY_LIMIT
        length = request.headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > limit):
            return error(413, f"request body of {length} bytes exceeds the limit of {limit} bytes")
        if length is None and request.method == "POST" and limit == BODY_LIMIT:
            # JSON bodies are parsed whole: without a length the limit could not hold.
            return error(411, "a JSON request needs a Content-Length header")
        return await call_next(request)

    async def read_limited(request: Request, limit: int) -> bytes:
        chunks, size = [], 0
        async for chunk in request.stream():
            size += len(chunk)
            if size > limit:
                raise HTTPException(413, f"request body exceeds the limit of {limit} bytes")
            chunks.append(chunk)
        return b"".join(chunks)

    def png_response(image, **headers):
        return Response(render.png(image), media_type="image/png",
                        headers={"Cache-Control": "no-store", **headers})

    # -- the page ------------------------------------------------------------------------
    @app.get("/", include_in_schema=False)
    async def index():
        return FileResponse(os.path.join(STATIC, "index.html"), headers={"Cache-Control": "no-store"})

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    async def plotly():
        return FileResponse(plotly_js(), media_type="text/javascript")

    @app.get("/favicon.ico", include_in_schema=False)
    async def favicon():
        return Response(status_code=204)

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    # -- the API ---------------------------------------------------------------------------
    @app.get("/api/models")
    async def list_models():
        return {"models": [m.describe() for m in explorer.materials.values()],
                "lights": list(render.LIGHTS), "shadings": list(render.SHADINGS),
                "variant": explorer.variant}

    @app.post("/api/slice")
    async def slice_(req: Slice):
        def work():
            _, bsdf, _ = explorer.bsdf(req.model, req.params)
            theta_o, f = models.incidence_slice(models.brdf_function(bsdf), req.theta_i_deg, req.n)
            return {"model": req.model, "theta_i_deg": req.theta_i_deg, "theta_o_deg": theta_o.tolist(),
                    "f": np.nan_to_num(f).tolist()}
        return await explorer.run(work, priority=URGENT)

    @app.post("/api/lobe")
    async def lobe(req: Lobe):
        def work():
            _, bsdf, _ = explorer.bsdf(req.model, req.params)
            (x, y, z), r = models.lobe_surface(models.brdf_function(bsdf), req.theta_i_deg,
                                               req.n_theta, req.n_phi)
            return {"x": x.tolist(), "y": y.tolist(), "z": z.tolist(), "r": r.tolist()}
        return await explorer.run(work)

    @app.post("/api/albedo")
    async def albedo(req: Albedo):
        def work():
            _, bsdf, _ = explorer.bsdf(req.model, req.params)
            theta_i, rho = models.directional_albedo(bsdf, req.n_theta, req.spp)
            return {"theta_i_deg": theta_i.tolist(), "albedo": rho.tolist()}
        return await explorer.run(work, priority=BACKGROUND)

    @app.post("/api/sphere")
    async def sphere(req: Sphere):
        def work():
            bsdf = explorer.renderable(req.model, req.params)
            return render.sphere_image(explorer.scenes, bsdf, req.light, req.width, req.spp, req.seed)
        # The fast first image is what a user waits for; a refined one may wait its turn.
        fast = req.spp <= render.FAST_SPP
        return png_response(await explorer.run(work, priority=URGENT if fast else BACKGROUND))

    @app.post("/api/difference")
    async def difference(req: Difference):
        def work():
            return render.difference(*(
                render.sphere_image(explorer.scenes, explorer.renderable(side.model, side.params),
                                    req.light, req.width, req.spp) for side in (req.a, req.b)))
        image, peak = await explorer.run(work)
        return png_response(image, **{"X-Difference-Peak": f"{peak:.6g}"})

    @app.post("/api/shading")
    async def shading(req: Shading):
        def work():
            bsdf = explorer.renderable(req.model, req.params)
            return render.tessellated_image(explorer.scenes, bsdf, req.n, req.shading, req.width, req.spp)
        return png_response(await explorer.run(work))

    @app.post("/api/export")
    async def export(req: Material):
        def work():
            material = explorer.material(req.model)
            return {"model": req.model, "xml": models.to_xml(material, models.check_values(material, req.params))}
        return await explorer.run(work)

    def upload_name(filename, extensions):
        base = os.path.basename(filename or "")
        stem, ext = os.path.splitext(base)
        if ext.lower() not in extensions or not re.fullmatch(r"[\w .()+-]{1,100}", stem):
            raise ShadelabError(f"filename '{base[:60]}': give a plain name ending in "
                                f"{', '.join(extensions)}")
        return stem, ext.lower()

    @app.post("/api/sources")
    async def add_source(request: Request, filename: str):
        stem, ext = upload_name(filename, SOURCE_EXTENSIONS)
        data = await read_limited(request, UPLOAD_LIMIT)
        folder = tempfile.mkdtemp(dir=explorer.upload_dir)
        path = os.path.join(folder, stem + ext)
        with open(path, "wb") as f:
            f.write(data)

        def work():
            try:
                material = models.load_source(path, display=stem)
            except ShadelabError as e:
                # The reader names the temporary path; the user knows the file by its name.
                raise ShadelabError(str(e).replace(path, stem + ext)) from None
            return explorer.add(material).describe()
        return await explorer.run(work)

    @app.get("/api/lights/spot")
    async def spot(exponent: float = 8.0, cutoff_deg: float = 30.0, beam_width_deg: float | None = None):
        def work():
            alpha, cos_n, mi_spot, beam = render.spot_profiles(exponent, cutoff_deg, beam_width_deg)
            return {"alpha_deg": alpha.tolist(), "cosspot": cos_n.tolist(), "spot": mi_spot.tolist(),
                    "exponent": exponent, "cutoff_deg": cutoff_deg, "beam_width_deg": beam}
        return await explorer.run(work)

    @app.get("/api/lights/ies")
    async def ies_list():
        return {"files": render.ies_files()}

    @app.get("/api/lights/ies/{name}")
    async def ies_shipped(name: str):
        if name not in render.ies_files():
            raise LookupError(f"no shipped IES file '{name}'; choose one of {', '.join(render.ies_files())}")
        with open(os.path.join(render.SCENES_DIR, "ies", name), encoding="latin-1") as f:
            return render.ies_polar(f.read(), name)

    @app.post("/api/lights/ies")
    async def ies_upload(request: Request, filename: str):
        stem, ext = upload_name(filename, (".ies",))
        data = await read_limited(request, UPLOAD_LIMIT)
        return await asyncio.to_thread(render.ies_polar, data.decode("latin-1"), stem + ext)

    return app
