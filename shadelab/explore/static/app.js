// shadelab explore: the page. Every control is built from GET /api/models (the plugins' own
// parameter declarations); every view is a request to the JSON API, latest value wins.
"use strict";

const $ = (id) => document.getElementById(id);
const SPP_FAST = 4;
const SPP_FINAL = 64;
const CHANNELS = [["r", "#d62728"], ["g", "#2ca02c"], ["b", "#1f77b4"]];
const state = { models: {}, order: [], tab: "material" };

// --- requests ----------------------------------------------------------------------------
async function api(path, body, raw) {
  const init = body === undefined ? {} :
    raw ? { method: "POST", headers: { "Content-Type": "application/octet-stream" }, body } :
    { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) };
  const response = await fetch(path, init);
  if (!response.ok) {
    let message = response.statusText;
    try { message = (await response.json()).error; } catch (e) { /* not JSON */ }
    throw new Error(message);
  }
  return response;
}
const json = async (path, body) => (await api(path, body)).json();

function status(text, isError) {
  const s = $("status");
  s.textContent = text || "";
  s.classList.toggle("error", !!isError);
}
const showError = (e) => status(e.message || String(e), true);

// A view redraws with the newest state; a change while it works runs it once more after.
class View {
  constructor(draw) { this.draw = draw; this.busy = false; this.dirty = false; }
  request() {
    if (this.busy) { this.dirty = true; return; }
    this.busy = true;
    this.dirty = false;
    this.draw(this).catch(showError).finally(() => {
      this.busy = false;
      if (this.dirty) this.request();
    });
  }
}

function stamp(el) {
  el.dataset.version = String(Number(el.dataset.version || 0) + 1);
  el.dataset.drawnAt = String(performance.now());
}

async function showImage(img, response, spp) {
  const url = URL.createObjectURL(await response.blob());
  const old = img.src;
  img.src = url;
  await img.decode().catch(() => {});
  if (old && old.startsWith("blob:")) URL.revokeObjectURL(old);
  img.dataset.spp = String(spp);
  stamp(img);
}

// --- colours: a texture control is a level (its input) times a tint (the colour picker) ------
const toLinear = (c) => (c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4));
const toSrgb = (c) => (c <= 0.0031308 ? 12.92 * c : 1.055 * Math.pow(c, 1 / 2.4) - 0.055);
function hexToLinear(hex) {
  return [1, 3, 5].map((i) => toLinear(parseInt(hex.slice(i, i + 2), 16) / 255));
}
function linearToHex(rgb) {
  return "#" + rgb.map((c) => Math.round(255 * toSrgb(Math.min(Math.max(c, 0), 1)))
    .toString(16).padStart(2, "0")).join("");
}

// --- parameter controls, from the declarations --------------------------------------------
function fmt(v) { return Math.abs(v) >= 100 ? v.toFixed(1) : Number(v.toPrecision(3)).toString(); }

function numberInput(p, value) {
  const input = document.createElement("input");
  const finite = p.min !== null && p.max !== null;
  // A slider where the range is finite and not too wide; a number field otherwise.
  if (finite && p.max - p.min <= 100) {
    input.type = "range";
    input.min = p.min; input.max = p.max;
    input.step = String((p.max - p.min) / 1000);
  } else {
    input.type = "number";
    if (p.min !== null) input.min = p.min;
    if (p.max !== null) input.max = p.max;
    input.step = "any";
  }
  input.value = String(value);
  return input;
}

function buildControls(model) {
  const form = $("params");
  form.replaceChildren();
  $("params-title").textContent = `parameters of ${model.name}` + (model.plugin ? ` (${model.plugin})` : "");
  if (!model.params.length) {
    const note = document.createElement("p");
    note.className = "doc";
    note.textContent = "a measured material: no parameters";
    form.append(note);
  }
  for (const p of model.params) {
    const div = document.createElement("div");
    div.className = "param";
    const label = document.createElement("label");
    label.textContent = p.name;
    label.htmlFor = `param-${p.name}`;
    div.append(label);
    let input;
    if (p.kind === "choice") {
      input = document.createElement("select");
      for (const c of p.choices) input.append(new Option(c, c, false, c === p.default));
      div.append(input);
    } else {
      const output = document.createElement("output");
      const values = Array.isArray(p.default) ? p.default : [p.default, p.default, p.default];
      if (p.kind === "texture") {
        // A texture: a level (the input) and a tint; white sends the level as a float.
        const level = Math.max(...values);
        input = numberInput(p, level);
        const picker = document.createElement("input");
        picker.type = "color";
        picker.dataset.testid = `param-${p.name}-tint`;
        picker.title = "tint (white: a float)";
        picker.value = level > 0 && Array.isArray(p.default) ? linearToHex(values.map((c) => c / level)) : "#ffffff";
        picker.className = "tint";
        picker.addEventListener("input", changed);
        const wrap = document.createElement("span");
        wrap.append(input, picker);
        div.append(wrap, output);
      } else if (p.kind === "triple") {
        // One number per channel (a fit's): the input scales the fitted ratios.
        const mean = values.reduce((a, b) => a + b, 0) / 3;
        input = numberInput(p, Number(mean.toPrecision(6)));
        input.dataset.ratios = JSON.stringify(values.map((v) => (mean !== 0 ? v / mean : 1)));
        div.append(input, output);
      } else {
        input = numberInput(p, p.default);
        div.append(input, output);
      }
      // A slider shows its value; a number field is its own display.
      const show = () => { output.textContent = input.type === "range" ? fmt(Number(input.value)) : ""; };
      input.addEventListener("input", show);
      show();
    }
    input.id = `param-${p.name}`;
    input.name = p.name;
    input.dataset.testid = `param-${p.name}`;
    input.dataset.kind = p.kind;
    input.addEventListener("input", changed);
    input.addEventListener("change", changed);
    if (p.doc) {
      const doc = document.createElement("span");
      doc.className = "doc";
      doc.textContent = p.doc;
      div.append(doc);
    }
    form.append(div);
  }
}

function currentParams() {
  const params = {};
  for (const input of $("params").querySelectorAll("[data-kind]")) {
    const kind = input.dataset.kind;
    if (kind === "choice") { params[input.name] = input.value; continue; }
    const value = Number(input.value);
    if (kind === "texture") {
      const tint = input.parentElement.querySelector(".tint").value.toLowerCase();
      params[input.name] = tint === "#ffffff" ? value : hexToLinear(tint).map((c) => c * value);
    } else if (kind === "triple") {
      params[input.name] = JSON.parse(input.dataset.ratios).map((r) => r * value);
    } else {
      params[input.name] = value;
    }
  }
  return params;
}

const current = () => ({ model: $("model").value, params: currentParams() });
const compared = () => $("compare").value ? { model: $("compare").value, params: {} } : null;
const thetaI = () => Number($("theta-i").value);
const model = (name) => state.models[name];

// --- views -----------------------------------------------------------------------------
const layout = (extra) => Object.assign({ margin: { l: 55, r: 10, t: 10, b: 40 },
  legend: { orientation: "h", y: 1.08 } }, extra);
const plotConfig = { displaylogo: false, responsive: false, modeBarButtonsToRemove: ["toImage"] };

function sliceTraces(result, name, dash) {
  const log = $("log").checked;
  return CHANNELS.map(([c, colour], k) => ({
    x: result.theta_o_deg, y: result.f.map((rgb) => (log && rgb[k] <= 0 ? null : rgb[k])),
    name: `${name} ${c}`, mode: "lines", line: { color: colour, dash, width: 1.6 } }));
}

const slice = new View(async () => {
  const body = { ...current(), theta_i_deg: thetaI(), n: 361 };
  const other = compared();
  const [a, b] = await Promise.all([json("/api/slice", body),
    other ? json("/api/slice", { ...other, theta_i_deg: thetaI(), n: 361 }) : null]);
  const traces = sliceTraces(a, "", "solid");
  if (b) traces.push(...sliceTraces(b, other.model, "dash"));
  await Plotly.react($("slice"), traces, layout({
    xaxis: { title: { text: "θo (degrees)" }, range: [-90, 90] },
    yaxis: { title: { text: "f (1/sr)" }, type: $("log").checked ? "log" : "linear" },
    shapes: [{ type: "line", x0: thetaI(), x1: thetaI(), yref: "paper", y0: 0, y1: 1,
               line: { color: "#aaa", dash: "dot", width: 1 } }] }), plotConfig);
  stamp($("slice"));
  status("");
});

const lobe = new View(async () => {
  const r = await json("/api/lobe", { ...current(), theta_i_deg: thetaI(), n_theta: 24, n_phi: 48 });
  await Plotly.react($("lobe"), [{ type: "surface", x: r.x, y: r.y, z: r.z, surfacecolor: r.r,
    colorscale: "Viridis", showscale: false }],
  layout({ scene: { aspectmode: "data", camera: { eye: { x: 1.2, y: -2.2, z: 1.0 } } } }), plotConfig);
  stamp($("lobe"));
});

// The sphere: a fast low-spp image first, then the refined one unless the state moved on.
const sphere = new View(async (view) => {
  const m = model($("model").value);
  if (!m.renders) { status(`${m.name}: this material has no Mitsuba plugin to render it; fit a model to it`); return; }
  for (const spp of [SPP_FAST, SPP_FINAL]) {
    if (view.dirty) return;
    const body = { ...current(), width: 256, light: $("light").value, spp };
    await showImage($("sphere"), await api("/api/sphere", body), spp);
  }
});

const albedo = new View(async () => {
  const other = compared();
  const sampling = { n_theta: 31, spp: 1024 };
  const [a, b] = await Promise.all([json("/api/albedo", { ...current(), ...sampling }),
    other ? json("/api/albedo", { ...other, ...sampling }) : null]);
  const traces = CHANNELS.map(([c, colour], k) => ({ x: a.theta_i_deg, y: a.albedo.map((v) => v[k]),
    name: c, mode: "lines", line: { color: colour } }));
  if (b) traces.push(...CHANNELS.map(([c, colour], k) => ({ x: b.theta_i_deg, y: b.albedo.map((v) => v[k]),
    name: `${other.model} ${c}`, mode: "lines", line: { color: colour, dash: "dash" } })));
  await Plotly.react($("albedo"), traces, layout({ xaxis: { title: { text: "θi (degrees)" } },
    yaxis: { title: { text: "albedo" }, rangemode: "tozero" } }), plotConfig);
  stamp($("albedo"));
});

const compare = new View(async () => {
  const a = current();
  const b = compared();
  $("caption-a").textContent = a.model;
  if (!b) { status("choose a material to compare with"); return; }
  $("caption-b").textContent = b.model;
  const body = { theta_i_deg: thetaI(), n: 361 };
  const [sa, sb] = await Promise.all([json("/api/slice", { ...a, ...body }), json("/api/slice", { ...b, ...body })]);
  const traces = [...sliceTraces(sa, a.model, "solid"), ...sliceTraces(sb, b.model, "dash"),
    ...CHANNELS.map(([c, colour], k) => ({ x: sa.theta_o_deg, y: sa.f.map((v, i) => v[k] - sb.f[i][k]),
      name: `a - b ${c}`, mode: "lines", line: { color: colour, dash: "dot" }, yaxis: "y2" }))];
  await Plotly.react($("slice-diff"), traces, layout({ xaxis: { title: { text: "θo (degrees)" } },
    yaxis: { title: { text: "f" }, domain: [0.45, 1] }, yaxis2: { title: { text: "a - b" }, domain: [0, 0.38] } }),
    plotConfig);
  stamp($("slice-diff"));
  if (!model(a.model).renders || !model(b.model).renders) {
    status("the images need two materials with a Mitsuba plugin");
    return;
  }
  const image = { width: 256, light: $("light").value, spp: 32 };
  await showImage($("sphere-a"), await api("/api/sphere", { ...a, ...image }), 32);
  await showImage($("sphere-b"), await api("/api/sphere", { ...b, ...image }), 32);
  const diff = await api("/api/difference", { a, b, ...image });
  $("diff-peak").textContent = diff.headers.get("X-Difference-Peak");
  await showImage($("sphere-diff"), diff, 32);
});

const spot = new View(async () => {
  const q = new URLSearchParams({ exponent: $("spot-n").value, cutoff_deg: $("spot-cutoff").value,
    beam_width_deg: Math.min(Number($("spot-beam").value), Number($("spot-cutoff").value)) });
  const r = await json(`/api/lights/spot?${q}`);
  await Plotly.react($("spot"), [
    { x: r.alpha_deg, y: r.cosspot, name: `cosspot n=${r.exponent}`, mode: "lines" },
    { x: r.alpha_deg, y: r.spot, name: `Mitsuba spot (beam ${r.beam_width_deg}°)`, mode: "lines", line: { dash: "dash" } }],
  layout({ xaxis: { title: { text: "α from the axis (degrees)" } }, yaxis: { title: { text: "I / I0" } } }), plotConfig);
  stamp($("spot"));
});

async function drawIes(photometry) {
  const step = Math.max(1, Math.ceil(photometry.horizontal_deg.length / 8));
  const traces = [];
  photometry.horizontal_deg.forEach((h, i) => {
    if (i % step) return;
    const cd = photometry.candela[i];
    // Both sides of the plane: h on the right, h + 180 mirrored on the left (0 = nadir, down).
    traces.push({ type: "scatterpolar", mode: "lines", name: `${h}°`, r: cd,
      theta: photometry.vertical_deg.map((v) => 180 - v) });
  });
  await Plotly.react($("ies-plot"), traces, layout({ polar: { angularaxis: { direction: "clockwise", rotation: 90 } },
    title: { text: `${photometry.name}: ${photometry.symmetry}`, font: { size: 12 } } }), plotConfig);
  stamp($("ies-plot"));
}
const ies = new View(async () => {
  if (!$("ies").value) return;
  await drawIes(await json(`/api/lights/ies/${encodeURIComponent($("ies").value)}`));
});

const shadingViews = ["flat", "gouraud", "pixel"];
const shading = new View(async (view) => {
  const m = model($("model").value);
  if (!m.renders) { status(`${m.name}: this material has no Mitsuba plugin to render it`); return; }
  for (const s of shadingViews) {
    if (view.dirty) return;
    const body = { ...current(), n: Number($("tess").value), shading: s, width: 256, spp: 4 };
    await showImage($(`shade-${s}`), await api("/api/shading", body), 4);
  }
});

// For scripts and tests: whether every view has drawn the newest state.
const allViews = [slice, lobe, sphere, albedo, compare, spot, ies, shading];
window.shadelabExplore = { idle: () => allViews.every((v) => !v.busy && !v.dirty) };

// Requests queue on the server's one Mitsuba thread in this order: the slice and the fast
// sphere first, the refined sphere after the lobe and the albedo.
const tabViews = { material: [slice, sphere, lobe, albedo], compare: [compare], lights: [spot, ies], shading: [shading] };
function refresh(views) { (views || tabViews[state.tab]).forEach((v) => v.request()); }
function changed() { refresh(); }

// --- models, export, uploads ----------------------------------------------------------------
function fillModels(selected) {
  for (const [id, blank] of [["model", false], ["compare", true]]) {
    const select = $(id);
    const keep = select.value;
    select.replaceChildren();
    if (blank) select.append(new Option("(none)", ""));
    for (const name of state.order) select.append(new Option(name, name));
    select.value = id === "model" ? (selected || keep || state.order[0]) : keep;
  }
}

async function loadModels(selected) {
  const r = await json("/api/models");
  state.models = {};
  state.order = r.models.map((m) => m.name);
  for (const m of r.models) state.models[m.name] = m;
  if ($("light").options.length === 0) for (const l of r.lights) $("light").append(new Option(l, l));
  fillModels(selected);
  buildControls(model($("model").value));
}

async function exportXml() {
  const r = await json("/api/export", current());
  $("xml").value = r.xml;
  stamp($("xml"));
}

async function upload(input, path) {
  const file = input.files[0];
  if (!file) return null;
  status(`reading ${file.name} ...`);
  const r = await (await api(`${path}?filename=${encodeURIComponent(file.name)}`, file, true)).json();
  input.value = "";
  status("");
  return r;
}

function selectTab(name) {
  state.tab = name;
  for (const b of document.querySelectorAll("#tabs button")) b.classList.toggle("active", b.dataset.tab === name);
  for (const t of document.querySelectorAll(".tab")) t.classList.toggle("active", t.id === `tab-${name}`);
  refresh();
}

function wireOutput(id, suffix) {
  const show = () => { $(`${id}-value`).textContent = $(id).value + (suffix || ""); };
  $(id).addEventListener("input", show);
  show();
}

async function main() {
  $("spp-final").textContent = String(SPP_FINAL);
  await loadModels();
  const files = (await json("/api/lights/ies")).files;
  for (const f of files) $("ies").append(new Option(f, f));

  $("model").addEventListener("change", () => { buildControls(model($("model").value)); $("xml").value = ""; refresh(); });
  for (const id of ["compare", "light", "log"]) $(id).addEventListener("change", () => refresh());
  $("theta-i").addEventListener("input", () => refresh(state.tab === "material" ? [slice, lobe] : undefined));
  $("reset").addEventListener("click", () => { buildControls(model($("model").value)); refresh(); });
  $("export").addEventListener("click", () => exportXml().catch(showError));
  $("source-file").addEventListener("change", () => upload($("source-file"), "/api/sources")
    .then((m) => m && loadModels(m.name)).then(() => refresh()).catch(showError));
  for (const id of ["spot-n", "spot-cutoff", "spot-beam"]) $(id).addEventListener("input", () => spot.request());
  $("ies").addEventListener("change", () => ies.request());
  $("ies-file").addEventListener("change", () => upload($("ies-file"), "/api/lights/ies")
    .then((p) => p && drawIes(p)).catch(showError));
  $("tess").addEventListener("input", () => shading.request());
  for (const b of document.querySelectorAll("#tabs button")) b.addEventListener("click", () => selectTab(b.dataset.tab));
  wireOutput("theta-i", "°");
  wireOutput("spot-n");
  wireOutput("spot-cutoff", "°");
  wireOutput("spot-beam", "°");
  wireOutput("tess");
  refresh();
}

main().catch(showError);
