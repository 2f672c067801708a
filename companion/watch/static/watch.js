// companion watch page: plain JS + canvas. One WebSocket; every frame redraws the view.
// Frame: mission local frame, metres, north up (screen x = east, screen y = -north).
"use strict";

const W = (window.__watch = {
  mission: null, state: null, trails: {}, authorized: false, mode: "live",
  stats: { frames: 0, times: [], arrivals: [], parse: [], intervals: [], work: [] },
  view: null,
});
const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get("token") || "";
let ws = null;
let pending = null; // {action, target} awaiting confirmation

function colour(id) { return `hsl(${(id * 137.508) % 360}, 80%, 62%)`; }
function fmt(x, nd = 1) { return x === null || x === undefined ? "–" : Number(x).toFixed(nd); }

// ---- connection ---------------------------------------------------------------------
function connect() {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  ws = new WebSocket(`${proto}://${location.host}/ws?token=${encodeURIComponent(token)}`);
  ws.onopen = () => { $("source").textContent = "connected"; };
  ws.onclose = () => { $("source").textContent = "disconnected, retrying…"; setTimeout(connect, 1000); };
  ws.onmessage = (ev) => {
    const t0 = performance.now();
    let msg;
    try { msg = JSON.parse(ev.data); } catch (e) { notice(`bad frame from server: ${e}`, true); return; }
    const h = handlers[msg.type];
    if (h) h(msg);
    if (msg.type === "state") {
      const s = W.stats;
      s.frames += 1;
      s.arrivals.push(t0);
      s.parse.push(performance.now() - t0);
      trim(s);
    }
  };
}

function trim(s) {
  for (const k of ["times", "arrivals", "parse", "intervals", "work"]) if (s[k].length > 4000) s[k].splice(0, 2000);
}

// Frames are drawn in requestAnimationFrame (at most one per display frame, never queued);
// the table and readouts, which cost layout, refresh at most every TABLE_MS.
// Stats (read by bench/bench_watch.py): ``work`` is a drawn frame's time from the start of
// its animation frame to the end of its rendering (script, style, layout, paint: a message
// posted in the rAF callback runs right after the frame is rendered); ``times`` the script
// part with the frame's JSON parse; ``intervals`` from a drawn frame to the next one.
const TABLE_MS = 250;
let dirty = false, lastTable = 0, drawnAt = null, frameStart = 0;
const afterPaint = new MessageChannel();
afterPaint.port1.onmessage = () => { W.stats.work.push(performance.now() - frameStart); };
function frame(ts) {
  const s = W.stats;
  if (drawnAt !== null) { s.intervals.push(ts - drawnAt); drawnAt = null; }
  if (dirty) {
    const t0 = performance.now();
    dirty = false;
    draw();
    if (t0 - lastTable >= TABLE_MS) { lastTable = t0; updatePanel(W.state); }
    s.times.push(performance.now() - t0 + (s.parse[s.parse.length - 1] || 0));
    drawnAt = frameStart = ts;
    afterPaint.port2.postMessage(0);
  }
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);

function send(obj) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(obj)); }

function notice(text, bad) {
  const n = $("notice");
  n.hidden = false; n.textContent = text; n.className = bad ? "bad" : "";
}

const handlers = {
  hello(m) {
    W.mission = m.mission; W.authorized = m.authorized; W.mode = m.mode; W.trails = {};
    W.view = null;
    for (const [id, pts] of Object.entries(m.trails || {})) W.trails[id] = pts.slice();
    $("mission-name").textContent = m.mission ? `mission ${m.mission.name}` : "no mission";
    $("source").textContent = m.mode === "replay" ? "replay" : "live";
    $("rights").textContent = m.authorized ? "actions enabled" : "view only (no token): actions refused";
    $("events").innerHTML = "";
    addEvents(m.events || []);
    for (const p of m.problems || []) notice(p, true);
    $("replay-bar").hidden = m.mode !== "replay";
    for (const b of document.querySelectorAll("header button")) b.hidden = m.mode === "replay";
  },
  state(m) { applyState(m); dirty = true; },
  accepted(m) { notice(`${m.action} sent to vehicle(s) ${m.targets.join(", ")}; ACKs in the table and log`); },
  refused(m) { notice(m.reason, true); },
  error(m) { notice(`server: ${m.error}`, true); },
  replay(m) {},
  pong() {},
};

// ---- state --------------------------------------------------------------------------
function applyState(m) {
  W.state = m;
  if (m.trails) {
    W.trails = {};
    for (const [id, pts] of Object.entries(m.trails)) W.trails[id] = pts.slice();
    if (m.clear_events) $("events").innerHTML = "";
  }
  for (const v of m.vehicles) {
    if (v.n === null) continue;
    const tr = W.trails[v.id] || (W.trails[v.id] = []);
    const last = tr[tr.length - 1];
    if (!last || Math.hypot(v.n - last[0], v.e - last[1]) >= 0.5) tr.push([v.n, v.e, v.alt]);
    if (tr.length > 400) tr.splice(0, tr.length - 400);
  }
  addEvents(m.events);
  $("sep-now").textContent = fmt(m.sep.now, 2);
  $("sep-min").textContent = fmt(m.sep.min, 2);
  if (m.replay) updateReplay(m.replay);
}

function updatePanel(m) {
  if (!m) return;
  $("sep-min-pair").textContent = m.sep.min_pair ? `(${m.sep.min_pair.join("–")} at ${fmt(m.sep.min_t)} s)` : "";
  const p = m.progress;
  $("progress").textContent = p ? `${p.reached}/${p.waypoints} waypoints` + (p.fraction === null ? "" : ` · ${Math.round(p.fraction * 100)} %`) : "–";
  $("clock").textContent = fmt(m.t, 1);
  const a = W.stats.arrivals;
  if (a.length > 10) $("rate").textContent = fmt(10000 / (a[a.length - 1] - a[a.length - 11]), 1);
  const warn = (m.warnings || []).join("\n");
  if (warn !== W.lastWarn) {
    W.lastWarn = warn;
    $("warnings").innerHTML = "";
    for (const w of m.warnings || []) { const d = document.createElement("div"); d.textContent = w; $("warnings").appendChild(d); }
  }
  updateTable(m.vehicles);
}

function addEvents(evs) {
  const ol = $("events");
  for (const e of evs) {
    const li = document.createElement("li");
    li.className = e.level;
    li.textContent = `${fmt(e.t, 1)}  ${e.id ? "v" + e.id : "watch"}  ${e.kind}: ${e.text}`;
    ol.insertBefore(li, ol.firstChild);
  }
  while (ol.childNodes.length > 300) ol.removeChild(ol.lastChild);
}

const rows = {};
function cell(tr, i, text, cls) {
  const td = tr.children[i];
  if (td.textContent !== text) td.textContent = text;
  const c = cls || "";
  if (td.className !== c) td.className = c;
}
function updateTable(vs) {
  const tb = document.querySelector("#vehicles tbody");
  for (const v of vs) {
    let tr = rows[v.id];
    if (!tr) {
      tr = rows[v.id] = document.createElement("tr");
      tr.dataset.id = v.id;
      tr.innerHTML = "<td></td>".repeat(9) +
        `<td><button class="hold" data-action="hold" data-target="${v.id}">Hold</button>` +
        `<button class="land" data-action="land" data-target="${v.id}">Land</button></td>`;
      tr.children[0].style.color = colour(v.id);
      tb.appendChild(tr);
    }
    const nb = Object.entries(v.neighbour_ages).map(([k, a]) => `${k}:${fmt(a)}`).join(" ");
    cell(tr, 0, String(v.id) + (v.leader ? " L" : ""));
    cell(tr, 1, v.mode);
    cell(tr, 2, v.armed ? "✓" : "–");
    cell(tr, 3, v.phase || "–");
    cell(tr, 4, v.battery === null ? "–" : `${Math.round(v.battery)} %`);
    cell(tr, 5, `${fmt(v.link_age)} s`, v.link_age !== null && v.link_age > 2 ? "stale" : "");
    cell(tr, 6, nb || (v.agent_age !== null ? `bus ${fmt(v.agent_age)} s` : "–"));
    cell(tr, 7, v.failsafe || "–");
    cell(tr, 8, (W.state.acks || {})[v.id] || "–");
    for (const i of [6, 8]) {  // cut to the column: the whole text on hover
      const td = tr.children[i];
      if (td.title !== td.textContent) td.title = td.textContent;
    }
    tr.className = v.failsafe ? "fs" : "";
    tr.children[9].hidden = W.mode === "replay";
  }
}

// ---- actions ------------------------------------------------------------------------
document.addEventListener("click", (ev) => {
  const b = ev.target.closest("button[data-action]");
  if (!b) return;
  const target = b.dataset.target === "all" ? "all" : Number(b.dataset.target);
  const n = W.state ? W.state.vehicles.length : 0;
  const who = target === "all" ? `all ${n} vehicles` : `vehicle ${target}`;
  pending = { type: "action", action: b.dataset.action, target };
  $("confirm-text").textContent = `${b.textContent.replace(" all", "")} ${who}? This commands the autopilot${target === "all" ? "s" : ""} directly.`;
  $("confirm").hidden = false;
});
$("confirm-yes").onclick = () => { if (pending) send(pending); pending = null; $("confirm").hidden = true; };
$("confirm-no").onclick = () => { pending = null; $("confirm").hidden = true; };

// ---- replay -------------------------------------------------------------------------
let sliding = false;
for (const s of [0.25, 0.5, 1, 2, 4, 8, 16]) {
  const o = document.createElement("option"); o.value = s; o.textContent = `${s}×`; if (s === 1) o.selected = true;
  $("speed").appendChild(o);
}
$("play").onclick = () => send({ type: "replay", op: "play" });
$("pause").onclick = () => send({ type: "replay", op: "pause" });
$("speed").onchange = () => send({ type: "replay", op: "speed", speed: Number($("speed").value) });
$("slider").oninput = () => { sliding = true; };
$("slider").onchange = () => { sliding = false; send({ type: "replay", op: "seek", t: Number($("slider").value) }); };
function updateReplay(r) {
  const s = $("slider");
  if (Number(s.max) !== r.duration) s.max = r.duration;
  if (!sliding) s.value = r.t;
  $("rtime").textContent = `${fmt(r.t)} / ${fmt(r.duration)} s ${r.playing ? "▶" : "⏸"} ${r.speed}×`;
}

// ---- drawing ------------------------------------------------------------------------
function sizeCanvas(c) {
  const r = c.getBoundingClientRect(), d = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(r.width * d)), h = Math.max(1, Math.round(r.height * d));
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  return d;
}

function bounds() {
  let n0 = Infinity, n1 = -Infinity, e0 = Infinity, e1 = -Infinity;
  const add = (n, e, r = 0) => { n0 = Math.min(n0, n - r); n1 = Math.max(n1, n + r); e0 = Math.min(e0, e - r); e1 = Math.max(e1, e + r); };
  const m = W.mission;
  if (m) {
    for (const p of m.route) add(p[0], p[1]);
    if (m.fence) for (const z of m.fence.inclusion) zonePoints(z, add);
  }
  if (W.state) for (const v of W.state.vehicles) if (v.n !== null) add(v.n, v.e, 5);
  if (!isFinite(n0)) { n0 = -50; n1 = 50; e0 = -50; e1 = 50; }
  return { n0, n1, e0, e1 };
}
function zonePoints(z, add) {
  if (z.polygon) for (const p of z.polygon) add(p[0], p[1]);
  else add(z.circle[0], z.circle[1], z.circle[2]);
}

function fit(c, d) {
  const b = bounds(), v = W.view;
  const inside = v && b.n0 >= v.n0 && b.n1 <= v.n1 && b.e0 >= v.e0 && b.e1 <= v.e1 && v.w === c.width && v.h === c.height;
  if (inside) return v;
  const padN = (b.n1 - b.n0) * 0.08 + 5, padE = (b.e1 - b.e0) * 0.08 + 5;
  const n0 = b.n0 - padN, n1 = b.n1 + padN, e0 = b.e0 - padE, e1 = b.e1 + padE;
  const k = Math.min(c.width / (e1 - e0), c.height / (n1 - n0));
  const cn = (n0 + n1) / 2, ce = (e0 + e1) / 2;
  W.view = { k, cn, ce, w: c.width, h: c.height, d,
    n0: cn - c.height / k / 2, n1: cn + c.height / k / 2, e0: ce - c.width / k / 2, e1: ce + c.width / k / 2 };
  return W.view;
}
function X(v, e) { return v.w / 2 + (e - v.ce) * v.k; }
function Y(v, n) { return v.h / 2 - (n - v.cn) * v.k; }

function path(ctx, v, z) {
  ctx.beginPath();
  if (z.polygon) { z.polygon.forEach((p, i) => (i ? ctx.lineTo : ctx.moveTo).call(ctx, X(v, p[1]), Y(v, p[0]))); ctx.closePath(); }
  else ctx.arc(X(v, z.circle[1]), Y(v, z.circle[0]), z.circle[2] * v.k, 0, 2 * Math.PI);
}

function draw() {
  const c = $("map"), d = sizeCanvas(c), ctx = c.getContext("2d");
  const v = fit(c, d);
  ctx.fillStyle = "#0c1117"; ctx.fillRect(0, 0, c.width, c.height);
  ctx.lineWidth = d; ctx.font = `${11 * d}px system-ui`;
  grid(ctx, v, d);
  const m = W.mission;
  if (m) drawMission(ctx, v, d, m);
  const st = W.state;
  if (!st) return;
  const byId = {};
  for (const veh of st.vehicles) byId[veh.id] = veh;
  for (const [id, tr] of Object.entries(W.trails)) {
    if (tr.length < 2) continue;
    ctx.strokeStyle = colour(Number(id)); ctx.globalAlpha = 0.45; ctx.beginPath();
    tr.forEach((p, i) => (i ? ctx.lineTo : ctx.moveTo).call(ctx, X(v, p[1]), Y(v, p[0])));
    ctx.stroke(); ctx.globalAlpha = 1;
  }
  for (const [a, b, dist, level] of st.sep.pairs) {
    const p = byId[a], q = byId[b];
    if (!p || !q) continue;
    ctx.strokeStyle = level === "collision" ? "#ff3b3b" : "#ffd166"; ctx.lineWidth = 2 * d;
    ctx.beginPath(); ctx.moveTo(X(v, p.e), Y(v, p.n)); ctx.lineTo(X(v, q.e), Y(v, q.n)); ctx.stroke();
    ctx.fillStyle = ctx.strokeStyle;
    ctx.fillText(`${dist.toFixed(1)} m`, (X(v, p.e) + X(v, q.e)) / 2 + 4 * d, (Y(v, p.n) + Y(v, q.n)) / 2);
    ctx.lineWidth = d;
  }
  for (const veh of st.vehicles) drawVehicle(ctx, v, d, veh);
  scaleBar(ctx, v, d);
  drawAlt(st);
}

function grid(ctx, v, d) {
  const step = niceStep(120 * d / v.k);
  ctx.strokeStyle = "#1a2330"; ctx.beginPath();
  for (let e = Math.ceil(v.e0 / step) * step; e <= v.e1; e += step) { ctx.moveTo(X(v, e), 0); ctx.lineTo(X(v, e), v.h); }
  for (let n = Math.ceil(v.n0 / step) * step; n <= v.n1; n += step) { ctx.moveTo(0, Y(v, n)); ctx.lineTo(v.w, Y(v, n)); }
  ctx.stroke();
  ctx.fillStyle = "#8a96a3"; ctx.fillText("N ↑", 10 * d, 18 * d);
}
function niceStep(x) {
  const p = Math.pow(10, Math.floor(Math.log10(x))), f = x / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}
function scaleBar(ctx, v, d) {
  const len = niceStep(v.w / v.k / 5), px = len * v.k, x = 16 * d, y = v.h - 18 * d;
  ctx.strokeStyle = "#dde3ea"; ctx.lineWidth = 2 * d; ctx.beginPath();
  ctx.moveTo(x, y - 5 * d); ctx.lineTo(x, y); ctx.lineTo(x + px, y); ctx.lineTo(x + px, y - 5 * d); ctx.stroke();
  ctx.fillStyle = "#dde3ea"; ctx.fillText(`${len} m`, x + px / 2 - 12 * d, y - 8 * d); ctx.lineWidth = d;
  W.view.scale_m = len; W.view.scale_px = px;
}

function drawMission(ctx, v, d, m) {
  if (m.fence) {
    ctx.setLineDash([8 * d, 5 * d]); ctx.strokeStyle = "#4fc3f7";
    for (const z of m.fence.inclusion) { path(ctx, v, z); ctx.stroke(); }
    ctx.setLineDash([]); ctx.fillStyle = "rgba(255,80,80,0.18)"; ctx.strokeStyle = "#ff6b6b";
    for (const z of m.fence.exclusion) { path(ctx, v, z); ctx.fill(); ctx.stroke(); }
  }
  ctx.fillStyle = "rgba(160,160,160,0.35)"; ctx.strokeStyle = "#9e9e9e";
  for (const o of m.obstacles) { path(ctx, v, o); ctx.fill(); ctx.stroke(); }
  ctx.strokeStyle = "#7e8c9a"; ctx.setLineDash([4 * d, 4 * d]); ctx.beginPath();
  m.route.forEach((p, i) => (i ? ctx.lineTo : ctx.moveTo).call(ctx, X(v, p[1]), Y(v, p[0])));
  ctx.stroke(); ctx.setLineDash([]);
  const reached = W.state && W.state.progress ? W.state.progress.reached : 0;
  m.waypoints.forEach((w, i) => {
    ctx.strokeStyle = i < reached ? "#4caf50" : "#cfd8dc";
    ctx.beginPath(); ctx.arc(X(v, w.pos[1]), Y(v, w.pos[0]), Math.max(4 * d, w.r * v.k), 0, 2 * Math.PI); ctx.stroke();
    ctx.fillStyle = "#cfd8dc"; ctx.fillText(`WP${i}`, X(v, w.pos[1]) + 6 * d, Y(v, w.pos[0]) - 6 * d);
  });
}

function drawVehicle(ctx, v, d, veh) {
  if (veh.n === null) return;
  const x = X(v, veh.e), y = Y(v, veh.n), col = colour(veh.id);
  if (veh.slot) {
    const sx = X(v, veh.slot[1]), sy = Y(v, veh.slot[0]);
    ctx.strokeStyle = col; ctx.setLineDash([3 * d, 3 * d]);
    ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(sx, sy); ctx.stroke(); ctx.setLineDash([]);
    ctx.beginPath(); ctx.arc(sx, sy, 5 * d, 0, 2 * Math.PI); ctx.stroke();
  }
  if (veh.vn !== null) {  // velocity: where it will be in 2 s
    ctx.strokeStyle = col; ctx.beginPath(); ctx.moveTo(x, y);
    ctx.lineTo(X(v, veh.e + 2 * veh.ve), Y(v, veh.n + 2 * veh.vn)); ctx.stroke();
  }
  const yaw = veh.yaw === null ? 0 : veh.yaw, s = 9 * d;
  ctx.save(); ctx.translate(x, y); ctx.rotate(yaw);
  ctx.fillStyle = veh.failsafe ? "#ff3b3b" : col;
  ctx.beginPath(); ctx.moveTo(0, -s); ctx.lineTo(0.6 * s, 0.7 * s); ctx.lineTo(0, 0.35 * s); ctx.lineTo(-0.6 * s, 0.7 * s); ctx.closePath(); ctx.fill();
  ctx.restore();
  if (veh.leader || (W.mission && W.mission.leader === veh.id)) {
    ctx.strokeStyle = "#fff"; ctx.beginPath(); ctx.arc(x, y, 13 * d, 0, 2 * Math.PI); ctx.stroke();
  }
  ctx.fillStyle = "#fff"; ctx.fillText(`${veh.id} ${veh.mode}`, x + 12 * d, y + 4 * d);
}

function drawAlt(st) {
  const c = $("alt"), d = sizeCanvas(c), ctx = c.getContext("2d");
  ctx.fillStyle = "#0f141b"; ctx.fillRect(0, 0, c.width, c.height);
  const m = W.mission, fenceTop = m && m.fence && m.fence.max_alt;
  let top = Math.max(10, fenceTop || 0, ...st.vehicles.map((v) => v.alt || 0)) * 1.15;
  const Ya = (a) => c.height - 20 * d - (a / top) * (c.height - 40 * d);
  ctx.font = `${10 * d}px system-ui`; ctx.fillStyle = "#8a96a3"; ctx.strokeStyle = "#2c3a4b";
  const step = niceStep(top / 6);
  for (let a = 0; a <= top; a += step) { ctx.beginPath(); ctx.moveTo(0, Ya(a)); ctx.lineTo(c.width, Ya(a)); ctx.stroke(); ctx.fillText(`${a} m`, 2 * d, Ya(a) - 2 * d); }
  if (fenceTop) { ctx.strokeStyle = "#4fc3f7"; ctx.setLineDash([6 * d, 4 * d]); ctx.beginPath(); ctx.moveTo(0, Ya(fenceTop)); ctx.lineTo(c.width, Ya(fenceTop)); ctx.stroke(); ctx.setLineDash([]); }
  st.vehicles.forEach((v, i) => {
    if (v.alt === null) return;
    const x = 40 * d + (i % 4) * 12 * d, y = Ya(v.alt);
    ctx.fillStyle = colour(v.id); ctx.fillRect(x - 4 * d, y - 2 * d, 8 * d, 4 * d);
    if (st.vehicles.length <= 12) ctx.fillText(String(v.id), x + 6 * d, y + 3 * d);
  });
}

window.addEventListener("resize", () => { W.view = null; if (W.state) draw(); });
connect();
