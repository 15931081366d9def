// Fleet overview (the landing page): every wheel's latest Sd/Sh/qR, alarms, LIM air gap and the
// forecast km/date to each limit; sort, filter, search by car/axle; the latest measures against
// mileage with the limit lines; decisions where the posted speed exceeds the safe speed.
import { api, axis, COLORS, el, emptyChart, fmt, fmtKm, label, layout, PLOT_CONFIG, plural, setState, showError, plot, plotlyReady, sweepProvenance } from "./common.js";

const MEASURES = [
  ["flange_thickness_mm", "Sd"],
  ["flange_height_mm", "Sh"],
  ["qr_mm", "qR"],
];
const COLUMNS = [
  // key, header, numeric, value(row)
  ["label", "Wheel", false, (w) => w.label],
  ["car", "Car", false, (w) => w.car],
  ["axle", "Axle", false, (w) => w.axle],
  ["side", "Side", false, (w) => w.side],
  ["mileage", "Mileage [km]", true, (w) => w.latest?.mileage_km],
  ["date", "Measured", false, (w) => w.latest?.measured_on],
  ["sd", "Sd [mm]", true, (w) => w.latest?.flange_thickness_mm],
  ["sh", "Sh [mm]", true, (w) => w.latest?.flange_height_mm],
  ["qr", "qR [mm]", true, (w) => w.latest?.qr_mm],
  ["gap", "Air gap [mm]", true, (w) => w.air_gap_mm],
  ["alarms", "Alarms", false, (w) => alarmRank(w)],
  ["forecast", "Next limit (km to go)", true, (w) => nextLimit(w)?.km],
];
const state = { data: null, rows: [], sort: { key: "alarms", dir: -1 }, limits: null };

const alarmRank = (w) => (w.alarm_level === "breach" ? 2 : w.alarm_level === "warning" ? 1 : 0);

/** The forecast's limits as [{measure, km, date}] whatever the forecasts domain calls them. */
export function forecastLimits(forecast) {
  if (!forecast) return [];
  const raw = forecast.limits || forecast.limit_reached || forecast.to_limit || forecast.limit_reached_km || {};
  const out = [];
  for (const [measure, v] of Object.entries(raw)) {
    if (v === null || v === undefined) { out.push({ measure, km: null, date: null }); continue; }
    if (typeof v === "number") { out.push({ measure, km: v, date: null }); continue; }
    out.push({ measure, km: v.km ?? v.limit_reached_km ?? v.mileage_km ?? v.at_km ?? null, bound: v.bound ?? null, limit: v.limit ?? null,
      date: v.date ?? v.estimated_date ?? v.limit_reached_date ?? null, remaining_km: v.remaining_km ?? null });
  }
  return out;
}
const SHORT = { flange_thickness_mm: "Sd", flange_height_mm: "Sh", qr_mm: "qR", lim_air_gap_mm: "air gap" };
function nextLimit(w) {
  const ls = forecastLimits(w.forecast).filter((l) => l.km !== null);
  if (!ls.length) return null;
  return ls.reduce((a, b) => (b.km < a.km ? b : a));
}

function matches(w, query, filter) {
  if (filter === "alarms" && !w.alarm_level) return false;
  if (filter === "breach" && w.alarm_level !== "breach") return false;
  if (filter === "forecast" && !w.forecast) return false;
  if (filter === "unmeasured" && w.latest) return false;
  if (!query) return true;
  // "7216", "7216/1", "car 7216 axle 1", "7216 1 L"
  const tokens = query.toLowerCase().replace(/car|axle/g, " ").split(/[\s/,]+/).filter(Boolean);
  const hay = [w.car, w.axle, w.side, w.fleet].map((s) => String(s).toLowerCase());
  if (tokens.length === 1) return w.label.toLowerCase().includes(tokens[0]) || hay.includes(tokens[0]);
  return tokens.every((t, i) => (i < 3 ? hay[i] === t || hay[i].startsWith(t) : hay.includes(t)));
}

function sortRows(rows) {
  const col = COLUMNS.find((c) => c[0] === state.sort.key);
  const get = col[3];
  return rows.slice().sort((a, b) => {
    const va = get(a), vb = get(b);
    if (va === vb) return a.label.localeCompare(b.label);
    if (va === null || va === undefined) return 1;
    if (vb === null || vb === undefined) return -1;
    const c = typeof va === "number" && typeof vb === "number" ? va - vb : String(va).localeCompare(String(vb), "en", { numeric: true });
    return c * state.sort.dir;
  });
}

function alarmCell(w) {
  const td = el("td");
  if (!w.latest) { td.append(el("span", { class: "pill" }, "no measurement")); return td; }
  if (!w.alarms.length) { td.append(el("span", { class: "pill ok" }, "ok")); return td; }
  for (const a of w.alarms) {
    td.append(el("span", { class: `pill ${a.level === "breach" ? "bad" : "warn"}`, title: `${a.measure} ${fmt(a.value_mm)} mm, ${a.bound} ${fmt(a.limit_mm)} mm` },
      `${a.level} ${SHORT[a.measure] || a.measure}`), " ");
  }
  return td;
}

function forecastCell(w) {
  const td = el("td", { class: "wrap" });
  if (!w.forecast) { td.append(el("span", { class: "note" }, "no forecast")); return td; }
  const items = forecastLimits(w.forecast);
  const link = w.forecast.forecast_id ?? w.forecast.id;
  // the bound the km refers to (min/max of the fleet's limit set, the one its alarms use); km to go, and the mileage it is reached at
  const now = w.latest?.mileage_km;
  const parts = items.map((l) => `${SHORT[l.measure] || l.measure}${l.bound ? " " + l.bound : ""}${l.limit !== null ? " " + fmt(l.limit) + " mm" : ""}: `
    + (l.km === null ? "beyond horizon" : l.km === 0 ? "reached at the start" : "in " + fmtKm(l.km) + " km"
      + (now !== null && now !== undefined ? ` (at ${fmtKm(now + l.km)} km${l.date ? ", " + l.date : ""})` : l.date ? " (" + l.date + ")" : "")));
  const a = el("a", { href: link !== undefined ? `/static/wear.html?forecast=${link}` : "/static/wear.html", class: "forecast-link" }, parts.join(" · ") || "forecast");
  td.append(a);
  const p = w.forecast.provenance;
  if (p) td.append(el("div", { class: "note provenance" }, `forecast ${p.forecast_id}${p.synthetic ? " · synthetic load cases" : ""}${p.demo ? " · demo" : ""}`));
  return td;
}

function gapCell(w) {
  // coloured by the wheel's alarm on lim_air_gap_mm: the band of its fleet's limit set
  const alarm = w.alarms.find((a) => a.measure === "lim_air_gap_mm");
  const td = el("td", { class: `num ${alarm ? "level-" + alarm.level : ""}` }, fmt(w.air_gap_mm));
  const band = state.data.limit_sets?.[w.limit_set]?.limits?.lim_air_gap_mm;
  if (band) td.title = `limit set ${w.limit_set}: ${fmt(band.min_mm)}–${fmt(band.max_mm)} mm`;
  if (w.air_gap_mm === null && w.latest) td.title = "no diameter in the measurement (header DiameterTaperline)";
  return td;
}

function renderTable() {
  const tbody = document.querySelector("#fleet-table tbody");
  tbody.replaceChildren();
  for (const w of sortRows(state.rows)) {
    const tr = el("tr", { "data-wheel-id": w.id, "data-label": w.label, class: w.alarm_level === "breach" ? "flag" : null });
    tr.append(el("td", {}, el("a", { href: `/static/wheel.html?id=${w.id}`, class: "wheel-link" }, w.label)));
    tr.append(el("td", {}, w.car), el("td", {}, w.axle), el("td", {}, w.side));
    tr.append(el("td", { class: "num" }, fmtKm(w.latest?.mileage_km)), el("td", {}, w.latest?.measured_on ?? "–"));
    for (const [key] of MEASURES) {
      const v = w.latest?.[key];
      const alarm = w.alarms.find((a) => a.measure === key);
      tr.append(el("td", { class: `num ${alarm ? "level-" + alarm.level : ""}` }, fmt(v)));
    }
    tr.append(gapCell(w), alarmCell(w), forecastCell(w));
    tbody.append(tr);
  }
  for (const th of document.querySelectorAll("#fleet-table th[data-sort]")) {
    th.setAttribute("aria-sort", th.dataset.sort === state.sort.key ? (state.sort.dir > 0 ? "ascending" : "descending") : "none");
  }
  const total = state.data.items.length;
  if (!total) setState("fleet-status", "empty", "No wheels yet: upload MiniProf wheel files to build the fleet.", ["Upload profiles →", "/static/upload.html"]);
  else if (!state.rows.length) setState("fleet-status", "empty", `No wheel of ${total} matches the search or filter; clear them to see every wheel.`);
  else setState("fleet-status", "ok", `${state.rows.length} of ${plural(total, "wheel")} shown`);
}

function renderChart() {
  const rows = state.rows.filter((w) => w.latest);
  if (!rows.length) {
    emptyChart("fleet-chart", state.data.items.length ? "No measured wheel matches the filter." : "No measurements yet: upload wheel profiles.",
      state.data.items.length ? null : ["Upload profiles →", "/static/upload.html"]);
    return;
  }
  const el0 = document.getElementById("fleet-chart");
  if (el0.querySelector(".chart-empty")) el0.replaceChildren();
  const traces = [];
  const xs = rows.map((w) => w.latest.mileage_km ?? 0);
  const xr = [Math.min(0, ...xs), Math.max(...xs, 1) * 1.05];
  MEASURES.forEach(([key, short], k) => {
    const ax = k === 0 ? "" : String(k + 1);
    traces.push({
      type: "scatter", mode: "markers", name: `${short} latest [mm]`, x: xs, y: rows.map((w) => w.latest[key]),
      text: rows.map((w) => w.label), customdata: rows.map((w) => w.id), hovertemplate: `%{text}<br>%{x} km<br>${short} %{y:.2f} mm<extra></extra>`,
      marker: { size: 9, color: rows.map((w) => (w.alarms.some((a) => a.measure === key && a.level === "breach") ? COLORS.limit : w.alarms.some((a) => a.measure === key) ? COLORS.warning : COLORS.accent)) },
      xaxis: `x${ax}`, yaxis: `y${ax}`, meta: { measure: key },
    });
    const lim = state.limits?.[key];
    for (const [bound, value] of [["min", lim?.min_mm], ["max", lim?.max_mm]]) {
      if (value === null || value === undefined) continue;
      traces.push({ type: "scatter", mode: "lines", name: `${short} ${bound} ${value} mm`, x: xr, y: [value, value], hoverinfo: "name",
        line: { color: COLORS.limit, dash: "dash", width: 1.5 }, xaxis: `x${ax}`, yaxis: `y${ax}`, showlegend: false, meta: { measure: key, limit: bound } });
    }
  });
  const dom = (k) => [k / 3 + 0.04, (k + 1) / 3 - 0.04];
  plot("fleet-chart", traces, layout({
    showlegend: false, margin: { t: 30, r: 15, b: 50, l: 55 },
    xaxis: axis("mileage [km]", { domain: dom(0) }), yaxis: axis("Sd [mm]"),
    xaxis2: axis("mileage [km]", { domain: dom(1), anchor: "y2" }), yaxis2: axis("Sh [mm]", { anchor: "x2" }),
    xaxis3: axis("mileage [km]", { domain: dom(2), anchor: "y3" }), yaxis3: axis("qR [mm]", { anchor: "x3" }),
  }), PLOT_CONFIG);
  if (!el0.dataset.clickBound) {
    el0.dataset.clickBound = "true";
    el0.on("plotly_click", (ev) => { const id = ev.points?.[0]?.customdata; if (id) location.href = `/static/wheel.html?id=${id}`; });
  }
}

function renderKpis() {
  const items = state.data.items;
  const k = (value, label, cls) => el("div", { class: `kpi ${cls || ""}` }, el("b", {}, String(value)), el("span", {}, label));
  const breaches = items.filter((w) => w.alarm_level === "breach").length;
  const warnings = items.filter((w) => w.alarm_level === "warning").length;
  const forecasts = items.filter((w) => w.forecast).length;
  const over = state.data.decisions ? new Set((state.data.decisions.items || []).map((x) => `${x.line}|${x.section}`)).size : null;
  document.getElementById("fleet-kpis").replaceChildren(
    k(items.length, "wheels"), k(breaches, "wheels with a breach"), k(warnings, "wheels in a warning band"),
    k(forecasts, "wheels with a forecast"), k(over === null ? "–" : over, "sections posted above safe speed"));
  const kpi = document.querySelector("#fleet-kpis .kpi:last-child");
  if (kpi) kpi.title = `${state.data.decisions?.basis?.rule ?? "no decision yet"}: see the decisions below for the sweeps they come from`;
}

function apply() {
  const query = document.getElementById("fleet-search").value.trim();
  const filter = document.getElementById("fleet-filter").value;
  state.rows = state.data.items.filter((w) => matches(w, query, filter));
  renderTable();
  document.body.dataset.rows = String(state.rows.length);
  return plotlyReady.then(renderChart); // the table is up before plotly.js has loaded
}

/** The decisions' basis: the latest per section and state (every sweep or without the demo's), or one sweep. */
function renderDecisionChoice() {
  const select = document.getElementById("decisions-from");
  const d = state.data.decisions;
  const want = select.value;
  select.replaceChildren(el("option", { value: "" }, "latest per section and wear state (every sweep)"),
    el("option", { value: "nodemo" }, "latest per section and wear state, without the demo's sweep"),
    ...(d?.sweeps || []).map((p) => el("option", { value: `sweep:${p.sweep_id}` }, sweepProvenance(p))));
  select.value = [...select.options].some((o) => o.value === want) ? want : "";
  const used = document.getElementById("decisions-used");
  used.replaceChildren(...(d?.sweeps_used || []).map((p) => el("li", { "data-sweep": p.sweep_id }, sweepProvenance(p))));
  document.getElementById("decisions-used-note").hidden = !(d?.sweeps_used || []).length;
}

function renderDecisions() {
  const box = document.getElementById("decisions-body");
  const d = state.data.decisions;
  box.replaceChildren();
  renderDecisionChoice();
  if (!d) {
    setState("decisions-status", "empty", "No speed-limit decisions yet: run a speed sweep on a line.", ["Start a sweep →", "/static/jobs.html"]);
    return;
  }
  const items = d.items || [];
  if (!items.length) {
    setState("decisions-status", "ok", `Every decided section's posted speed is at or below its safe speed (${plural(d.total_sections ?? 0, "section")} and wear state(s), ${d.basis?.rule ?? "latest"}).`);
    return;
  }
  // one row per line, wear state and verdict: the sections it covers
  const groups = new Map();
  for (const x of items) {
    const key = [x.line, x.state, x.posted_speed_kmh, x.safe_speed_kmh, x.governing_criterion, x.sweep_id, x.resolved, x.unresolved_reason].join("|");
    if (!groups.has(key)) groups.set(key, { ...x, sections: [], from: x.start_chainage_m, to: x.end_chainage_m });
    const g = groups.get(key);
    g.sections.push(x.section);
    g.from = Math.min(g.from, x.start_chainage_m);
    g.to = Math.max(g.to, x.end_chainage_m);
  }
  const sections = new Set(items.map((x) => `${x.line}|${x.section}`)).size;
  const open = items.filter((x) => x.resolved === false).length;
  setState("decisions-status", "error", `${plural(sections, "section")} (${plural(items.length, "decision")} over the wear states; ${d.basis?.rule ?? "latest"}) where the posted speed exceeds the safe speed${open ? `, or where the model could not support a decision (${open})` : ""}:`);
  const table = el("table", { class: "data", id: "decisions-table" },
    el("thead", {}, el("tr", {}, ...["Line", "Sections", "Chainage [m]", "Wear state", "Posted [km/h]", "Safe [km/h]", "Governing criterion", "From", ""].map((h) => el("th", {}, h)))));
  const tb = el("tbody");
  for (const x of groups.values()) {
    tb.append(el("tr", { class: "flag", "data-line": x.line, "data-state": x.state }, el("td", {}, x.line ?? "–"), el("td", {}, x.sections.join(", ")),
      el("td", { class: "num" }, `${fmt(x.from, 0)}–${fmt(x.to, 0)}`),
      el("td", {}, x.state ?? "–"), el("td", { class: "num" }, fmt(x.posted_speed_kmh, 0)), x.resolved === false ? el("td", { class: "wrap unresolved", title: x.unresolved_reason || "" }, `not resolved: ${x.unresolved_reason || "no reason recorded"}`) : el("td", { class: "num" }, x.safe_speed_kmh === null ? "none of the tested" : fmt(x.safe_speed_kmh, 0)),
      el("td", {}, label(x.governing_criterion)),
      el("td", { class: "wrap provenance", "data-sweep": x.sweep_id }, sweepProvenance(x.sweep) || `sweep ${x.sweep_id}`),
      el("td", {}, el("a", { href: x.sweep_id ? `/static/speed.html?sweep=${x.sweep_id}&state=${encodeURIComponent(x.state)}` : "/static/speed.html" }, "speed limits →"))));
  }
  table.append(tb);
  box.append(table);
}

function renderResults() {
  const r = state.data.results || {};
  const list = document.getElementById("results-list");
  list.replaceChildren();
  const add = (label, href, note) => list.append(el("li", {}, el("a", { href }, label), note ? el("span", { class: "note" }, " " + note) : null));
  for (const f of (r.forecasts || []).slice(0, 3)) add(`Wear forecast ${f.id}`, `/static/wear.html?forecast=${f.id}`, `${f.status}${f.wheel_id ? ", wheel " + f.wheel_id : ""}${f.trigger === "demo" ? " · demo" : ""} · ${(f.created_at || "").slice(0, 16).replace("T", " ")}`);
  for (const s of (r.sweeps || []).slice(0, 3)) add(`Speed sweep ${s.id}`, `/static/speed.html?sweep=${s.id}`, `${s.line ?? ""} · ${s.status} · states ${(s.states || []).join(", ")}${s.trigger === "demo" ? " · demo" : ""} · ${(s.created_at || "").slice(0, 16).replace("T", " ")}`);
  for (const x of (r.runs || []).slice(0, 3)) add(`Run ${x.id}`, `/static/run.html?id=${x.id}`, `${x.state} · ${fmt(x.speed_kmh, 0)} km/h`);
  if (!list.children.length) setState("results-status", "empty", "No sweep or forecast yet: start one (the demo submits both at first start).", ["Jobs →", "/static/jobs.html"]);
  else setState("results-status", "ok", "Latest results:");
}

async function load() {
  const fleet = document.getElementById("fleet-select").value;
  setState("fleet-status", "loading", "loading the fleet…");
  const q = new URLSearchParams();
  if (fleet) q.set("fleet", fleet);
  const from = document.getElementById("decisions-from").value;
  if (from === "nodemo") q.set("decisions_demo", "false");
  else if (from.startsWith("sweep:")) q.set("decisions_sweep", from.slice(6));
  const data = await api(`/dashboard/fleet${q.toString() ? "?" + q : ""}`);
  state.data = data;
  // the limit lines of the chart: the set of the wheels shown (their fleets' set, as their alarms)
  state.limits = data.limit_sets?.[data.air_gap?.limit_set]?.limits || null;
  const select = document.getElementById("fleet-select");
  if (select.options.length === 1) for (const f of data.fleets) select.append(el("option", { value: f }, f));
  renderKpis();
  document.getElementById("fleet-notes").replaceChildren(...(data.notes || []).map((n) => el("p", { class: "note demo-note" }, n)));
  const chart = apply();
  renderDecisions();
  renderResults();
  await chart;
}

async function main() {
  const search = document.getElementById("fleet-search");
  const q = new URLSearchParams(location.search).get("q");
  if (q) search.value = q;
  const reapply = () => apply().catch((e) => showError("fleet-status", e));
  search.addEventListener("input", reapply);
  document.getElementById("fleet-filter").addEventListener("change", reapply);
  document.getElementById("fleet-select").addEventListener("change", () => load().catch((e) => showError("fleet-status", e)));
  const from = document.getElementById("decisions-from");
  from.addEventListener("change", () => load().catch((e) => showError("decisions-status", e)));
  const head = document.querySelector("#fleet-table thead tr");
  for (const [key, label, numeric] of COLUMNS) {
    const th = el("th", { "data-sort": key, class: numeric ? "num" : null, scope: "col", tabindex: "0" }, label);
    const toggle = () => {
      state.sort = { key, dir: state.sort.key === key ? -state.sort.dir : numeric || key === "alarms" ? -1 : 1 };
      renderTable();
    };
    th.addEventListener("click", toggle);
    th.addEventListener("keydown", (e) => { if (e.key === "Enter") toggle(); });
    head.append(th);
  }
  await load();
  document.body.dataset.fleetReady = "true";
}

main().catch((error) => {
  showError("fleet-status", error);
  document.body.dataset.fleetReady = "error";
});
