// triax's browser view: the jobs table, a job's live charts, a campaign. Everything shown
// comes from the daemon's JSON and Server-Sent Events (server/http/http_server.h) and is put
// into the page with textContent only, never as markup: a stored string stays text.
"use strict";

const $ = (id) => document.getElementById(id);
const num = (x) => (x === undefined || x === null || x === "" ? NaN : Number(x));
const fixed = (x, d) => (Number.isFinite(num(x)) ? num(x).toFixed(d) : "");
const kpa = (x, d = 1) => (Number.isFinite(num(x)) ? (num(x) / 1000).toFixed(d) : "");
const stateName = (s) => String(s || "").replace(/^(JOB_STATE_|CAMPAIGN_STATE_)/, "");
const phaseName = (p) => String(p || "").replace(/^PHASE_/, "").toLowerCase();
const isFinal = (s) => ["COMPLETED", "FAILED", "CANCELLED"].includes(stateName(s));

function setText(id, text) {
  const el = $(id);
  if (el) el.textContent = text;
}

function eta(seconds) {
  const s = num(seconds);
  if (!Number.isFinite(s) || s < 0) return "";
  if (s < 90) return s.toFixed(0) + " s";
  if (s < 5400) return (s / 60).toFixed(0) + " min";
  return (s / 3600).toFixed(1) + " h";
}

function cell(tr, text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  tr.appendChild(td);
  return td;
}

function linkCell(tr, href, text) {
  const td = document.createElement("td");
  td.className = "text";
  if (text) {
    const a = document.createElement("a");
    a.href = href;
    a.textContent = text;
    td.appendChild(a);
  }
  tr.appendChild(td);
}

function status(text) {
  setText("status", text);
}

// ---------------------------------------------------------------- the jobs table

function jobRow(j, withCampaign) {
  const tr = document.createElement("tr");
  tr.dataset.id = j.id;
  const spec = j.spec || {};
  const r = j.result || {};
  const done = stateName(j.state) === "COMPLETED";
  linkCell(tr, "/jobs/" + encodeURIComponent(j.id), j.id);
  cell(tr, spec.name || "", "text name");
  if (withCampaign)
    linkCell(tr, "/campaigns/" + encodeURIComponent(spec.campaign_id || ""), spec.campaign_id || "");
  cell(tr, stateName(j.state), "state s-" + stateName(j.state));
  cell(tr, String(num(spec.num_clumps) || ""));
  cell(tr, kpa(spec.confining_pressure_pa, 1));
  cell(tr, (100 * num(j.progress || 0)).toFixed(1) + " %");
  cell(tr, isFinal(j.state) ? "" : eta(j.eta_s));
  cell(tr, done || r.e0 ? fixed(r.e0, 4) : "");
  cell(tr, done ? kpa(r.q_crit_pa, 2) : "");
  if (!withCampaign) cell(tr, done ? kpa(r.p_crit_pa, 2) : "");
  cell(tr, done ? fixed(r.e_crit, 4) : "");
  if (!withCampaign) cell(tr, done ? fixed(r.e_wor_crit, 4) : "");
  return tr;
}

// Rows keyed by job id, newest first; `put` adds or replaces one.
class JobTable {
  constructor(tbody, withCampaign) {
    this.tbody = tbody;
    this.withCampaign = withCampaign;
    this.rows = new Map();
    this.jobs = new Map();
  }
  put(j) {
    this.jobs.set(j.id, j);
    const tr = jobRow(j, this.withCampaign);
    const old = this.rows.get(j.id);
    if (old) this.tbody.replaceChild(tr, old);
    else this.tbody.insertBefore(tr, this.tbody.firstChild);
    this.rows.set(j.id, tr);
    const empty = $("empty");
    if (empty) empty.hidden = this.rows.size > 0;
  }
}

function jobsPage() {
  const table = new JobTable(document.querySelector("#jobs tbody"), true);
  const es = new EventSource("/api/events/jobs");
  es.addEventListener("jobs", (ev) => {
    table.tbody.textContent = "";
    table.rows.clear();
    for (const j of JSON.parse(ev.data)) table.put(j);
    $("empty").hidden = table.rows.size > 0;
    status("live");
  });
  es.addEventListener("job", (ev) => table.put(JSON.parse(ev.data)));
  es.onerror = () => status("reconnecting");
}

// ---------------------------------------------------------------- charts (uPlot)

function chartWidth() {
  return Math.max(360, Math.min(560, Math.floor((window.innerWidth - 80) / 2)));
}

function lineChart(el, xLabel, series, axes) {
  const opts = {
    width: chartWidth(),
    height: 260,
    scales: { x: { time: false } },
    series: [{ label: xLabel }].concat(series),
    axes: axes,
    legend: { live: false },
  };
  const data = [[]].concat(series.map(() => []));
  return { plot: new uPlot(opts, data, el), data: data };
}

const COLORS = ["#1565c0", "#c62828", "#2e7d32", "#6a1b9a"];

// ---------------------------------------------------------------- a job's page

function jobPage() {
  const id = decodeURIComponent(location.pathname.split("/")[2] || "");
  setText("job-id", id);
  document.title = "triax: job " + id;
  const q = lineChart($("chart-q"), "eps_ax", [
    { label: "q [kPa]", stroke: COLORS[0], width: 2, scale: "q" },
    { label: "eps_V", stroke: COLORS[1], width: 2, scale: "v" },
  ], [{ label: "axial strain eps_ax" }, { scale: "q", label: "q [kPa]" },
      { scale: "v", side: 1, label: "eps_V", grid: { show: false } }]);
  const e = lineChart($("chart-e"), "eps_ax", [
    { label: "e", stroke: COLORS[0], width: 2 },
    { label: "e_WOR", stroke: COLORS[1], width: 2 },
  ], [{ label: "axial strain eps_ax" }, { label: "void ratio" }]);
  const r = lineChart($("chart-r"), "eps_ax", [
    { label: "rattlers / N", stroke: COLORS[2], width: 2 },
  ], [{ label: "axial strain eps_ax" }, { label: "rattler fraction" }]);
  // The stress path is not monotonic in p: uPlot's x-y mode.
  const path = { xs: [], ys: [] };
  const p = new uPlot({
    mode: 2,
    width: chartWidth(),
    height: 260,
    scales: { x: { time: false, auto: true }, y: { auto: true } },
    legend: { show: false },
    series: [{}, { label: "stress path", stroke: COLORS[3], width: 2, paths: uPlot.paths.linear(),
                   points: { show: false } }],
    axes: [{ label: "mean stress p [kPa]" }, { label: "q [kPa]" }],
  }, [null, [path.xs, path.ys]], $("chart-p"));

  let n = 0, nShear = 0, dups = 0, gaps = 0, lastSeq = -1, clumps = 0, dirty = false;
  function redraw() {
    dirty = false;
    q.plot.setData(q.data);
    e.plot.setData(e.data);
    r.plot.setData(r.data);
    p.setData([null, [path.xs, path.ys]]);
    setText("points", String(n));
    setText("shear-points", String(nShear));
    // A feed's health, for the browser test, not for the reader: on the element, not shown.
    $("points").dataset.dups = String(dups);
    $("points").dataset.gaps = String(gaps);
  }
  function later() {
    if (!dirty) {
      dirty = true;
      setTimeout(redraw, 250);
    }
  }

  function showJob(j) {
    const spec = j.spec || {};
    clumps = num(spec.num_clumps) || clumps;
    setText("job-name", spec.name || "");
    setText("job-state", stateName(j.state));
    $("job-state").className = "state s-" + stateName(j.state);
    setText("job-n", String(clumps));
    setText("job-pc", kpa(spec.confining_pressure_pa, 1));
    setText("job-in", String((spec.shear || {}).inertial_number || ""));
    setText("job-stop", String((spec.shear || {}).stop_strain || ""));
    const camp = $("job-campaign");
    camp.textContent = "";
    if (spec.campaign_id) {
      camp.appendChild(document.createTextNode(", campaign "));
      const a = document.createElement("a");
      a.href = "/campaigns/" + encodeURIComponent(spec.campaign_id);
      a.textContent = spec.campaign_id;
      camp.appendChild(a);
    }
    $("job-bar").style.width = (100 * num(j.progress || 0)).toFixed(1) + "%";
    setText("job-eta", isFinal(j.state) ? "" : eta(j.eta_s));
    setText("job-error", j.error ? stateName(j.state) + ": " + j.error : "");
    const res = j.result;
    const body = document.querySelector("#result tbody");
    body.textContent = "";
    $("no-result").hidden = stateName(j.state) === "COMPLETED";
    if (res && stateName(j.state) === "COMPLETED") {
      const rows = [
        ["e_0", fixed(res.e0, 4)], ["q_peak [kPa]", kpa(res.q_peak_pa, 3)],
        ["eps_ax at peak", fixed(res.eps_ax_peak, 4)], ["q_crit [kPa]", kpa(res.q_crit_pa, 3)],
        ["p_crit [kPa]", kpa(res.p_crit_pa, 3)], ["M_crit", fixed(res.m_crit, 4)],
        ["e_crit", fixed(res.e_crit, 4)], ["e_WOR,crit", fixed(res.e_wor_crit, 4)],
        ["Z_crit", fixed(res.z_crit, 3)], ["Z_m,crit", fixed(res.z_m_crit, 3)],
        ["rattler fraction (crit)", fixed(res.rattler_fraction_crit, 4)],
        ["steps", String(num(res.steps))], ["dt [s]", num(res.dt_s).toExponential(3)],
        ["wall time [s]", fixed(res.wall_time_s, 1)],
      ];
      for (const [k, v] of rows) {
        const tr = document.createElement("tr");
        cell(tr, k);
        cell(tr, v);
        body.appendChild(tr);
      }
    }
  }

  function addSample(s) {
    const seq = num(s.seq);
    if (seq <= lastSeq) {
      dups++;
      return later();
    }
    if (seq !== lastSeq + 1) gaps++;
    lastSeq = seq;
    n++;
    path.xs.push(num(s.p_pa) / 1000);
    path.ys.push(num(s.q_pa) / 1000);
    setText("job-phase", phaseName(s.phase));
    setText("job-eps", fixed(s.eps_ax, 4));
    setText("job-q", kpa(s.q_pa, 2));
    if (phaseName(s.phase) === "shear") {
      nShear++;
      const x = num(s.eps_ax);
      q.data[0].push(x); q.data[1].push(num(s.q_pa) / 1000); q.data[2].push(num(s.eps_v));
      e.data[0].push(x); e.data[1].push(num(s.e)); e.data[2].push(num(s.e_wor));
      r.data[0].push(x); r.data[1].push(clumps > 0 ? num(s.rattlers) / clumps : NaN);
    }
    later();
  }

  // History first, then live: the cursor on the daemon side sends the stored samples, then
  // the new ones, each with its seq as the event id; a reconnect resumes after the last one.
  const es = new EventSource("/api/jobs/" + encodeURIComponent(id) + "/events");
  es.addEventListener("job", (ev) => { showJob(JSON.parse(ev.data)); status("live"); });
  es.addEventListener("sample", (ev) => addSample(JSON.parse(ev.data)));
  es.addEventListener("end", () => { es.close(); redraw(); status("ended"); });
  es.onerror = () => status(es.readyState === EventSource.CLOSED ? "closed" : "reconnecting");
}

// ---------------------------------------------------------------- a campaign's page

function campaignPage() {
  const id = decodeURIComponent(location.pathname.split("/")[2] || "");
  setText("c-id", id);
  document.title = "triax: campaign " + id;
  const table = new JobTable(document.querySelector("#jobs tbody"), false);
  // The CSL chart: the completed jobs' critical points, and the daemon's CSL fits (the
  // analysis `triax analyze csl` prints: e and e_WOR against log10 p_crit, below and from the
  // split pressure) as lines over the p_crit range each fitted. Rebuilt when the points or
  // the fits change (the fits' names are the legend's).
  let csl = null, fits = [], fitsFor = -1, pts = [];
  function drawCsl() {
    // One x array for every series (uPlot's rule): the points' p_crit and the fits' ends.
    const xs = [...new Set(pts.map((x) => x[0]).concat(
        fits.flatMap((f) => [Math.pow(10, num(f.x_min)), Math.pow(10, num(f.x_max))])))]
        .sort((a, b) => a - b);
    const data = [xs,
                  xs.map((x) => { const p = pts.find((q) => q[0] === x); return p ? p[1] : null; }),
                  xs.map((x) => { const p = pts.find((q) => q[0] === x); return p ? p[2] : null; })];
    const series = [{ label: "p_crit [kPa]" },
      { label: "e_crit", stroke: COLORS[0], paths: () => null, points: { show: true, size: 8, fill: COLORS[0] } },
      { label: "e_WOR,crit", stroke: COLORS[1], paths: () => null, points: { show: true, size: 8, fill: COLORS[1] } }];
    fits.forEach((f, i) => {
      const lo = Math.pow(10, num(f.x_min)), hi = Math.pow(10, num(f.x_max));
      data.push(xs.map((x) => (x === lo || x === hi ? num(f.slope) * Math.log10(x) + num(f.intercept) : null)));
      const wor = String(f.y_column || "").includes("wor");
      series.push({ label: "fit " + f.name + ": slope " + num(f.slope).toFixed(4),
                    stroke: wor ? COLORS[1] : COLORS[0], width: 2, dash: i % 2 ? [6, 4] : undefined,
                    spanGaps: true, points: { show: false } });
    });
    if (csl) csl.destroy();
    csl = new uPlot({
      width: Math.min(900, window.innerWidth - 60),
      height: 300,
      scales: { x: { time: false, distr: 3 } },
      series: series,
      axes: [{ label: "p_crit [kPa] (log)" }, { label: "void ratio at the critical state" }],
    }, data, $("chart-csl"));
    setText("csl-points", String(pts.length));
    setText("csl-fits", String(fits.length));
  }

  function redrawCsl() {
    pts = [];
    for (const j of table.jobs.values()) {
      const res = j.result;
      if (stateName(j.state) !== "COMPLETED" || !res || !(num(res.p_crit_pa) > 0)) continue;
      pts.push([num(res.p_crit_pa) / 1000, num(res.e_crit), num(res.e_wor_crit)]);
    }
    pts.sort((a, b) => a[0] - b[0]);
    drawCsl();
    // The fits, asked again whenever the number of completed points changes.
    if (pts.length === fitsFor) return;
    fitsFor = pts.length;
    const asked = fitsFor;
    fetch("/api/campaigns/" + encodeURIComponent(id) + "/csl").then((r) => r.json()).then((rep) => {
      if (asked !== fitsFor || rep.error) return;
      fits = (rep.fits || []).filter((f) => f.ok && Number.isFinite(num(f.slope)) &&
                                            Number.isFinite(num(f.x_min)) && Number.isFinite(num(f.x_max)));
      drawCsl();
    }).catch(() => {});
  }

  function showCampaign(c) {
    setText("c-name", c.name || "");
    setText("c-description", c.description || "");
    setText("c-state", stateName(c.state));
    for (const k of ["completed", "running", "queued", "failed", "cancelled", "total"])
      setText("c-" + k, String(num(c[k]) || 0));
    setText("c-eta", stateName(c.state) === "ACTIVE" ? eta(c.eta_s) : "");
    $("c-bar").style.width = (100 * num(c.progress || 0)).toFixed(1) + "%";
  }

  // The campaign as stored now, at load and again when the feed ends. A load-time answer
  // that arrives after the feed has already shown a newer state is stale and dropped (seen:
  // a campaign ending within the page's load showed ACTIVE for good); the answer asked for
  // after the feed's end is final and always shown.
  let fed = 0;  // campaign events shown from the feed
  const refresh = (final) => {
    const asked = fed;
    fetch("/api/campaigns/" + encodeURIComponent(id)).then((r) => r.json()).then((c) => {
      if (c.error) setText("c-description", c.error);
      else if (final || fed === asked) showCampaign(c);
    });
  };
  refresh(false);
  const es = new EventSource("/api/campaigns/" + encodeURIComponent(id) + "/events");
  es.addEventListener("jobs", (ev) => {
    for (const j of JSON.parse(ev.data)) table.put(j);
    redrawCsl();
    status("live");
  });
  es.addEventListener("campaign", (ev) => { ++fed; showCampaign(JSON.parse(ev.data)); });
  es.addEventListener("job", (ev) => { table.put(JSON.parse(ev.data)); redrawCsl(); });
  es.addEventListener("end", () => { es.close(); status("ended"); refresh(true); });
  es.onerror = () => status(es.readyState === EventSource.CLOSED ? "closed" : "reconnecting");
}

const page = document.body.dataset.page;
if (page === "jobs") jobsPage();
else if (page === "job") jobPage();
else if (page === "campaign") campaignPage();
