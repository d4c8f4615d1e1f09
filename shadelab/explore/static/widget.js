// shadelab explore's notebook widget (anywidget): sliders from the model's controls, the
// incidence-plane slice as SVG and the lit sphere's PNG, all from the Python side's API calls
// (shadelab/explore/widget.py). No network and no Plotly: plain DOM and SVG.
const SVG = "http://www.w3.org/2000/svg";
const CHANNELS = [["R", "#d62728"], ["G", "#2ca02c"], ["B", "#1f77b4"]];

function svg(tag, attrs) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  return el;
}

// The slice: theta_o from -90 to 90 across, f up, one polyline per channel.
export function drawSlice(root, answer, width = 420, height = 240) {
  root.replaceChildren();
  const plot = svg("svg", { width, height, viewBox: `0 0 ${width} ${height}`, "data-testid": "widget-slice" });
  const m = { l: 40, r: 10, t: 10, b: 24 };
  const f = answer.f || [];
  const peak = Math.max(1e-12, ...f.flat().filter((v) => v !== null));
  const x = (t) => m.l + ((t + 90) / 180) * (width - m.l - m.r);
  const y = (v) => height - m.b - (v / peak) * (height - m.t - m.b);
  plot.append(svg("line", { x1: m.l, x2: width - m.r, y1: height - m.b, y2: height - m.b, stroke: "#999" }));
  plot.append(svg("line", { x1: x(0), x2: x(0), y1: m.t, y2: height - m.b, stroke: "#ccc" }));
  for (const [label, t] of [["-90°", -90], ["0°", 0], ["90°", 90]]) {
    const text = svg("text", { x: x(t), y: height - 6, "text-anchor": "middle", "font-size": 10 });
    text.textContent = label;
    plot.append(text);
  }
  const top = svg("text", { x: 4, y: m.t + 8, "font-size": 10 });
  top.textContent = peak.toPrecision(3);
  plot.append(top);
  CHANNELS.forEach(([name, colour], k) => {
    const points = f.map((rgb, i) => `${x(answer.theta_o_deg[i]).toFixed(2)},${y(rgb[k]).toFixed(2)}`).join(" ");
    plot.append(svg("polyline", { points, fill: "none", stroke: colour, "stroke-width": 1.5, "data-channel": name }));
  });
  root.append(plot);
}

function slider(label, min, max, step, value, onInput) {
  const wrap = document.createElement("label");
  wrap.style.display = "block";
  const input = document.createElement("input");
  Object.assign(input, { type: "range", min, max, step, value });
  const out = document.createElement("output");
  out.textContent = Number(value).toPrecision(3);
  input.addEventListener("input", () => { out.textContent = Number(input.value).toPrecision(3); onInput(Number(input.value)); });
  wrap.append(`${label} `, input, " ", out);
  return wrap;
}

function render({ model, el }) {
  const controls = document.createElement("div");
  const plot = document.createElement("div");
  const image = document.createElement("img");
  image.dataset.testid = "widget-sphere";
  image.style.background = "#6f7378";
  const error = document.createElement("div");
  error.style.color = "#b00020";
  error.dataset.testid = "widget-error";
  const row = document.createElement("div");
  row.style.display = "flex";
  row.style.gap = "1em";
  row.append(plot, image);
  el.append(controls, row, error);

  const buildControls = () => {
    controls.replaceChildren(slider("θi", 0, 89, 1, model.get("theta_i"), (v) => { model.set("theta_i", v); model.save_changes(); }));
    for (const p of model.get("controls")) {
      if (p.kind === "choice" || p.min === null || p.max === null || p.max - p.min > 100) continue;
      const value = model.get("params")[p.name] ?? p.default;
      controls.append(slider(p.name, p.min, p.max, (p.max - p.min) / 200, Array.isArray(value) ? Math.max(...value) : value,
        (v) => { model.set("params", { ...model.get("params"), [p.name]: v }); model.save_changes(); }));
    }
  };
  const showSlice = () => drawSlice(plot, model.get("slice"));
  const showSphere = () => {
    const bytes = model.get("sphere");
    if (!bytes || !bytes.byteLength) return;
    const old = image.src;
    image.src = URL.createObjectURL(new Blob([bytes], { type: "image/png" }));
    if (old.startsWith("blob:")) URL.revokeObjectURL(old);
  };
  const showError = () => { error.textContent = model.get("error"); };
  buildControls();
  showSlice();
  showSphere();
  showError();
  model.on("change:controls", buildControls);
  model.on("change:slice", showSlice);
  model.on("change:sphere", showSphere);
  model.on("change:error", showError);
}

export default { render };
