// qcusd studio: plain JS, no build step. Every request carries the session's token.
"use strict";
const TOKEN = new URLSearchParams(location.search).get("token") || "";
const $ = (s) => document.querySelector(s);
const SVG = "http://www.w3.org/2000/svg";

const S = {
  state: null, W: 0, H: 0,
  view: { s: 1, x: 0, y: 0 },
  tool: "pan",
  model: null, combo: null, light: "Key",
  lines: [], pendingPoint: null, fit: null, hypothesis: "",
  ball: [], polygon: [], proxy: null,
  planeName: "Ground", planePoints: [], planeRect: null, planeFit: null,
  object: null, placeAt: null, yaw: 0, scale: null, anchor: "bottom", yawTimer: null,
  overlays: {}, aov: "comp", previewGen: 0, previewSpp: 0, polling: false,
  busy: 0,
};

function url(path, params) {
  const q = new URLSearchParams(params || {});
  q.set("token", TOKEN);
  return path + "?" + q.toString();
}

async function api(path, body) {
  const opts = { headers: { "X-Qcusd-Token": TOKEN } };
  if (body !== undefined) {
    opts.method = "POST";
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body);
  }
  S.busy++;
  try {
    const r = await fetch(path, opts);
    const data = await r.json().catch(() => ({}));
    if (!r.ok) throw new Error(data.error || ("HTTP " + r.status));
    return data;
  } finally {
    S.busy--;
  }
}

function status(text, isError) {
  const el = $("#status");
  el.textContent = text;
  el.className = isError ? "error" : "";
}

// ---------------------------------------------------------------- view: zoom and pan
function applyView() {
  const v = S.view;
  $("#stage").style.transform = `translate(${v.x}px, ${v.y}px) scale(${v.s})`;
}

function fitView() {
  const vp = $("#viewport").getBoundingClientRect();
  const s = Math.min(vp.width / S.W, vp.height / S.H);
  S.view = { s, x: (vp.width - S.W * s) / 2, y: (vp.height - S.H * s) / 2 };
  applyView();
}

// plate pixel coordinates (continuous, 0 at the top-left corner) <-> client coordinates
function clientToPlate(cx, cy) {
  const r = $("#plate").getBoundingClientRect();
  return [(cx - r.left) / r.width * S.W, (cy - r.top) / r.height * S.H];
}
function plateToClient(x, y) {
  const r = $("#plate").getBoundingClientRect();
  return [r.left + x / S.W * r.width, r.top + y / S.H * r.height];
}

// ---------------------------------------------------------------- state and panels
async function loadState() {
  S.state = await api("/api/state");
  const st = S.state;
  $("#shot-name").textContent = st.shot;
  if (st.plate && (st.plate.width !== S.W || st.plate.height !== S.H)) {
    S.W = st.plate.width; S.H = st.plate.height;
    for (const el of [$("#stage"), $("#plate"), $("#marks"), $("#after")]) {
      el.style.width = S.W + "px"; el.style.height = S.H + "px";
    }
    $("#preview").style.width = S.W + "px"; $("#preview").style.height = S.H + "px";
    $("#marks").setAttribute("viewBox", `0 0 ${S.W} ${S.H}`);
    fitView();
  }
  if (!S.model && st.shadow_models.length) S.model = st.shadow_models[0].path;
  if (!S.object && st.objects.length) S.object = st.objects[0].path;
  if (!S.proxy && st.proxies.length) S.proxy = st.proxies[st.proxies.length - 1].path;
  $("#commands").textContent = st.history.map((h) => h.command).join("\n") || "(no edits yet)";
  renderOverlayList();
  renderToolOptions();
  drawMarks();
}

function model() {
  return (S.state.shadow_models || []).find((m) => m.path === S.model);
}

function renderToolOptions() {
  const el = $("#tool-options");
  const st = S.state;
  let h = "";
  if (S.tool === "sample" || S.tool === "ambient") {
    h += `<h3>Shadow model</h3><select id="model-select">` +
      st.shadow_models.map((m) => `<option ${m.path === S.model ? "selected" : ""}>${m.path}</option>`).join("") +
      `</select>`;
    const m = model();
    if (m) {
      h += `<div class="hint">light${m.n > 1 ? `s L0…L${m.n - 1}` : " L0"}: ${m.lights.join(", ")}; ` +
        `kernel ${m.kernel}×${m.kernel}</div>`;
      if (S.tool === "sample") {
        h += `<div class="combos">` + m.combinations.map((c) => {
          const cls = ["combo", c.color === null && !c.pending ? "missing" : "", c.pending ? "pending" : "",
            c.label === S.combo ? "chosen" : ""].join(" ");
          const sw = c.color ? `<span class="swatch" style="background: rgb(${c.color.map((v) => Math.round(v * 255)).join(",")})"></span>` : "";
          return `<div class="${cls}" data-combo="${c.label}" title="L0…L${m.n - 1}, 1 = lit">${c.label}${sw}</div>`;
        }).join("") + `</div>`;
        h += `<div id="missing" class="hint">still missing: ${m.missing.length ? m.missing.join(", ") : "none"}</div>`;
        h += `<div class="hint">choose a combination, then click the plate where it is (the square is the kernel)</div>`;
      } else {
        h += `<div class="hint">click the plate where only the sky lights it (ambient colour); now ${
          m.ambient_pixel ? m.ambient_pixel.join(", ") : "unset"}</div>`;
      }
    }
  } else if (S.tool === "lines" || S.tool === "ball") {
    h += `<h3>Light</h3><input id="light-name" type="text" value="${S.light}">`;
    if (S.tool === "lines") {
      h += `<div class="hint">click an occluder point, then where its shadow falls; ${S.lines.length} line(s)</div>`;
      h += `<label>hypothesis <select id="hypothesis">` + ["", "parallel", "converging"].map((k) =>
        `<option value="${k}" ${k === S.hypothesis ? "selected" : ""}>${k || "by residual"}</option>`).join("") +
        `</select></label>`;
      h += `<br><label>add to shadow model <select id="add-to"><option value="">(none)</option>` +
        st.shadow_models.map((m) => `<option ${m.path === S.addTo ? "selected" : ""}>${m.path}</option>`).join("") +
        `</select></label>`;
      h += `<div id="fit-info" class="fit">${fitText()}</div>`;
      h += `<button id="apply-lines" ${S.lines.length < 2 ? "disabled" : ""}>Write light</button> ` +
        `<button id="clear-lines">Clear lines</button><br><button id="find-shadows" ` +
        `title="qcusd shadows --set: a candidate real-shadow mask and ratio image for this light">Find real shadows</button>`;
    } else {
      h += `<div class="hint">click the ball's centre, then a point of its outline</div>`;
    }
  } else if (S.tool === "camera") {
    const v = (k, d) => `<label>${k} <input id="cam-${k}" type="text" size="8" value="${d}"></label> `;
    const c = st.camera && st.camera.fx ? st.camera : { fx: "", fy: "", cx: S.W / 2, cy: S.H / 2 };
    h += `<h3>Plate camera (pixels)</h3>` + v("fx", c.fx) + v("fy", c.fy) + "<br>" + v("cx", c.cx) + v("cy", c.cy) +
      `<div class="hint">pinhole intrinsics, pixel centres at +0.5 (fy empty: = fx)</div>` +
      `<button id="apply-camera">Write camera</button>`;
  } else if (S.tool === "plane") {
    h += `<h3>Ground plane</h3><label>name <input id="plane-name" type="text" value="${S.planeName}"></label>` +
      `<br><label>shadow model <select id="plane-model"><option></option>` +
      st.shadow_models.map((m) => `<option ${m.path === S.model ? "selected" : ""}>${m.path}</option>`).join("") +
      `</select></label><div class="hint">drag a rectangle of ground (fitted to the depth map, RANSAC), or click 3 points on it</div>` +
      `<div id="plane-info" class="fit">${planeText()}</div>`;
  } else if (S.tool === "place") {
    h += `<h3>Place</h3><select id="object-select">` +
      st.objects.map((o) => `<option ${o.path === S.object ? "selected" : ""}>${o.path}</option>`).join("") +
      `</select><br><label>or a new one <input id="place-name" type="text" size="12" placeholder="/World/CG/Name" ` +
      `value="${S.newObject || ""}"></label> <label>from <input id="place-ref" type="text" size="14" ` +
      `placeholder="asset.usd" value="${S.reference || ""}"></label>` +
      `<br><label>scale <input id="place-scale" type="text" size="6" value="${S.scale ?? ""}"></label>` +
      ` <label>stands on its <select id="place-anchor">` +
      ["bottom", "origin"].map((a) => `<option ${a === S.anchor ? "selected" : ""}>${a}</option>`).join("") +
      `</select></label><br><label>yaw <input id="place-yaw" type="text" size="5" value="${S.yaw}">°</label><div class="hint">click a surface to stand the object there; drag to move; scroll to rotate (15° a step)</div>` +
      `<div id="place-info" class="fit">${S.placeInfo || ""}</div>`;
  } else if (S.tool === "polygon") {
    h += `<h3>Proxy</h3><select id="proxy-select">` +
      st.proxies.map((p) => `<option ${p.path === S.proxy ? "selected" : ""}>${p.path}</option>`).join("") +
      `</select><div class="hint">click corners; double-click or "Write" closes (${S.polygon.length} points)</div>` +
      `<button id="apply-polygon" ${S.polygon.length < 3 ? "disabled" : ""}>Write mask</button> ` +
      `<button id="clear-polygon">Clear</button>`;
  } else {
    h += `<div class="hint">drag to pan, wheel to zoom; choose a tool on the left</div>`;
  }
  el.innerHTML = h;
  const on = (sel, ev, f) => { const e = el.querySelector(sel); if (e) e.addEventListener(ev, f); };
  on("#model-select", "change", (e) => { S.model = e.target.value; renderToolOptions(); drawMarks(); });
  on("#proxy-select", "change", (e) => { S.proxy = e.target.value; });
  on("#light-name", "change", (e) => { S.light = e.target.value; });
  on("#apply-lines", "click", applyLines);
  on("#add-to", "change", (e) => { S.addTo = e.target.value; });
  on("#hypothesis", "change", (e) => { S.hypothesis = e.target.value; liveFit(); });
  on("#find-shadows", "click", () => run("shadows", { light: S.light }).catch(() => {}));
  on("#clear-lines", "click", () => { S.lines = []; S.fit = null; renderToolOptions(); drawMarks(); });
  on("#apply-polygon", "click", applyPolygon);
  on("#apply-camera", "click", applyCamera);
  on("#plane-name", "change", (e) => { S.planeName = e.target.value; });
  on("#object-select", "change", (e) => { S.object = e.target.value; });
  on("#place-scale", "change", (e) => { S.scale = e.target.value ? +e.target.value : null; });
  on("#place-name", "change", (e) => { S.newObject = e.target.value.trim(); });
  on("#place-ref", "change", (e) => { S.reference = e.target.value.trim(); });
  on("#place-anchor", "change", (e) => { S.anchor = e.target.value; });
  on("#place-yaw", "change", (e) => { S.yaw = +e.target.value || 0; if (S.placeAt) applyPlace().catch(() => {}); });
  on("#clear-polygon", "click", () => { S.polygon = []; renderToolOptions(); drawMarks(); });
  el.querySelectorAll(".combo").forEach((c) => c.addEventListener("click", () => {
    S.combo = c.dataset.combo; renderToolOptions();
  }));
}

function fitText() {
  const f = S.fit;
  if (!f) return S.lines.length < 2 ? "draw at least 2 lines" : "…";
  if (f.error) return `<span class="err">${f.error}</span>`;
  const r = f.fit || {};
  const o = f.orientation || {};
  const ang = (k) => o[k] ? ` — elevation ${o[k].elevation_deg.toFixed(1)}°, azimuth ${o[k].azimuth_deg.toFixed(1)}°` : "";
  let t = `hypothesis: <b>${f.hypothesis || r.hypothesis}</b>`;
  if (r.residual_parallel_px !== undefined) t += `<br>parallel residual ${r.residual_parallel_px.toFixed(2)} px${ang("parallel")}`;
  if (r.residual_converging_px !== null && r.residual_converging_px !== undefined)
    t += `<br>converging residual ${r.residual_converging_px.toFixed(2)} px${ang("converging")}`;
  if (o["3d"]) t += `<br>3-D (depth)${ang("3d")}`;
  t += `<br>direction (world) ${f.direction_world.map((v) => v.toFixed(3)).join(", ")}`;
  if (f.elevation_deg !== null && f.elevation_deg !== undefined) t += `<br>elevation over the ground ${f.elevation_deg.toFixed(1)}°`;
  if (f.ambiguous) t += `<br><span class="err">${f.ambiguous}</span>`;
  if (f.why_not_3d) t += `<br><span class="hint">not 3-D: ${f.why_not_3d}</span>`;
  return t;
}

function planeText() {
  const f = S.planeFit;
  if (!f) return "";
  let t = `normal ${f.normal.map((v) => v.toFixed(4)).join(", ")}<br>${f.points} points`;
  if (f.inlier_fraction !== undefined && f.inlier_fraction !== null)
    t += `, inliers ${(100 * f.inlier_fraction).toFixed(1)} %`;
  if (f.rms_mm !== undefined && f.rms_mm !== null) t += `, RMS ${f.rms_mm.toFixed(2)} mm`;
  if (f.camera_height !== undefined) t += `<br>camera ${f.camera_height.toFixed(3)} above it`;
  return t;
}

function renderOverlayList() {
  const st = S.state;
  const items = [];
  for (const p of st.proxies) if (p.has_mask) items.push(["proxy", p.path, `proxy mask ${p.path}`]);
  for (const l of st.lights) if (l.has_shadow_mask) items.push(["shadow", l.path, `shadow mask ${l.path}`]);
  for (const l of st.lights) if (l.has_ratio) items.push(["ratio", l.path, `ratio image ${l.path} (qcusd shadows)`]);
  items.push(["preview", "changed", "changed region (preview)"]);
  items.push(["preview", "ratio", "ratio composite/plate (preview)"]);
  $("#overlay-list").innerHTML = items.map(([k, p, label]) => {
    const key = k + ":" + p;
    return `<label><input type="checkbox" data-key="${key}" ${S.overlays[key] ? "checked" : ""}> ${label}</label><br>`;
  }).join("");
  $("#overlay-list").querySelectorAll("input").forEach((i) => i.addEventListener("change", () => {
    S.overlays[i.dataset.key] = i.checked; drawOverlays();
  }));
  drawOverlays();
}

function drawOverlays() {
  const box = $("#overlays");
  box.innerHTML = "";
  for (const [key, on] of Object.entries(S.overlays)) {
    if (!on) continue;
    const [kind, prim] = [key.slice(0, key.indexOf(":")), key.slice(key.indexOf(":") + 1)];
    const img = document.createElement("img");
    img.src = kind === "preview" ? url("/img/preview/" + prim, { g: S.previewGen, s: S.previewSpp })
                                 : url("/img/overlay/" + kind, { prim, v: S.state.history.length });
    img.style.width = S.W + "px"; img.style.height = S.H + "px";
    img.dataset.key = key;
    box.appendChild(img);
  }
}

// ---------------------------------------------------------------- marks (SVG, plate pixels)
function el(name, attrs, text) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}

function drawMarks() {
  const svg = $("#marks");
  svg.innerHTML = "";
  if (!S.state) return;
  const m = model();
  if (m && (S.tool === "sample" || S.tool === "ambient")) {
    const k = m.kernel;
    for (const c of m.combinations) {
      const p = c.pending || c.pixel;
      if (!p) continue;
      svg.appendChild(el("rect", { class: "kernel", x: p[0] - (k - 1) / 2, y: p[1] - (k - 1) / 2, width: k, height: k }));
      svg.appendChild(el("text", { x: p[0] + k, y: p[1] - k }, c.label + (c.pending ? "*" : "")));
    }
    if (S.hover) {  // the kernel's footprint under the cursor: what a click would average
      svg.appendChild(el("rect", { class: "kernel hover", x: S.hover[0] - (k - 1) / 2, y: S.hover[1] - (k - 1) / 2,
        width: k, height: k }));
    }
    const a = m.pending_ambient || m.ambient_pixel;
    if (a) {
      svg.appendChild(el("rect", { class: "kernel", x: a[0] - (k - 1) / 2, y: a[1] - (k - 1) / 2, width: k, height: k }));
      svg.appendChild(el("text", { x: a[0] + k, y: a[1] - k }, "ambient"));
    }
  }
  if (S.tool === "lines") {
    for (const [o, s] of S.lines) {
      svg.appendChild(el("line", { x1: o[0], y1: o[1], x2: s[0], y2: s[1] }));
      svg.appendChild(el("circle", { class: "dot", cx: o[0], cy: o[1], r: 2 }));
    }
    if (S.pendingPoint) svg.appendChild(el("circle", { class: "dot", cx: S.pendingPoint[0], cy: S.pendingPoint[1], r: 3 }));
  }
  if (S.tool === "ball" && S.ball.length) {
    const [c, r] = S.ball;
    svg.appendChild(el("circle", { class: "dot", cx: c[0], cy: c[1], r: 2 }));
    if (r) svg.appendChild(el("circle", { cx: c[0], cy: c[1], r: Math.hypot(r[0] - c[0], r[1] - c[1]) }));
  }
  if (S.tool === "plane") {
    if (S.planeRect) {
      const [x0, y0, x1, y1] = S.planeRect;
      svg.appendChild(el("rect", { class: "kernel", x: Math.min(x0, x1), y: Math.min(y0, y1),
        width: Math.abs(x1 - x0), height: Math.abs(y1 - y0) }));
    }
    for (const p of S.planePoints) svg.appendChild(el("circle", { class: "dot", cx: p[0], cy: p[1], r: 3 }));
  }
  if (S.tool === "place" && S.placeAt) {
    svg.appendChild(el("circle", { cx: S.placeAt[0], cy: S.placeAt[1], r: 6 }));
    svg.appendChild(el("text", { x: S.placeAt[0] + 10, y: S.placeAt[1] - 10 }, `yaw ${S.yaw}°`));
  }
  if (S.tool === "polygon" && S.polygon.length)
    svg.appendChild(el("polyline", { points: S.polygon.map((p) => p.join(",")).join(" ") }));
}

// ---------------------------------------------------------------- tools
async function run(tool, params) {
  try {
    status(tool + " …");
    const done = await api("/api/tool/" + tool, params);
    status(done.command || "");
    await loadState();
    pollPreview();
    return done;
  } catch (e) {
    status(e.message, true);
    throw e;
  }
}

async function click(x, y, ev) {
  const ix = Math.floor(x), iy = Math.floor(y);
  if (ix < 0 || iy < 0 || ix >= S.W || iy >= S.H) return;
  if (S.tool === "sample") {
    const m = model();
    if (!m) return status("no shadow model in the shot", true);
    const combo = S.combo || (m.missing[0] || m.combinations[0].label);
    S.combo = combo;
    await run("sample", { model: S.model, combo, xy: [ix, iy] });
    const m2 = model();
    if (m2 && m2.missing.length) S.combo = m2.missing[0];
    renderToolOptions();
  } else if (S.tool === "ambient") {
    await run("sample", { model: S.model, combo: "ambient", xy: [ix, iy] });
  } else if (S.tool === "lines") {
    // plate coordinates as qcusd reads them: pixel i spans [i, i + 1), its centre at i + 0.5
    const p = [Math.round(x * 10) / 10, Math.round(y * 10) / 10];
    if (!S.pendingPoint) S.pendingPoint = p;
    else { S.lines.push([S.pendingPoint, p]); S.pendingPoint = null; await liveFit(); }
    renderToolOptions(); drawMarks();
  } else if (S.tool === "ball") {
    if (S.ball.length !== 1) { S.ball = [[x, y]]; drawMarks(); }
    else {
      S.ball.push([x, y]); drawMarks();
      await run("chrome_ball", { light: S.light, centre: S.ball[0], rim: S.ball[1] });
    }
  } else if (S.tool === "plane") {
    S.planePoints.push([Math.round(x * 10) / 10, Math.round(y * 10) / 10]);
    drawMarks();
    if (S.planePoints.length === 3) await applyPlane({ points: S.planePoints });
  } else if (S.tool === "polygon") {
    S.polygon.push([+x.toFixed(1), +y.toFixed(1)]);
    renderToolOptions(); drawMarks();
  }
}

async function applyCamera() {
  const g = (k) => { const v = $("#cam-" + k).value.trim(); return v === "" ? null : +v; };
  await run("camera", { fx: g("fx"), fy: g("fy"), cx: g("cx"), cy: g("cy") });
}

async function applyPlane(params) {
  const sm = $("#plane-model") ? $("#plane-model").value : "";
  try {
    const d = await run("plane", Object.assign({ name: S.planeName, shadow_model: sm || null }, params));
    S.planeFit = d.result.fit;
  } catch (e) { S.planeFit = null; }
  S.planePoints = []; S.planeRect = null;
  renderToolOptions(); drawMarks();
}

async function applyPlace() {
  if (!S.placeAt || !S.object) return;
  const fresh = S.newObject && S.reference;  // a new object, referencing an asset (qcusd place --reference)
  const params = { object: fresh ? S.newObject : S.object, xy: S.placeAt.map((v) => Math.round(v * 10) / 10),
    yaw: S.yaw, scale: S.scale, anchor: S.anchor, reference: fresh ? S.reference : null };
  const key = JSON.stringify(params);
  if (key === S.lastPlace) return;  // the same placement again (a second change event): no new edit
  S.lastPlace = key;
  const d = await run("place", params);
  if (fresh) { S.object = S.newObject; S.newObject = ""; S.reference = ""; }
  const r = d.result;
  S.placeInfo = `on ${r.on}<br>point ${r.point.map((v) => v.toFixed(3)).join(", ")}<br>scale ${r.scale.toPrecision(4)}`;
  renderToolOptions(); drawMarks();
}

async function liveFit() {
  if (S.lines.length < 2) { S.fit = null; return; }
  try { S.fit = await api("/api/tool/light_fit", { light: S.light, pairs: S.lines, hypothesis: S.hypothesis || null }); }
  catch (e) { S.fit = { error: e.message }; }
  renderToolOptions();
}

async function applyLines() {
  await run("light_lines", { light: S.light, pairs: S.lines, hypothesis: S.hypothesis || null, add_to: S.addTo || null });
  S.lines = []; S.fit = null; renderToolOptions(); drawMarks();
}

async function applyPolygon() {
  if (S.polygon.length < 3) return;
  await run("polygon_mask", { proxy: S.proxy, points: S.polygon });
  S.polygon = []; renderToolOptions(); drawMarks();
}

async function undo() {
  try {
    const d = await api("/api/undo", {});
    status("undone: " + d.command);
    await loadState(); pollPreview();
  } catch (e) { status(e.message, true); }
}

// ---------------------------------------------------------------- preview
async function startPreview() {
  await api("/api/preview/start", {});
  pollPreview();
}

async function pollPreview() {
  if (S.polling) return;
  S.polling = true;
  try {
    for (;;) {
      const p = await api("/api/preview");
      $("#preview-status").textContent = `render ${p.generation}: ${p.status}` + (p.spp ? `, ${p.spp} spp` : "") +
        (p.error ? ` — ${p.error}` : "");
      $("#preview-status").dataset.status = p.status;
      $("#preview-status").dataset.spp = p.spp;
      if (p.generation !== S.previewGen || p.spp !== S.previewSpp) {
        S.previewGen = p.generation; S.previewSpp = p.spp;
        const sel = $("#aov");
        const keep = sel.value || "comp";
        sel.innerHTML = p.aovs.filter((a) => a !== "changed" && a !== "ratio")
          .map((a) => `<option ${a === keep ? "selected" : ""}>${a}</option>`).join("");
        showPreview();
        drawOverlays();
        $("#numbers").textContent = numbersText(p.numbers);
      }
      if (p.status !== "rendering" && p.status !== "scheduled") break;
      await new Promise((r) => setTimeout(r, 700));
    }
  } finally { S.polling = false; }
}

function numbersText(n) {
  if (!n || n.total_pixels === undefined) return "";
  const f = (v) => Array.isArray(v) ? "(" + v.map((x) => (+x).toFixed(3)).join(", ") + ")" : (+v).toFixed(4);
  const lines = [`changed region: ${n.changed_pixels} of ${n.total_pixels} px ` +
    `(${(100 * n.changed_pixels / n.total_pixels).toFixed(1)} %)`];
  const a = n.proportionality_outside;
  if (a) lines.push(`(a) composite/plate outside it: R ${f(a.R)} G ${f(a.G)} B ${f(a.B)} (must be 1)`);
  if (Array.isArray(n.shadow_ratios)) for (const r of n.shadow_ratios) {
    lines.push(`(b) ${r.shadow_model} ${r.combination}: new shadow ${f(r.ratio)} over ${r.pixels} px`);
    if (r.plate_ratio) lines.push(`    the plate's real shadows ${f(r.plate_ratio)}; difference ${f(r.mean_difference)}`);
  } else if (n.shadow_ratios) lines.push("(b) " + n.shadow_ratios);
  return lines.join("\n");
}

function showPreview() {
  const aov = $("#aov").value || "comp";
  if (!S.previewSpp) { $("#preview").removeAttribute("src"); return; }
  $("#preview").src = url("/img/preview/" + aov, { g: S.previewGen, s: S.previewSpp });
  applySlider();
}

function applySlider() {
  const v = +$("#slider").value;  // 100: all after (the preview), 0: all before (the plate)
  $("#after").style.clipPath = `inset(0 ${100 - v}% 0 0)`;
  $("#divider").style.left = (v / 100 * S.W) + "px";
  $("#divider").style.display = S.previewSpp && v > 0 && v < 100 ? "block" : "none";
}

// ---------------------------------------------------------------- events
function setTool(t) {
  S.tool = t;
  document.querySelectorAll("#tools button[data-tool]").forEach((b) => b.classList.toggle("active", b.dataset.tool === t));
  $("#viewport").classList.toggle("pan", t === "pan");
  renderToolOptions(); drawMarks();
}

function wire() {
  document.querySelectorAll("#tools button[data-tool]").forEach((b) => b.addEventListener("click", () => setTool(b.dataset.tool)));
  $("#undo").addEventListener("click", undo);
  $("#fit").addEventListener("click", fitView);
  $("#render").addEventListener("click", startPreview);
  $("#aov").addEventListener("change", showPreview);
  $("#slider").addEventListener("input", applySlider);
  const vp = $("#viewport");
  let drag = null;
  vp.addEventListener("wheel", (e) => {
    e.preventDefault();
    if (S.tool === "place" && S.placeAt && !e.ctrlKey) {  // scroll rotates the placed object
      S.yaw = ((S.yaw + (e.deltaY > 0 ? -15 : 15)) % 360 + 360) % 360;
      if (S.yaw > 180) S.yaw -= 360;
      drawMarks(); const y = $("#place-yaw"); if (y) y.value = S.yaw;
      clearTimeout(S.yawTimer);
      S.yawTimer = setTimeout(() => applyPlace().catch(() => {}), 350);
      return;
    }
    const r = vp.getBoundingClientRect();
    const mx = e.clientX - r.left, my = e.clientY - r.top;
    const f = Math.exp(-e.deltaY * 0.0015);
    const v = S.view;
    v.x = mx - (mx - v.x) * f; v.y = my - (my - v.y) * f; v.s *= f;
    applyView();
  }, { passive: false });
  let tdrag = null;  // a drag of a tool: the ground plane's rectangle, the placed object
  vp.addEventListener("mousedown", (e) => {
    if ((S.tool === "plane" || S.tool === "place") && e.button === 0 && !e.shiftKey) {
      const p = clientToPlate(e.clientX, e.clientY);
      tdrag = { start: p, cx: e.clientX, cy: e.clientY, moved: false };
      e.preventDefault();
      return;
    }
    if (S.tool === "pan" || e.button === 1 || e.shiftKey) {
      drag = { x: e.clientX, y: e.clientY, vx: S.view.x, vy: S.view.y, moved: false };
      e.preventDefault();
    }
  });
  vp.addEventListener("mousemove", (e) => {
    if (S.tool !== "sample" && S.tool !== "ambient") { if (S.hover) { S.hover = null; drawMarks(); } return; }
    const [x, y] = clientToPlate(e.clientX, e.clientY);
    S.hover = [Math.floor(x), Math.floor(y)];
    drawMarks();
  });
  window.addEventListener("mousemove", (e) => {
    if (tdrag) {
      if (Math.hypot(e.clientX - tdrag.cx, e.clientY - tdrag.cy) > 4) tdrag.moved = true;
      if (!tdrag.moved) return;
      const p = clientToPlate(e.clientX, e.clientY);
      if (S.tool === "plane") S.planeRect = [tdrag.start[0], tdrag.start[1], p[0], p[1]];
      else S.placeAt = p;
      drawMarks();
      return;
    }
    if (!drag) return;
    S.view.x = drag.vx + e.clientX - drag.x; S.view.y = drag.vy + e.clientY - drag.y;
    drag.moved = true; applyView();
  });
  window.addEventListener("mouseup", (e) => {
    drag = null;
    if (!tdrag) return;
    const t = tdrag; tdrag = null;
    const p = clientToPlate(e.clientX, e.clientY);
    if (S.tool === "plane" && t.moved) {
      const r = [t.start[0], t.start[1], p[0], p[1]].map(Math.round);
      applyPlane({ region: r }).catch(() => {});
    } else if (S.tool === "place") {
      S.placeAt = t.moved ? p : t.start;  // a click places, a drag moves
      applyPlace().catch(() => {});
    } else if (S.tool === "plane") {
      click(t.start[0], t.start[1]).catch(() => {});
    }
  });
  vp.addEventListener("click", (e) => {
    if (S.tool === "pan" || S.tool === "plane" || S.tool === "place" || e.shiftKey) return;
    const [x, y] = clientToPlate(e.clientX, e.clientY);
    click(x, y, e).catch(() => {});
  });
  vp.addEventListener("dblclick", (e) => { if (S.tool === "polygon") { e.preventDefault(); applyPolygon(); } });
  window.addEventListener("keydown", (e) => { if ((e.ctrlKey || e.metaKey) && e.key === "z") { e.preventDefault(); undo(); } });
  window.addEventListener("resize", fitView);
}

async function main() {
  wire();
  $("#plate").src = url("/img/plate");
  await loadState();
  pollPreview();
}

window.studio = { S, plateToClient, clientToPlate, loadState, setTool };
main().catch((e) => status(e.message, true));
