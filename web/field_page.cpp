// SPDX-License-Identifier: Apache-2.0
#include "web/field_page.h"

namespace rigcal::web {
namespace {

// Data from the status is put into the page with textContent and attributes
// only, never as markup.
constexpr const char* kPage = R"html(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>rigcal field capture</title>
<style>
  body { font: 14px/1.35 system-ui, sans-serif; margin: 0; background: #f4f4f2; color: #222; }
  header { display: flex; flex-wrap: wrap; align-items: center; gap: 12px; padding: 10px 16px;
           background: #26323a; color: #fff; }
  header h1 { font-size: 17px; margin: 0 8px 0 0; font-weight: 600; }
  button { font: inherit; padding: 6px 14px; border-radius: 4px; border: 1px solid #889;
           background: #fff; cursor: pointer; }
  button:disabled { opacity: .5; cursor: default; }
  #action { font-weight: 600; }
  #message { flex: 1 1 200px; opacity: .85; }
  .verdict { display: inline-block; padding: 1px 8px; border-radius: 9px; font-weight: 600;
             text-transform: uppercase; font-size: 12px; letter-spacing: .04em; }
  .v-aim { background: #f3c2bd; color: #7a1a10; }
  .v-ok { background: #f5e2a8; color: #6a4b00; }
  .v-enough { background: #bfe6c4; color: #11531b; }
  .legend { display: flex; flex-wrap: wrap; gap: 14px; padding: 6px 16px; font-size: 13px; }
  .legend span::before { content: ""; display: inline-block; width: 11px; height: 11px;
                         margin-right: 5px; vertical-align: -1px; border-radius: 2px;
                         background: var(--c); }
  #cameras { display: grid; grid-template-columns: repeat(auto-fill, minmax(330px, 1fr));
             gap: 12px; padding: 6px 16px 16px; }
  .camera { background: #fff; border-radius: 6px; padding: 8px; box-shadow: 0 1px 3px #0002; }
  .camera h2 { font-size: 14px; margin: 0 0 6px; display: flex; flex-wrap: wrap; gap: 2px 8px;
               align-items: center; }
  .camera h2 .name { white-space: nowrap; }
  .camera h2 .id { font-weight: 400; color: #667; flex-basis: 100%; overflow-wrap: anywhere;
                   font-size: 12px; }
  .advice { font-size: 12px; color: #6a4b00; margin: 6px 0 0; }
  .advice:empty { display: none; }
  .views { display: flex; gap: 6px; }
  .thumb { width: 62%; aspect-ratio: 16 / 9; object-fit: contain; background: #111; }
  .heat { width: 38%; aspect-ratio: 16 / 9; background: #eee; align-self: flex-start; }
  dl { display: grid; grid-template-columns: auto auto auto auto; gap: 1px 10px; margin: 6px 0 0;
       font-size: 13px; }
  dt { color: #667; } dd { margin: 0; font-variant-numeric: tabular-nums; }
  #report-box { padding: 0 16px 16px; }
  #report-box iframe { width: 100%; height: 70vh; border: 1px solid #ccd; background: #fff; }
</style>
</head>
<body>
<header>
  <h1>rigcal field capture</h1>
  <span>rig <span id="rig-verdict" class="verdict">-</span></span>
  <span id="epochs">epochs -</span>
  <button id="trigger" type="button">Take epoch</button>
  <button id="calibrate" type="button">Calibrate now</button>
  <span id="action"></span>
  <span id="message">connecting...</span>
</header>
<div class="legend">
  <span style="--c:#00c800">labelled control point</span>
  <span style="--c:#ffc800">unlabelled marker</span>
  <span style="--c:#ff0000">rejected (coding error)</span>
  <span style="--c:#e040e0">too small to read</span>
  <span style="--c:linear-gradient(90deg,#eef,#2050d0)">heat map: stored observations per cell</span>
</div>
<div id="cameras"></div>
<div id="report-box" hidden><h2>Latest report</h2>
  <p><a id="report" href="#" target="_blank">open the report</a></p>
  <iframe id="report-frame" title="latest calibration report"></iframe></div>
<script>
"use strict";
const token = new URLSearchParams(location.search).get("token") || "";
const withToken = (url) => token ? url + (url.includes("?") ? "&" : "?") +
    "token=" + encodeURIComponent(token) : url;
const headers = token ? { "Authorization": "Bearer " + token } : {};
const cards = new Map();
const colours = { l: "#00c800", u: "#ffc800", r: "#ff0000", s: "#e040e0" };
let minPoints = 6;

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function card(index) {
  if (cards.has(index)) return cards.get(index);
  const root = el("section", "camera");
  root.dataset.index = index;
  const title = el("h2");
  const name = el("span", "name", "cam " + index);
  const verdict = el("span", "verdict", "-");
  const id = el("span", "id");
  title.append(name, verdict, id);
  const views = el("div", "views");
  const thumb = el("img", "thumb");
  thumb.alt = "camera " + index + " preview";
  const heat = el("canvas", "heat");
  heat.width = 320; heat.height = 180;
  views.append(thumb, heat);
  const dl = el("dl");
  const field = (label, cls) => {
    const dd = el("dd", cls, "-");
    dl.append(el("dt", null, label), dd);
    return dd;
  };
  const c = {
    root, verdict, id, thumb, heat, seq: -1, loading: false,
    labelled: field("labelled now", "labelled"), coded: field("coded", "coded"),
    tooSmall: field("too small", "too-small"), unlabelled: field("unlabelled", "unlabelled"),
    coverage: field("coverage", "coverage"), clipped: field("clipped", "clipped"),
    usable: field("usable epochs", "usable"), precision: field("precision", "precision"),
    fps: field("fps / drops", "fps"),
  };
  c.advice = el("p", "advice");
  root.append(title, views, dl, c.advice);
  document.getElementById("cameras").append(root);
  cards.set(index, c);
  return c;
}

function setVerdict(node, verdict) {
  node.textContent = verdict || "-";
  node.className = node.className.replace(/\bv-\w+/g, "").trim() + " v-" + (verdict || "none");
}

function drawHeat(canvas, cam) {
  const g = canvas.getContext("2d");
  const grid = cam.coverage_grid || { cols: 16, rows: 9, counts: [] };
  const w = canvas.width, h = canvas.height;
  g.clearRect(0, 0, w, h);
  const max = Math.max(1, ...grid.counts);
  for (let r = 0; r < grid.rows; ++r) {
    for (let col = 0; col < grid.cols; ++col) {
      const n = grid.counts[r * grid.cols + col] || 0;
      const t = n === 0 ? 0 : 0.25 + 0.75 * n / max;
      g.fillStyle = n === 0 ? "#e9e9ef" :
          `rgb(${Math.round(230 - 198 * t)},${Math.round(235 - 155 * t)},${Math.round(255 - 47 * t)})`;
      g.fillRect(col * w / grid.cols + 1, r * h / grid.rows + 1, w / grid.cols - 2, h / grid.rows - 2);
    }
  }
  const p = cam.preview;
  if (!p || !p.width) return;
  canvas.style.aspectRatio = p.width + " / " + p.height;
  for (const [x, y, kind] of p.markers || []) {
    g.fillStyle = colours[kind] || "#000";
    g.beginPath();
    g.arc(x / p.width * w, y / p.height * h, 3, 0, 2 * Math.PI);
    g.fill();
  }
}

function pct(x) { return (100 * (x || 0)).toFixed(0) + "%"; }

// The projection sigma the last calibration found, or where its judging stands.
function precisionText(p, t) {
  if (!p) return "not judged";
  const at = " at " + ((t.uncertainty_distance_mm || 2000) / 1000) + " m";
  const figure = p.median_px !== undefined ?
      "\u03c3 " + p.median_px.toFixed(2) + " px" + at + " (\u2264 " + (t.projection_sigma_px || 0.4) + ")" : "";
  if (p.state === "judging") return (figure ? figure + ", " : "") + "judging " + p.epochs + " epochs";
  if (p.state === "failed") return "calibration failed";
  if (p.state === "no figure") return "no figure";
  return figure || "once the counts are enough";
}

function update(s) {
  minPoints = (s.thresholds && s.thresholds.points) || minPoints;
  setVerdict(document.getElementById("rig-verdict"), s.verdict);
  const target = s.target_epochs > 0 ? " of " + s.target_epochs : "";
  document.getElementById("epochs").textContent = "epochs " + (s.epochs || 0) + target;
  const cal = s.calibration || {};
  let msg = (s.source || "capture") + ": " + (s.state || "?");
  if (cal.state && cal.state !== "idle") msg += " \u00b7 calibration " + cal.state +
      (cal.sigma0_px !== undefined ? " (sigma0 " + cal.sigma0_px.toFixed(3) + " px)" : "") +
      (cal.message ? ": " + cal.message : "");
  document.getElementById("message").textContent = msg;
  for (const cam of s.cameras || []) {
    const c = card(cam.index);
    c.id.textContent = cam.id || "";
    setVerdict(c.verdict, cam.verdict);
    c.labelled.textContent = (cam.labelled || 0) + " / " + minPoints;
    c.coded.textContent = cam.coded || 0;
    c.tooSmall.textContent = cam.too_small || 0;
    c.unlabelled.textContent = cam.unlabelled || 0;
    c.coverage.textContent = pct(cam.coverage);
    c.clipped.textContent = "over " + pct(cam.clipped_over) + " under " + pct(cam.clipped_under);
    c.usable.textContent = cam.usable_epochs || 0;
    c.precision.textContent = precisionText(cam.precision, s.thresholds || {});
    c.advice.textContent = cam.advice || "";
    c.fps.textContent = (cam.fps || 0).toFixed(1) + " / " + (cam.drops || 0);
    drawHeat(c.heat, cam);
    const seq = cam.preview ? cam.preview.seq : -1;
    if (seq >= 0 && seq !== c.seq && !c.loading) {
      // Loaded aside and swapped in: no flicker, no half-drawn image.
      c.loading = true;
      const next = new Image();
      next.onload = () => { c.thumb.src = next.src; c.seq = seq; c.loading = false; };
      next.onerror = () => { c.loading = false; };
      next.src = withToken("/api/cameras/" + cam.index + "/preview.jpg?seq=" + seq);
    }
  }
  const box = document.getElementById("report-box");
  if (s.report && box.hidden) {
    box.hidden = false;
    document.getElementById("report").href = withToken(s.report);
    document.getElementById("report-frame").src = withToken(s.report);
  }
}

async function poll() {
  try {
    const r = await fetch(withToken("/api/status"), { headers, cache: "no-store" });
    const s = await r.json();
    if (!r.ok) throw new Error(s.error || r.statusText);
    update(s);
  } catch (e) {
    document.getElementById("message").textContent = "no status: " + e.message;
  }
  setTimeout(poll, 500);
}

// The reply goes to #action, which the status poll leaves alone: a refused
// trigger ("skipped: epochs are still being decoded") stays in view.
async function post(path, button, what) {
  const action = document.getElementById("action");
  button.disabled = true;
  action.textContent = what + "...";
  action.dataset.state = "waiting";
  try {
    const r = await fetch(withToken(path), { method: "POST", headers });
    const reply = await r.json();
    action.textContent = reply.ok
        ? (reply.epoch ? "epoch " + reply.epoch + " stored"
                       : what + (reply.pending ? ": pending" : ": started"))
        : what + ": " + (reply.error || r.statusText);
    action.dataset.state = reply.ok ? "done" : "refused";
  } catch (e) {
    action.textContent = what + ": " + e.message;
    action.dataset.state = "refused";
  }
  button.disabled = false;
}

document.getElementById("trigger").onclick = (e) => post("/api/trigger", e.target, "take epoch");
document.getElementById("calibrate").onclick = (e) => post("/api/calibrate", e.target, "calibrate");
poll();
</script>
</body>
</html>
)html";

}  // namespace

const std::string& FieldPageHtml() {
  static const std::string page(kPage);
  return page;
}

}  // namespace rigcal::web
