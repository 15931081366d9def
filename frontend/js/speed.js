// Speed-limit page for a sweep: per speed and wear state the criteria of Zhou2023 Figs. 15/18
// (max Q/P with the 0.8 line and Nadal's limit, time over the limit vs 15 ms, unloading vs 0.6,
// axle lateral force vs 15 + P0/3, Sperling W lateral/vertical with the grade bands), the safe
// speed with its governing criterion, the decisions per section, and the line's plan and
// curvature with the decided sections marked.
import { api, apiOptional, axis, COLORS, el, emptyChart, fmt, itemsOf, layout, param, PLOT_CONFIG, ready, setState, showError, plot, plotlyReady, sweepProvenance, fmtMargin, label } from "./common.js";

const STATE_COLORS = { "new-new": "#1f3b57", "new-worn": "#d9822b", "worn-worn": "#1a7f37", "worn-new": "#6b4fa0" };
const stateColor = (s, i) => STATE_COLORS[s] || COLORS.series[i % COLORS.series.length];
export const CRITERIA_LABELS = {
  max_q_over_p: "max Q/P (filtered)", q_over_p_over_limit_s: "time Q/P over limit", max_unloading: "wheel unloading ΔP/P̄",
  axle_lateral_force: "axle lateral force H", nadal: "Nadal Q/P", sperling_lateral: "Sperling W lateral",
  sperling_vertical: "Sperling W vertical",
};
const SPERLING_BANDS = [[0, 2.5, "rgba(26,127,55,0.10)", "excellent < 2.5"], [2.5, 2.75, "rgba(242,177,52,0.12)", "good 2.5–2.75"],
  [2.75, 3.0, "rgba(217,130,43,0.16)", "qualified 2.75–3.0"], [3.0, 5.0, "rgba(180,35,24,0.10)", "not qualified > 3.0"]];

const state = { sweep: null, doc: null, states: [], selected: null, speed: null, line: null };

const UNITS = { axle_lateral_force: "N", q_over_p_over_limit_s: "s" };

/** The sweep's per-state document ({states: {name: {speeds: [...], decision}}}) from the API answer:
 * GET /sweeps/{id} gives criteria rows (state, speed_kmh, criterion, value, limit, passed, decisive)
 * and the decision per state; a CLI-shaped `result` is used as it is. */
export function sweepDoc(sweep) {
  if (!sweep) return null;
  if (sweep.result && sweep.result.states) return sweep.result;
  const rows = sweep.criteria || [];
  if (!rows.length) return null;
  const states = {};
  for (const s of sweep.states || []) states[s] = { speeds: {}, decision: null };
  for (const r of rows) {
    const st = (states[r.state] ||= { speeds: {}, decision: null });
    const sp = (st.speeds[r.speed_kmh] ||= { speed_kmh: r.speed_kmh, criteria: {}, passed: true });
    const margin = r.value === null || r.value === undefined || !r.limit ? null : (r.limit - r.value) / r.limit; // margin = (limit − value)/limit
    sp.criteria[r.criterion] = { unit: UNITS[r.criterion] || "-", margin, ...(r.detail || {}), value: r.value, limit: r.limit, passed: r.passed, decisive: r.decisive };
    if (r.decisive && r.passed === false) sp.passed = false;
  }
  for (const [name, st] of Object.entries(states)) {
    st.speeds = Object.values(st.speeds).sort((a, b) => a.speed_kmh - b.speed_kmh);
    st.decision = (sweep.decision && !Array.isArray(sweep.decision) ? sweep.decision[name] : null) || null;
  }
  for (const d of Array.isArray(sweep.decision) ? sweep.decision : []) if (states[d.state] && !states[d.state].decision) states[d.state].decision = d;
  for (const [name, st] of Object.entries(states)) if (!st.speeds.length) delete states[name];
  return { states };
}

const crit = (row, key) => row.criteria?.[key] || {};
const value = (row, key) => {
  const c = crit(row, key);
  if (c.value !== undefined) return c.value;
  return null;
};

function figureTraces(doc, selected) {
  const traces = [];
  const names = Object.keys(doc.states);
  names.forEach((s, i) => {
    const rows = doc.states[s].speeds;
    const v = rows.map((r) => r.speed_kmh);
    const dim = selected && selected !== s;
    const line = { color: stateColor(s, i), width: dim ? 1.2 : 2.6 };
    const common = { type: "scatter", mode: "lines+markers", legendgroup: s, opacity: dim ? 0.35 : 1, line, marker: { size: dim ? 5 : 8 } };
    const put = (ax, y, extra = {}) => traces.push({ ...common, x: v, y, xaxis: `x${ax}`, yaxis: `y${ax}`, name: s, showlegend: ax === "", meta: { state: s, panel: extra.panel }, ...extra });
    put("", rows.map((r) => value(r, "max_q_over_p") ?? r.max_q_over_p ?? null), { panel: "max_q_over_p" });
    put("2", rows.map((r) => { const x = value(r, "q_over_p_over_limit_s") ?? r.q_over_p_over_limit_s; return x === null || x === undefined ? null : x * 1000; }), { panel: "q_over_p_over_limit_s" });
    put("3", rows.map((r) => value(r, "max_unloading") ?? r.max_unloading ?? null), { panel: "max_unloading" });
    put("4", rows.map((r) => { const x = value(r, "axle_lateral_force"); return x === null || x === undefined ? r.max_axle_lateral_force_kN ?? null : x / 1000; }), { panel: "axle_lateral_force" });
    put("5", rows.map((r) => value(r, "sperling_lateral") ?? r.sperling_lateral ?? null), { panel: "sperling_lateral" });
    put("6", rows.map((r) => value(r, "sperling_vertical") ?? r.sperling_vertical ?? null), { panel: "sperling_vertical" });
    // Nadal's limit per speed (flange angle and friction recorded in the run)
    const nadal = rows.map((r) => crit(r, "nadal").limit ?? null);
    if (nadal.some((x) => x !== null)) {
      traces.push({ type: "scatter", mode: "lines", x: v, y: nadal, xaxis: "x", yaxis: "y", name: `Nadal limit (${s})`, legendgroup: s, showlegend: false,
        line: { color: stateColor(s, i), dash: "dot", width: 1.2 }, opacity: dim ? 0.35 : 0.9, meta: { state: s, panel: "nadal_limit" }, hovertemplate: "Nadal limit %{y:.3f}<extra></extra>" });
    }
    const hlim = rows.map((r) => { const c = crit(r, "axle_lateral_force"); return c.limit !== undefined && c.limit !== null ? c.limit / 1000 : r.axle_lateral_force_limit_kN ?? null; });
    if (hlim.some((x) => x !== null) && i === 0) {
      traces.push({ type: "scatter", mode: "lines", x: v, y: hlim, xaxis: "x4", yaxis: "y4", name: "H limit 15 + P0/3 [kN]", showlegend: false,
        line: { color: COLORS.limit, dash: "dash", width: 1.5 }, meta: { panel: "axle_lateral_force_limit" }, hovertemplate: "limit %{y:.1f} kN<extra></extra>" });
    }
  });
  return traces;
}

function speedsRange(doc) {
  const all = Object.values(doc.states).flatMap((s) => s.speeds.map((r) => r.speed_kmh));
  const lo = Math.min(...all), hi = Math.max(...all);
  return [lo - 1, hi + 1];
}

function drawCriteria() {
  const doc = state.doc;
  const xr = speedsRange(doc);
  const first = Object.values(doc.states)[0].speeds[0] || {};
  const qpLimit = crit(first, "max_q_over_p").limit ?? 0.8;
  const durLimit = (crit(first, "q_over_p_over_limit_s").limit ?? 0.015) * 1000;
  const unlLimit = crit(first, "max_unloading").limit ?? 0.6;
  const hline = (ax, y, label, color = COLORS.limit) => ({ type: "line", xref: `x${ax}`, yref: `y${ax}`, x0: xr[0], x1: xr[1], y0: y, y1: y, line: { color, dash: "dash", width: 1.5 }, name: label });
  const shapes = [hline("", qpLimit, "Q/P limit"), hline("2", durLimit, "15 ms"), hline("3", unlLimit, "0.6")];
  for (const ax of ["5", "6"]) {
    for (const [y0, y1, fill] of SPERLING_BANDS) shapes.push({ type: "rect", xref: `x${ax}`, yref: `y${ax}`, x0: xr[0], x1: xr[1], y0, y1, fillcolor: fill, line: { width: 0 }, layer: "below" });
  }
  if (state.speed !== null) {
    for (const ax of ["", "2", "3", "4", "5", "6"]) shapes.push({ type: "line", xref: `x${ax}`, yref: `y${ax} domain`, x0: state.speed, x1: state.speed, y0: 0, y1: 1, line: { color: "#7a8a99", width: 1, dash: "dot" } });
  }
  const ann = (ax, x, y, text) => ({ xref: `x${ax}`, yref: `y${ax}`, x, y, text, showarrow: false, font: { size: 10, color: COLORS.limit }, xanchor: "right", yanchor: "bottom" });
  const annotations = [ann("", xr[1], qpLimit, `Q/P ${qpLimit}`), ann("2", xr[1], durLimit, `${durLimit} ms`), ann("3", xr[1], unlLimit, `${unlLimit}`),
    // the three grade lines are 0.25 apart: their labels go left, middle and right so they never overlap
    ...["5", "6"].flatMap((ax) => [[2.5, "2.5 excellent", 0.02, "left"], [2.75, "2.75 good", 0.5, "center"], [3.0, "3.0 qualified", 0.98, "right"]]
      .map(([y, text, f, xanchor]) => ({ ...ann(ax, xr[0] + f * (xr[1] - xr[0]), y, text), xanchor, font: { size: 9, color: "#5d6b7a" } })))];
  const col = (k) => [[0, 0.28], [0.36, 0.64], [0.72, 1]][k];
  const row = (k) => [[0.58, 1], [0, 0.42]][k];
  const cell = (ax, r, c, ytitle, title) => ({
    [`xaxis${ax}`]: axis(r === 1 ? "speed [km/h]" : "", { domain: col(c), anchor: `y${ax}`, range: xr, dtick: 5 }),
    [`yaxis${ax}`]: axis(ytitle, { domain: row(r), anchor: `x${ax}`, rangemode: "tozero" }),
    title,
  });
  const L = layout({
    height: 560, margin: { t: 40, r: 15, b: 55, l: 60 }, legend: { orientation: "h", y: -0.12, title: { text: "wear state (wheel-rail):" } }, shapes, annotations,
    ...cell("", 0, 0, "max Q/P [-], filtered"), ...cell("2", 0, 1, "Q/P > limit [ms]"), ...cell("3", 0, 2, "ΔP/P̄ [-]"),
    ...cell("4", 1, 0, "axle lateral force H [kN]"), ...cell("5", 1, 1, "Sperling W lateral [-]"), ...cell("6", 1, 2, "Sperling W vertical [-]"),
  });
  delete L.title;
  L.annotations.push(...[["(a) derailment coefficient, Nadal dotted", 0.14, 1], ["(b) time above the Q/P limit", 0.5, 1], ["(c) wheel unloading rate", 0.86, 1],
    ["(d) axle lateral force, limit 15 + P0/3", 0.14, 0.42], ["(e) ride index lateral", 0.5, 0.42], ["(f) ride index vertical", 0.86, 0.42]]
    .map(([text, x, y]) => ({ text, x, y, xref: "paper", yref: "paper", showarrow: false, yanchor: "bottom", font: { size: 11 } })));
  const traces = figureTraces(doc, state.selected);
  const panels = [["", 0.14, 0.79], ["2", 0.5, 0.79], ["3", 0.86, 0.79], ["4", 0.14, 0.21], ["5", 0.5, 0.21], ["6", 0.86, 0.21]];
  for (const [ax, x, y] of panels) {
    const mine = traces.filter((t) => t.yaxis === `y${ax}` && !String(t.meta?.panel || "").endsWith("limit"));
    if (!mine.some((t) => t.y.some((v) => v !== null && v !== undefined))) {
      L.annotations.push({ text: "not recorded in this sweep", x, y, xref: "paper", yref: "paper", showarrow: false, font: { size: 12, color: "#5d6b7a" }, bgcolor: "rgba(255,255,255,0.8)" });
    }
  }
  plot("criteria-chart", traces, L, PLOT_CONFIG);
  const elc = document.getElementById("criteria-chart");
  if (!elc.dataset.clickBound) {
    elc.dataset.clickBound = "true";
    elc.on("plotly_click", (ev) => {
      const p = ev.points?.[0];
      if (!p) return;
      if (p.data.meta?.state) selectState(p.data.meta.state, false);
      selectSpeed(p.x);
    });
  }
}

function where(loc) {
  if (!loc) return "";
  const parts = [];
  if (loc.car !== undefined && loc.car !== null) parts.push(`car ${loc.car}`);
  if (loc.axle !== undefined && loc.axle !== null) parts.push(`axle ${loc.axle}`);
  if (loc.side) parts.push(`${loc.side} wheel`);
  if (loc.chainage !== undefined && loc.chainage !== null) parts.push(`chainage ${fmt(loc.chainage, 1)} m`);
  if (loc.time !== undefined && loc.time !== null) parts.push(`t = ${fmt(loc.time, 3)} s`);
  return parts.join(", ");
}

/** A criterion's value in the unit a person reads: s → ms, N → kN. */
function valueText(key, v) {
  if (v === null || v === undefined) return "–";
  const unit = UNITS[key];
  if (unit === "s") return `${fmt(v * 1000, 1)} ms`;
  if (unit === "N") return `${fmt(v / 1000, 1)} kN`;
  return fmt(v, 3);
}

function drawDecision() {
  const box = document.getElementById("decision");
  box.replaceChildren();
  for (const [s, block] of Object.entries(state.doc.states)) {
    const d = block.decision || {};
    const safe = d.safe_speed_kmh;
    if (d.resolved === false) {  // the model could not support a decision: no speed, the reason
      box.append(el("p", { class: "decision unresolved", "data-state": s },
        el("span", { class: "pill", style: `background:${stateColor(s, 0)};color:#fff` }, s), " ",
        el("b", { class: "bad" }, "not resolved"), `: ${d.unresolved_reason || "no reason recorded"}`));
    } else {
      drawStateDecision(box, s, d, safe);
    }
    drawContactWarning(box, s);
  }
}

/** One state's decision: its safe speed, governing criterion and where, the statement. */
function drawStateDecision(box, s, d, safe) {
  const row = el("p", { class: "decision", "data-state": s },
    el("span", { class: "pill", style: `background:${stateColor(s, 0)};color:#fff` }, s), " safe speed ",
    el("b", { class: safe === null || safe === undefined ? "bad" : "ok" }, safe === null || safe === undefined ? "none of the tested speeds" : `${fmt(safe, 0)} km/h`),
    d.governing_criterion ? ` · governing: ${CRITERIA_LABELS[d.governing_criterion] || d.governing_criterion}` : "",
    d.governing_speed_kmh !== undefined && d.governing_speed_kmh !== null ? ` at ${fmt(d.governing_speed_kmh, 0)} km/h` : "",
    d.value !== undefined && d.value !== null ? ` (${valueText(d.governing_criterion, d.value)} against ${valueText(d.governing_criterion, d.limit)}, margin ${fmtMargin(d.margin ?? 0)})` : "",
    d.location ? el("span", { class: "note" }, ` — ${where(d.location)}`) : null);
  box.append(row);
  if (d.statement) box.append(el("p", { class: "note decision-statement", "data-state": s }, `Decision: ${d.statement}.`));
}

/** The warning under a state whose contact tables jump from tread to flange. */
function drawContactWarning(box, s) {
  const jumps = contactJumps(s);
  if (jumps.length) {
    const j = jumps[0];
    box.append(el("p", { class: "flag contact-warning", "data-state": s, role: "note" },
      el("b", {}, "Contact model: "), `in ${s} the contact point jumps across the wheel from ${fmt(j.from_mm, 1)} to ${fmt(j.to_mm, 1)} mm`,
      j.angle_from_rad !== undefined ? ` (contact angle ${fmt(j.angle_from_rad, 2)} → ${fmt(j.angle_to_rad, 2)} rad)` : "",
      ` at y = ${fmt(j.y_mm, 1)} mm${jumps.length > 1 ? ` (${jumps.length} such jumps)` : ""}: a conformal wheel–rail pair that the single-point Hertz contact does not describe. This state's criteria depend on the contact table's step; its safe speed is not a finding.`));
  }
}

/** Tread-to-flange jumps of a state's contact tables (GET /sweeps/{id} `contact_jumps`, or a CLI result's). */
function contactJumps(s) {
  const all = state.sweep?.contact_jumps ?? state.doc?.contact_jumps ?? null;
  return (all && Array.isArray(all[s])) ? all[s] : [];
}

function drawSpeedTable() {
  const tbody = document.querySelector("#speed-table tbody");
  tbody.replaceChildren();
  const block = state.doc.states[state.selected];
  const row = block?.speeds.find((r) => r.speed_kmh === state.speed) || block?.speeds[0];
  if (!row) return;
  state.speed = row.speed_kmh;
  document.getElementById("speed-select").value = String(row.speed_kmh);
  document.getElementById("speed-title").textContent = `${state.selected} at ${fmt(row.speed_kmh, 0)} km/h: ${row.passed ? "every decisive criterion holds" : "a decisive criterion fails"}`;
  document.getElementById("speed-title").className = row.passed ? "ok" : "bad";
  for (const [key, c] of Object.entries(row.criteria || {})) {
    const unit = c.unit === "N" ? "kN" : c.unit === "s" ? "ms" : "";
    const scale = c.unit === "N" ? 1e-3 : c.unit === "s" ? 1e3 : 1;
    const v = c.value === null || c.value === undefined ? null : c.value * scale;
    const l = c.limit === null || c.limit === undefined ? null : c.limit * scale;
    tbody.append(el("tr", { class: c.passed === false && c.decisive ? "flag" : null, "data-criterion": key },
      el("td", {}, CRITERIA_LABELS[key] || label(key)), el("td", { class: "num" }, `${fmt(v, 3)} ${unit}`), el("td", { class: "num" }, `${fmt(l, 3)} ${unit}`),
      el("td", { class: "num" }, fmtMargin(c.margin)),
      el("td", {}, c.passed === null || c.passed === undefined ? "not assessed" : c.passed ? "holds" : "exceeded"),
      el("td", {}, c.decisive ? "decisive" : "reported"), el("td", { class: "note" }, where(c.location) || c.location?.note || "–")));
  }
  const runs = document.getElementById("speed-runs");
  runs.replaceChildren();
  const mine = (state.sweep.runs || []).filter((x) => x.state === state.selected && Math.abs(x.speed_kmh - row.speed_kmh) < 1e-6);
  if (mine.length) runs.append("Time series of this case: ");
  for (const r of mine) {
    // the assessed (filtered) maximum is the one the verdict judges; the engine's raw one beside it
    const hz = r.q_over_p_filter_hz;
    const qp = r.max_q_over_p_filtered ?? null;
    const named = qp === null ? "" : `: max Q/P ${fmt(qp, 2)} filtered${hz ? " at " + fmt(hz, 0) + " Hz" : ""}` +
      (r.max_q_over_p_raw !== null && r.max_q_over_p_raw !== undefined ? `, raw ${fmt(r.max_q_over_p_raw, 2)}` : "");
    runs.append(el("a", { href: `/static/run.html?id=${r.id}`, class: "run-link", "data-max-q-over-p-filtered": qp ?? "" },
      `run ${r.id} (seed ${r.seed ?? 0}${named}) →`), " ");
  }
}

// ------------------------------------------------------------------ seeds and sensitivity
const SCALE = { q_over_p_over_limit_s: [1000, "ms"], axle_lateral_force: [1e-3, "kN"] };
const scaled = (key, v) => (v === null || v === undefined ? null : v * (SCALE[key]?.[0] ?? 1));
const unitOf = (key) => SCALE[key]?.[1] ?? "-";

/** The rule's statistic in words, e.g. "95th percentile of 5 seeds" (the decision's `rule`). */
function ruleText(d, n) {
  if (d?.rule) return d.rule;
  return d?.statistic === "percentile" ? `${fmt(d.percentile, 0)}th percentile of ${n} seeds` : `maximum of ${n} seeds`;
}

function drawSeeds() {
  const rows = (state.sweep?.distributions || {})[state.selected] || [];
  const d = state.doc.states[state.selected]?.decision || {};
  const sel = document.getElementById("seed-criterion");
  const keys = [...new Set(rows.flatMap((r) => Object.keys(r.values || {})))];
  if (!rows.length || !keys.length) {
    sel.replaceChildren();
    emptyChart("seed-chart", "This sweep stored no per-seed values.");
    setState("seed-status", "empty", "no per-seed values");
    return;
  }
  const wanted = sel.value && keys.includes(sel.value) ? sel.value : (keys.includes(d.governing_criterion) ? d.governing_criterion : keys[0]);
  sel.replaceChildren(...keys.map((k) => el("option", { value: k }, CRITERIA_LABELS[k] || label(k))));
  sel.value = wanted;
  const key = wanted;
  const xs = [], ys = [], text = [];
  for (const r of rows) {
    const vals = r.values[key] || [];
    vals.forEach((v, i) => {
      if (v === null || v === undefined) return;
      xs.push(r.speed_kmh + (vals.length > 1 ? (i / (vals.length - 1) - 0.5) * 1.6 : 0));
      ys.push(scaled(key, v));
      const friction = r.friction?.[i];
      text.push(`seed ${r.seeds?.[i] ?? i}${friction ? `, ${friction}` : ""}`);
    });
  }
  const n = Math.max(...rows.map((r) => (r.values[key] || []).length));
  const speeds = rows.map((r) => r.speed_kmh);
  const traces = [
    { type: "scatter", mode: "markers", x: xs, y: ys, text, name: `seeds (${n})`, marker: { size: 7, color: "rgba(31,59,87,0.55)" },
      meta: { panel: "seeds", criterion: key, state: state.selected }, hovertemplate: "%{text}: %{y:.3f}<extra></extra>" },
    { type: "scatter", mode: "markers", x: speeds, y: rows.map((r) => scaled(key, r.decided?.[key])), name: ruleText(d, n),
      marker: { symbol: "diamond", size: 12, color: "#d9822b", line: { color: "#5a3200", width: 1 } }, meta: { panel: "statistic", criterion: key, state: state.selected } },
    { type: "scatter", mode: "lines", x: speeds, y: rows.map((r) => scaled(key, r.limits?.[key])), name: "limit",
      line: { color: COLORS.limit, dash: "dash", width: 1.5 }, meta: { panel: "limit", criterion: key, state: state.selected } },
  ];
  const L = layout({ height: 360, margin: { t: 30, r: 15, b: 50, l: 60 }, legend: { orientation: "h", y: -0.2 },
    xaxis: axis("speed [km/h]", { dtick: 5 }), yaxis: axis(`${CRITERIA_LABELS[key] || label(key)} [${unitOf(key)}]`, { rangemode: "tozero" }) });
  delete L.title;
  plot("seed-chart", traces, L, PLOT_CONFIG);
  setState("seed-status", "ok", `${state.selected}: ${n} seed(s) per speed; decision on the ${ruleText(d, n)}`);
}

function drawTornado() {
  const d = state.doc.states[state.selected]?.decision || {};
  const rows = d.sensitivity || [];
  const tbody = document.querySelector("#sensitivity-table tbody");
  tbody.replaceChildren();
  if (!rows.length) {
    emptyChart("tornado-chart", "No sensitivity study for this decision (railwear sweep --sensitivity computes one).");
    return;
  }
  const base = rows[0].margin ?? 0;
  const span = (r) => Math.abs((r.margin_low ?? base) - base) + Math.abs((r.margin_high ?? base) - base);
  const ordered = [...rows].sort((a, b) => span(a) - span(b)); // the widest bar on top
  const names = ordered.map((r) => label(r.parameter));
  const bar = (end, color) => ({ type: "bar", orientation: "h", y: names, base: ordered.map(() => base),
    x: ordered.map((r) => (r[`margin_${end}`] ?? base) - base), name: `${end} end`, marker: { color },
    customdata: ordered.map((r) => [r[end], r.unit, r[`margin_${end}`], r[`safe_speed_${end}_kmh`]]),
    hovertemplate: `%{y} ${end} %{customdata[0]} %{customdata[1]}: margin %{customdata[2]:.3f}, safe speed %{customdata[3]} km/h<extra></extra>`,
    meta: { panel: "tornado", end, parameters: ordered.map((r) => r.parameter) } });
  const traces = [bar("low", "#1f3b57"), bar("high", "#d9822b")];
  const gov = CRITERIA_LABELS[rows[0].criterion] || label(rows[0].criterion);
  const L = layout({ height: 60 + 34 * rows.length, margin: { t: 30, r: 20, b: 50, l: 170 }, barmode: "overlay",
    legend: { orientation: "h", y: -0.25 },
    xaxis: axis(`margin of ${gov} at ${fmt(rows[0].speed_kmh, 0)} km/h [-]`, {}), yaxis: axis("", { automargin: true }),
    shapes: [{ type: "line", xref: "x", yref: "paper", x0: base, x1: base, y0: 0, y1: 1, line: { color: "#5d6b7a", width: 1.5 }, name: "base margin" },
      { type: "line", xref: "x", yref: "paper", x0: 0, x1: 0, y0: 0, y1: 1, line: { color: COLORS.limit, dash: "dash", width: 1.5 }, name: "limit (margin 0)" }] });
  delete L.title;
  plot("tornado-chart", traces, L, PLOT_CONFIG);
  const sp = (v) => (v === null || v === undefined ? "none" : fmt(v, 0));
  const withUnit = (v, unit) => (unit && unit !== "-" ? `${v} ${unit}` : `${v}`);
  for (const r of rows) {
    tbody.append(el("tr", { "data-parameter": r.parameter },
      el("td", {}, label(r.parameter)), el("td", { class: "num" }, withUnit(r.low, r.unit)), el("td", { class: "num" }, withUnit(r.high, r.unit)),
      el("td", { class: "num" }, fmtMargin(r.margin_low)), el("td", { class: "num" }, fmtMargin(r.margin_high)),
      el("td", { class: "num" }, `${sp(r.safe_speed_low_kmh)} / ${sp(r.safe_speed_high_kmh)}`),
      el("td", { class: "note wrap" }, `${r.uncertainty}; ${r.source}`)));
  }
}

function selectState(s, redraw = true) {
  state.selected = s;
  for (const b of document.querySelectorAll("#state-switch button")) b.setAttribute("aria-pressed", String(b.dataset.state === s));
  if (redraw) { drawCriteria(); drawSeeds(); drawTornado(); }
  drawSpeedTable();
  document.body.dataset.state = s;
}

function selectSpeed(v) {
  state.speed = Number(v);
  drawCriteria();
  drawSpeedTable();
  document.body.dataset.speed = String(state.speed);
}

// ------------------------------------------------------------------ decisions per section and the line
/** The stored line of that name with its geometry (null when not stored); fetched once per page. */
function fetchLine(lineName) {
  if (!lineName) return Promise.resolve(null);
  if (state.linePromise?.name === lineName) return state.linePromise.promise;
  const promise = api(`/lines?q=${encodeURIComponent(lineName)}&limit=20`).then((page) => {
    const summary = itemsOf(page).find((l) => l.name === lineName);
    if (!summary) return null;
    return api(`/lines/${summary.id}?step_m=${Math.max(1, Math.ceil(summary.length_m / 1500))}`);
  });
  state.linePromise = { name: lineName, promise };
  return promise;
}

async function drawLine(lineName) {
  if (!lineName) { emptyChart("line-chart", "This sweep names no stored line."); return; }
  const line = await fetchLine(lineName);
  if (!line) { emptyChart("line-chart", `Line ${lineName} is not stored; upload it on the line page.`, ["Lines →", "/static/line.html"]); return; }
  state.line = line;
  document.getElementById("line-link").href = `/static/line.html?id=${line.id}`;
  document.getElementById("line-link").textContent = `${line.name} on the line page →`;
  const g = line.geometry;
  const decisions = state.decisions || [];
  const over = decisions.filter((d) => d.posted_exceeds_safe && d.state === state.selected);
  const decided = decisions.filter((d) => d.state === state.selected);
  // a decision the model could not support has no safe speed: flagged as such, not as "ok" or "none"
  const open = (d) => d.resolved === false;
  const unresolved = decided.filter(open);
  const flagged = (d) => d.posted_exceeds_safe || open(d);
  const safeText = (d) => (open(d) ? "not resolved" : d.safe_speed_kmh === null ? "none" : fmt(d.safe_speed_kmh, 0));
  const traces = [
    { type: "scatter", mode: "lines", name: "plan", x: g.x_m, y: g.y_m, line: { color: COLORS.accent, width: 2 }, xaxis: "x", yaxis: "y", hovertemplate: "x %{x:.1f} m, y %{y:.1f} m<extra></extra>" },
    { type: "scatter", mode: "lines", name: "curvature [1/km]", x: g.chainage_m, y: g.curvature_1_per_m.map((k) => k * 1000), line: { color: "#d9822b" }, xaxis: "x2", yaxis: "y2" },
  ];
  const inSection = (d) => g.chainage_m.map((c, i) => (c >= d.start_chainage_m && c <= d.end_chainage_m ? i : -1)).filter((i) => i >= 0);
  for (const d of decided) {
    const idx = inSection(d);
    traces.push({ type: "scatter", mode: "lines", name: `section ${d.section_position}: safe ${open(d) || d.safe_speed_kmh === null ? safeText(d) : fmt(d.safe_speed_kmh, 0) + " km/h"}, posted ${fmt(d.posted_speed_kmh, 0)} km/h`,
      x: idx.map((i) => g.x_m[i]), y: idx.map((i) => g.y_m[i]), xaxis: "x", yaxis: "y", showlegend: false,
      line: { color: flagged(d) ? COLORS.limit : COLORS.ok, width: 6 }, opacity: 0.6, meta: { section: d.section_position } });
  }
  const shapes = decided.map((d) => ({ type: "rect", xref: "x2", yref: "y2 domain", x0: d.start_chainage_m, x1: d.end_chainage_m, y0: 0, y1: 1,
    fillcolor: flagged(d) ? "rgba(180,35,24,0.15)" : "rgba(26,127,55,0.10)", line: { width: 0 }, layer: "below" }));
  const loc = state.doc.states[state.selected]?.decision?.location;
  if (loc && loc.chainage !== undefined && loc.chainage !== null) {
    shapes.push({ type: "line", xref: "x2", yref: "y2 domain", x0: loc.chainage, x1: loc.chainage, y0: 0, y1: 1, line: { color: COLORS.limit, width: 1.5, dash: "dot" } });
  }
  plot("line-chart", traces, layout({
    showlegend: false, shapes, margin: { t: 20, r: 15, b: 50, l: 60 },
    xaxis: axis("x [m]", { domain: [0, 0.42] }), yaxis: axis("y [m]", { scaleanchor: "x", scaleratio: 1 }),
    xaxis2: axis("chainage [m]", { domain: [0.52, 1], anchor: "y2" }), yaxis2: axis("curvature [1/km] (right +)", { anchor: "x2" }),
  }), PLOT_CONFIG);
  const tbody = document.querySelector("#sections-table tbody");
  tbody.replaceChildren();
  for (const d of decided) {
    tbody.append(el("tr", { class: flagged(d) ? "flag" : null, "data-section": String(d.section_position) },
      el("td", {}, String(d.section_position)), el("td", {}, d.section_type), el("td", { class: "num" }, `${fmt(d.start_chainage_m, 0)}–${fmt(d.end_chainage_m, 0)}`),
      el("td", { class: "num" }, fmt(d.posted_speed_kmh, 0)), el("td", { class: "num" }, safeText(d)),
      el("td", { title: open(d) ? d.unresolved_reason || "" : null }, open(d) ? `not resolved: ${d.unresolved_reason || "no reason recorded"}` : d.posted_exceeds_safe ? "posted > safe: lower the limit" : "ok"), el("td", {}, CRITERIA_LABELS[d.governing_criterion] || label(d.governing_criterion))));
  }
  if (!decided.length) setState("sections-status", "empty", "No decision per section for this state yet (the sweep is still deciding, or failed).");
  else if (unresolved.length) setState("sections-status", "error", `${unresolved.length} section(s) without a decision in ${state.selected} (the model could not support one)${over.length ? `, ${over.length} posted above the safe speed` : ""}`);
  else setState("sections-status", over.length ? "error" : "ok", over.length ? `${over.length} section(s) posted above the safe speed in ${state.selected}` : `every section's posted speed is within the safe speed in ${state.selected}`);
}

// ------------------------------------------------------------------ load
async function loadSweep(id, prefetched) {
  setState("speed-status", "loading", `loading sweep ${id}…`);
  const sweep = prefetched || await api(`/sweeps/${id}`);
  state.sweep = sweep;
  state.doc = sweepDoc(sweep);
  if (state.doc) fetchLine(sweep.line_name ?? sweep.line); // starts while plotly.js loads
  const runsPromise = state.doc ? apiOptional(`/runs?sweep_id=${id}&limit=500`) : null;
  await plotlyReady;
  if (!state.doc) {
    setState("speed-status", "empty", `Sweep ${id} has no results yet (${sweep.status || "running"}); its job is on the jobs page.`, ["Jobs →", "/static/jobs.html"]);
    emptyChart("criteria-chart", "No criteria yet: the sweep is still running.");
    return;
  }
  state.decisions = Array.isArray(sweep.decisions) ? sweep.decisions : [];
  state.states = Object.keys(state.doc.states);
  const sw = document.getElementById("state-switch");
  sw.replaceChildren(...state.states.map((s, i) => el("button", { type: "button", "data-state": s, "aria-pressed": "false", style: `border-left: 6px solid ${stateColor(s, i)}` }, s)));
  for (const b of sw.querySelectorAll("button")) b.addEventListener("click", () => { selectState(b.dataset.state); drawLine(sweep.line_name ?? sweep.line).catch((e) => showError("sections-status", e)); });
  const speeds = [...new Set(Object.values(state.doc.states).flatMap((s) => s.speeds.map((r) => r.speed_kmh)))].sort((a, b) => a - b);
  const sel = document.getElementById("speed-select");
  sel.replaceChildren(...speeds.map((v) => el("option", { value: String(v) }, `${fmt(v, 0)} km/h`)));
  state.speed = speeds[speeds.length - 1];
  const title = `sweep ${sweep.id ?? id}${sweep.line_name ? " · " + sweep.line_name : ""}${sweep.profile ? " · criteria " + sweep.profile : ""}`;
  document.getElementById("sweep-title").textContent = title;
  const prov = document.getElementById("sweep-provenance");
  if (prov) prov.textContent = sweep.provenance ? `From ${sweepProvenance(sweep.provenance)}.` : "";
  const wanted = param("state");
  selectState(state.states.includes(wanted) ? wanted : state.states[0], false);
  drawCriteria();
  drawDecision();
  drawSeeds();
  drawTornado();
  const seeds = sweep.seeds ? `, ${sweep.seeds.length} irregularity seed(s)` : "";
  setState("speed-status", "ok", `${state.states.length} wear state(s) × ${speeds.length} speeds${seeds}; click a point or choose a speed for the criteria at that speed.`);
  const [runs] = await Promise.all([runsPromise, drawLine(sweep.line_name ?? sweep.line)]);
  sweep.runs = itemsOf(runs);
  drawSpeedTable();
}

async function main() {
  document.getElementById("speed-select").addEventListener("change", (e) => selectSpeed(e.target.value));
  document.getElementById("seed-criterion").addEventListener("change", () => drawSeeds());
  const wanted = param("sweep");
  const firstPromise = wanted ? api(`/sweeps/${wanted}`) : null;
  firstPromise?.catch(() => {}); // awaited below
  const listPage = await apiOptional("/sweeps?limit=100");
  const list = itemsOf(listPage ?? []);
  // the list names the sweep's line: look it up now, before the sweep's charts take the main thread
  const listed = list.find((s) => String(s.id) === wanted);
  if (listed?.line_name) fetchLine(listed.line_name);
  const first = firstPromise ? await firstPromise : null;
  const pick = document.getElementById("sweep-select");
  for (const s of list) {
    pick.append(el("option", { value: String(s.id) }, [`sweep ${s.id}`, s.line_name ?? "?", s.status ?? "", s.trigger === "demo" ? "demo" : null,
      (s.decided_at || s.created_at || "").slice(0, 16).replace("T", " ")].filter(Boolean).join(" · ")));
  }
  pick.addEventListener("change", () => { if (pick.value) location.search = `?sweep=${pick.value}`; });
  let id = param("sweep");
  if (!id && param("line")) {
    const line = param("line");
    const d = itemsOf(await apiOptional(`/decisions?line=${encodeURIComponent(line)}&limit=1`) ?? []);
    id = d[0]?.sweep_id ?? list.find((s) => s.line_name === line && s.status === "decided")?.id;
    if (!id) {
      setState("speed-status", "empty", `No speed-limit decision on ${line} yet: start a sweep of that line.`, ["Start a sweep →", "/static/jobs.html"]);
      emptyChart("criteria-chart", `No sweep of ${line} yet.`, ["Start a sweep →", "/static/jobs.html"]);
      emptyChart("line-chart", `No sweep of ${line} yet.`);
      return;
    }
  }
  if (!id && list.length) id = list.find((s) => s.status === "decided")?.id ?? list[0].id;
  if (!id) {
    setState("speed-status", "empty", "No speed sweep yet: start one from a stored line on the jobs page.", ["Start a sweep →", "/static/jobs.html"]);
    emptyChart("criteria-chart", "No sweep to show.", ["Start a sweep →", "/static/jobs.html"]);
    emptyChart("line-chart", "No sweep to show.");
    return;
  }
  pick.value = String(id);
  await loadSweep(id, String(id) === wanted ? first : null);
}

main().then(() => ready()).catch((error) => { showError("speed-status", error); ready("error"); });
