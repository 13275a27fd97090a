// sugar web: the page. Plain JS, no dependency, no build step. State comes from /api/stream (server-sent
// events): "state" (the whole view), "timeline" (new items). Nothing here acts unless the server was started
// with --allow-actions, and then only through POST /api/action.
"use strict";

const S = { view: null, items: new Map(), cursor: null };
const KINDS = { firing: "#1f883d", failure: "#cf222e", recovery: "#8250df", respawn: "#bf3989", component: "#6b7480" };
const LANES = ["firing", "failure", "recovery", "respawn", "component"];
const SERIES_COLORS = ["#0969da", "#bc4c00", "#1a7f37", "#8250df", "#cf222e", "#116329", "#953800", "#6639ba"];
const WINDOW_S = 60;

function esc(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
}
function clock(t) {
  if (t === null || t === undefined) return "-";
  const d = new Date(t * 1000);
  return d.toLocaleTimeString("en-GB", { hour12: false }) + "." + String(d.getMilliseconds()).padStart(3, "0");
}
function $(id) { return document.getElementById(id); }
function truthText(t) { return t === true ? "true" : t === false ? "false" : "unknown"; }
function value(v) { return v === null || v === undefined ? "-" : JSON.stringify(v); }

function connect() {
  const es = new EventSource("/api/stream");
  es.addEventListener("state", (e) => { S.view = JSON.parse(e.data); render(); });
  es.addEventListener("timeline", (e) => {
    for (const item of JSON.parse(e.data)) S.items.set(item.seq, item);
    while (S.items.size > 2000) S.items.delete(S.items.keys().next().value);
    renderTimeline();
  });
  es.addEventListener("dropped", () => { es.close(); setTimeout(connect, 500); });
  es.onopen = () => conn(true);
  es.onerror = () => conn(false); // EventSource reconnects by itself
}
function conn(on) {
  const c = $("conn");
  c.textContent = on ? "live" : "disconnected";
  c.className = "badge " + (on ? "on" : "off");
}

function items() { return Array.from(S.items.values()).sort((a, b) => a.seq - b.seq); }
function replaying() { return S.view && S.view.mode === "replay"; }
function cursorTime() {
  if (!replaying()) return null;
  const firings = items();
  if (!firings.length) return null;
  const i = Math.min(S.cursor === null ? firings.length - 1 : S.cursor, firings.length - 1);
  return firings[i].t;
}

function render() {
  const v = S.view;
  $("source").textContent = v.mode === "replay" ? "recording " + v.source : "namespace " + (v.source || "/");
  $("mode").textContent = v.mode;
  $("actions-badge").hidden = !v.allow_actions;
  document.querySelectorAll("th.act").forEach((th) => { th.hidden = !v.allow_actions; });
  renderComponents();
  renderEvents();
  renderTimeline();
}

function renderComponents() {
  const v = S.view;
  const body = $("components").tBodies[0];
  $("no-components").hidden = v.components.length > 0;
  if (v.mode === "replay") $("no-components").textContent = "A replay has no live components: step through its firings below.";
  // the action inputs keep what is typed: rows are updated in place, not rebuilt
  const seen = new Set();
  for (const c of v.components) {
    seen.add(c.name);
    let row = body.querySelector(`tr[data-component="${CSS.escape(c.name)}"]`);
    if (!row) {
      row = document.createElement("tr");
      row.dataset.component = c.name;
      row.innerHTML = "<td class=name></td><td class=lifecycle></td><td class=level></td><td class=verdict></td>" +
        "<td class=heartbeat></td><td class=restarts></td><td class=recovery></td><td class=message></td>" +
        "<td class=act></td>";
      body.appendChild(row);
      if (v.allow_actions) addButtons(row, c.name);
    }
    const ep = c.episode;
    const recovery = ep ? `${ep.state} (${ep.source}, episode ${ep.episode}, ${ep.attempts.length} attempt(s))` +
      (ep.closed ? "" : " …") : c.recovery;
    const cells = { name: c.name, lifecycle: c.lifecycle, level: c.level, verdict: c.verdict,
      heartbeat: c.heartbeat_age === null ? "never" : c.heartbeat_age.toFixed(1) + " s", restarts: c.restarts,
      recovery: recovery, message: c.message };
    for (const [k, text] of Object.entries(cells)) {
      const td = row.querySelector("td." + k);
      if (td.textContent !== String(text)) td.textContent = text;
    }
    row.dataset.lifecycle = c.lifecycle;
    row.dataset.level = c.level;
    row.querySelector("td.lifecycle").className = "lifecycle lc-" + (c.lifecycle === "?" ? "unknown" : c.lifecycle);
    row.querySelector("td.level").className = "level lvl-" + String(c.level).split("_")[0];
    row.querySelector("td.act").hidden = !v.allow_actions;
  }
  for (const row of Array.from(body.rows)) if (!seen.has(row.dataset.component)) row.remove();
}

function addButtons(row, name) {
  const td = row.querySelector("td.act");
  td.innerHTML = '<button type=button class=restart>restart</button> ' +
    '<input class=method placeholder="method"> <input class=kwargs placeholder="{}"> ' +
    '<button type=button class=call>call</button>';
  td.querySelector(".restart").onclick = () => act({ action: "restart", component: name });
  td.querySelector(".call").onclick = () => {
    let kwargs = {};
    const text = td.querySelector(".kwargs").value.trim();
    try { kwargs = text ? JSON.parse(text) : {}; } catch (e) { say(false, "kwargs: not JSON: " + e.message); return; }
    act({ action: "execute_method", component: name, method: td.querySelector(".method").value.trim(), kwargs: kwargs });
  };
}

async function act(body) {
  say(null, `${body.action} ${body.component} …`);
  try {
    const r = await fetch("/api/action", { method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body) });
    const answer = await r.json();
    say(answer.ok, answer.text);
  } catch (e) {
    say(false, String(e));
  }
}
function say(ok, text) {
  const out = $("action-result");
  out.textContent = text;
  out.className = "note " + (ok === true ? "t-true" : ok === false ? "t-false" : "");
}

function eventStatus(e) {
  if (e.polled) return ["unknown", "polled"];
  if (e.firing) return ["firing", "fires on its next evaluation"];
  if (!e.holds || !e.holds.length) return ["unknown", "no state yet"];
  const kind = e.holds[e.holds.length - 1].kind;
  if (kind === "false") return ["false", "false"];
  if (kind === "unknown") return ["unknown", "unknown"];
  return ["held", "held: " + e.holds.map((h) => h.kind).join(", ")];
}

function renderTree(node) {
  if (!node) return "";
  if (node.leaf !== undefined) {
    const why = node.truth === null ? ` (${node.unknown})` : "";
    return `<li class="leaf" data-leaf="${esc(node.leaf)}" data-truth="${truthText(node.truth)}">` +
      `<span class="t-${truthText(node.truth)}">${truthText(node.truth)}${esc(why)}</span> ` +
      `${esc(node.leaf)} <span class=opts>= ${esc(value(node.value))}</span></li>`;
  }
  return `<li><span class="t-${truthText(node.truth)}">${node.logic.toUpperCase()}: ${truthText(node.truth)}</span>` +
    `<ul>${node.children.map(renderTree).join("")}</ul></li>`;
}

function renderEvents() {
  const v = S.view;
  const box = $("events");
  $("no-events").hidden = v.events.length > 0;
  const upTo = cursorTime();
  const html = [];
  for (const e of v.events) {
    let count = e.fired !== null && e.fired !== undefined ? e.fired : e.traces;
    let last = e.last_trace;
    if (upTo !== null) { // replay: what had happened by the cursor
      const mine = items().filter((i) => i.kind === "firing" && i.event === e.name && i.t <= upTo);
      count = mine.length;
      last = mine.length ? { t: mine[mine.length - 1].t, action: mine[mine.length - 1].action, success: true,
        values: mine[mine.length - 1].values } : null;
    }
    const [cls, label] = replaying() ? ["unknown", "replay"] : eventStatus(e);
    const opts = e.options ? Object.entries(e.options).filter(([, x]) => x).map(([k, x]) => x === true ? k : `${k}=${x}`) : [];
    const lastText = last ? `${clock(last.t)}: ${Object.entries(last.values || {}).map(([k, x]) => `${k}=${JSON.stringify(x)}`).join(", ")}` +
      ` → ${last.action} ${last.success ? "ok" : "FAILED"}` : "never";
    const holds = (e.holds || []).map((h) => {
      const left = h.until ? ` (${Math.max(0, h.until - Date.now() / 1000).toFixed(1)} s left)` : "";
      return `<li class="hold" data-kind="${esc(h.kind)}">${esc(h.text)}${esc(left)}</li>`;
    }).join("");
    html.push(`<div class="event" data-event="${esc(e.name)}" data-fired="${count}" data-status="${cls}">` +
      `<h3>${esc(e.name)} <span class="status ${cls}">${esc(label)}</span></h3>` +
      `<div><code>${esc(e.condition || "")}</code></div>` +
      (opts.length ? `<div class=opts>${esc(opts.join(", "))}</div>` : "") +
      `<div>fired <b class="count">${count}</b> time(s); last: <span class="last">${esc(lastText)}</span></div>` +
      (holds && !replaying() ? `<div>why not firing now:</div><ul class="holds">${holds}</ul>` : "") +
      (e.tree && !replaying() ? `<div class="tree"><ul>${renderTree(e.tree)}</ul></div>` : "") +
      "</div>");
  }
  const text = html.join("");
  if (box.dataset.html !== text) { box.innerHTML = text; box.dataset.html = text; }
}

function renderTimeline() {
  if (!S.view) return;
  const all = items();
  const list = $("timeline");
  const upTo = cursorTime();
  if (replaying()) {
    const controls = $("replay-controls");
    controls.hidden = false;
    const slider = $("cursor");
    const at = S.cursor === null ? all.length - 1 : S.cursor; // null: the last one
    slider.max = String(Math.max(0, all.length - 1));
    slider.value = String(Math.max(0, at));
    $("cursor-text").textContent = all.length ? `firing ${at + 1} of ${all.length} at ${clock(upTo)}: ` +
      `${all[at].event}` : "no firing in the recording";
  }
  const shown = all.slice(-200).reverse();
  list.innerHTML = shown.map((i) => `<li class="k-${esc(i.kind)}${upTo !== null && i.t > upTo ? " future" : ""}" ` +
    `data-kind="${esc(i.kind)}" data-seq="${i.seq}">${esc(i.text)}</li>`).join("");
  draw(all, upTo);
}

function draw(all, upTo) {
  const canvas = $("timeline-canvas");
  const w = canvas.clientWidth || 1200, h = canvas.clientHeight || 220;
  if (canvas.width !== w) canvas.width = w;
  if (canvas.height !== h) canvas.height = h;
  const g = canvas.getContext("2d");
  g.clearRect(0, 0, w, h);
  const series = S.view.series || {};
  let t0, t1;
  if (replaying()) {
    const ts = all.map((i) => i.t);
    for (const pts of Object.values(series)) for (const p of pts) ts.push(p[0]);
    t0 = ts.length ? Math.min(...ts) : 0; t1 = ts.length ? Math.max(...ts) : 1;
    if (t1 <= t0) t1 = t0 + 1;
  } else {
    t1 = Date.now() / 1000; t0 = t1 - WINDOW_S;
  }
  const left = 80, right = w - 10, x = (t) => left + (right - left) * (t - t0) / (t1 - t0);
  const laneH = 16, lanesTop = 6, plotTop = lanesTop + laneH * LANES.length + 8, plotBottom = h - 18;
  g.font = "11px system-ui, sans-serif";
  LANES.forEach((kind, n) => {
    const y = lanesTop + n * laneH;
    g.fillStyle = "#6b7480"; g.fillText(kind, 4, y + 11);
    g.strokeStyle = "#eef0f3"; g.beginPath(); g.moveTo(left, y + laneH / 2); g.lineTo(right, y + laneH / 2); g.stroke();
    g.fillStyle = KINDS[kind];
    for (const i of all) if (i.kind === kind && i.t >= t0 && i.t <= t1) g.fillRect(x(i.t) - 2, y + 2, 4, laneH - 4);
  });
  const names = Object.keys(series);
  let lo = Infinity, hi = -Infinity;
  for (const pts of Object.values(series)) for (const p of pts) { lo = Math.min(lo, p[1]); hi = Math.max(hi, p[1]); }
  if (lo === Infinity) { lo = 0; hi = 1; }
  if (hi === lo) { hi = lo + 1; lo = lo - 1; }
  const y = (v) => plotBottom - (plotBottom - plotTop) * (v - lo) / (hi - lo);
  g.fillStyle = "#6b7480"; g.fillText(String(+hi.toPrecision(4)), 4, plotTop + 10); g.fillText(String(+lo.toPrecision(4)), 4, plotBottom);
  names.forEach((name, n) => {
    g.strokeStyle = SERIES_COLORS[n % SERIES_COLORS.length]; g.lineWidth = 1.5; g.beginPath();
    let started = false, lastY = null;
    for (const [t, v] of series[name]) {
      if (t < t0 - WINDOW_S) continue;
      const px = Math.max(left, x(t)), py = y(v);
      if (!started) { g.moveTo(px, py); started = true; } else { g.lineTo(px, lastY); g.lineTo(px, py); }
      lastY = py;
    }
    if (started && !replaying()) g.lineTo(right, lastY);
    g.stroke(); g.lineWidth = 1;
  });
  if (upTo !== null) { g.strokeStyle = "#cf222e"; g.beginPath(); g.moveTo(x(upTo), 0); g.lineTo(x(upTo), h); g.stroke(); }
  g.fillStyle = "#6b7480";
  g.fillText(clock(t0), left, h - 4); g.fillText(clock(t1), right - 80, h - 4);
  const legend = $("legend");
  const key = LANES.join() + "|" + names.join();
  if (legend.dataset.key !== key) {
    legend.dataset.key = key;
    legend.innerHTML = "";
    const entries = LANES.map((k) => [k, KINDS[k]]).concat(names.map((n, i) => [n, SERIES_COLORS[i % SERIES_COLORS.length]]));
    for (const [label, color] of entries) {
      const span = document.createElement("span"), box = document.createElement("i");
      box.style.background = color; span.appendChild(box); span.appendChild(document.createTextNode(label));
      legend.appendChild(span);
    }
  }
}

function step(d) {
  const n = S.items.size;
  if (!n) return;
  S.cursor = Math.max(0, Math.min(n - 1, (S.cursor === null ? n - 1 : S.cursor) + d));
  renderEvents(); renderTimeline();
}

document.addEventListener("DOMContentLoaded", () => {
  $("step-back").onclick = () => step(-1);
  $("step-forward").onclick = () => step(1);
  $("cursor").oninput = (e) => { S.cursor = Number(e.target.value); renderEvents(); renderTimeline(); };
  setInterval(() => { // the live window moves on, and a hold's "s left" counts down
    if (!S.view || replaying()) return;
    draw(items(), null);
    if (S.view.events.some((e) => (e.holds || []).some((h) => h.until))) renderEvents();
  }, 1000);
  connect();
});
