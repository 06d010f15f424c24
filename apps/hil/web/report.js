// SPDX-License-Identifier: MIT
// The page of report.html (apps/hil/report.hpp): builds the report from the JSON the file
// embeds (#hil-data) with uPlot, which the file inlines too. Nothing is fetched. What the page
// drew is in window.hilReport (the report tests read it): each plot's title, kind, series and
// data points, and every error.
(function () {
  "use strict";
  const state = (window.hilReport = { ready: false, plots: [], errors: [], late: 0 });
  window.addEventListener("error", (e) => state.errors.push(String(e.message)));

  const data = JSON.parse(document.getElementById("hil-data").textContent);
  const summary = data.summary || {};
  const root = document.getElementById("report");
  const trace = data.trace || { columns: [], values: [] };
  const time = trace.values.length > 0 ? trace.values[0] : [];
  const sync = uPlot.sync("hil-time");
  const dpr = window.devicePixelRatio || 1;
  const later = [];  // what draws charts: run after the first paint

  const { el, num, secs, table, palette, width } = window.hilPage;
  const section = (title, id) => window.hilPage.section(root, title, id);

  // ---- verdict -----------------------------------------------------------------------------
  const verdict = summary.verdict || {};
  const result = typeof verdict.result === "string" && verdict.result ? verdict.result : "UNKNOWN";
  const head = el("header", {});
  head.appendChild(el("h1", { text: data.title || "hil run" }));
  if (data.scenario && data.scenario.description)
    head.appendChild(el("p", { class: "description", text: data.scenario.description }));
  head.appendChild(
    el("div", { class: "verdict " + result.toLowerCase(), id: "verdict" },
      el("span", { class: "result", text: result }), " ", String(verdict.why || ""))
  );
  if (Array.isArray(verdict.causes) && verdict.causes.length > 0) {
    head.appendChild(el("ul", { class: "causes" },
      ...verdict.causes.map((c) => el("li", { text: typeof c === "string" ? c :
        c && typeof c === "object" ? [c.class, c.how].filter(Boolean).join(" / ") + (c.why ? ": " + c.why : "") :
          JSON.stringify(c) }))));
  }
  const controller = summary.controller || {};
  const facts = [
    ["plant", data.scenario ? data.scenario.plant : ""],
    ["duration", num(summary.duration_s) + " s (" + (summary.time_mode || "") + " time, " +
      (summary.engine || "") + " engine)"],
    ["run until", num(summary.engine_time_s) + " s"],
    ["wall time", num(summary.wall_time_s) + " s"],
    ["controller", (controller.command || []).join(" ")],
    ["controller ended", controller.how || controller.status || ""],
  ];
  const prov = summary.provenance || {};
  if (prov.hil_version) facts.push(["hil", prov.hil_version + " (" + (prov.hil_commit || "") + ")"]);
  if (summary.run_directory) facts.push(["run directory", summary.run_directory]);
  head.appendChild(table(["", ""], facts, "facts"));
  root.appendChild(head);

  if (Array.isArray(data.notes) && data.notes.length > 0) {
    const s = section("What this report could not show", "notes");
    s.appendChild(el("ul", {}, ...data.notes.map((n) => el("li", { text: n }))));
  }

  // ---- assertions and metrics -------------------------------------------------------------
  {
    const s = section("Assertions", "assertions");
    const rows = (summary.assertions || []).map((a) => {
      const measured = Object.entries(a)
        .filter(([k]) => k !== "name" && k !== "passed")
        .map(([k, v]) => k + " = " + num(v))
        .join(", ");
      return [el("span", { class: a.passed ? "pass" : "fail", text: a.passed ? "held" : "failed" }),
        a.name || "", measured];
    });
    if (rows.length === 0) s.appendChild(el("p", { text: "The scenario has no assertions." }));
    else s.appendChild(table(["", "assertion", "measured"], rows, "assertions"));
    const metrics = Object.entries(summary.metrics || {});
    if (metrics.length > 0) {
      s.appendChild(el("h3", { text: "Metrics" }));
      s.appendChild(table(["metric", "value"], metrics.map(([k, v]) => [k, num(v)]), "metrics"));
    }
  }

  // ---- markers: events, fault windows and instants ----------------------------------------
  const markers = data.markers || {};
  const events = markers.events || [];
  const faultInstants = markers.fault_instants || [];
  // A fault's window as it acted: from_s after the run's start, or after its event (after_event:
  // opened_s, when the event came; a window whose event never came never opened).
  const faultWindows = (state.fault_windows = ((summary.faults || {}).declared || []).map((f) => {
    const triggered = typeof f.after_event === "string" && f.after_event !== "";
    const base = triggered ? (typeof f.opened_s === "number" ? f.opened_s : null) : 0;
    const from = base == null || typeof f.from_s !== "number" ? null : base + f.from_s;
    return {
      name: f.name, from: from, to: from != null && typeof f.for_s === "number" ? from + f.for_s : null,
      applied: f.applied, after_event: triggered ? f.after_event : null, never_opened: triggered && base == null,
    };
  }));

  /// A uPlot plugin that draws with `draw(u, ctx, bbox)` after the series, clipped to the plot.
  function drawPlugin(draw) {
    return {
      hooks: {
        draw: [
          (u) => {
            const ctx = u.ctx;
            const { top, height, left, width } = u.bbox;
            ctx.save();
            ctx.beginPath();
            ctx.rect(left, top, width, height);
            ctx.clip();
            draw(u, ctx, { top, height, left, width });
            ctx.restore();
          },
        ],
      },
    };
  }

  function markersPlugin() {
    return drawPlugin((u, ctx, { top, height }) => {
      const xmax = u.scales.x.max;
      ctx.font = 10 * dpr + "px sans-serif";
      ctx.textAlign = "left";
      ctx.textBaseline = "alphabetic";
      for (const w of faultWindows) {
        if (w.from == null) continue;
        const x0 = u.valToPos(w.from, "x", true);
        const x1 = u.valToPos(w.to != null ? w.to : xmax, "x", true);
        ctx.fillStyle = "rgba(214, 39, 40, 0.10)";
        ctx.fillRect(x0, top, Math.max(1, x1 - x0), height);
        ctx.fillStyle = "rgba(160, 30, 30, 0.9)";
        ctx.fillText(w.name || "fault", x0 + 2 * dpr, top + 10 * dpr);
      }
      ctx.strokeStyle = "rgba(214, 39, 40, 0.7)";
      ctx.lineWidth = dpr;
      ctx.beginPath();
      for (const f of faultInstants) {
        const x = u.valToPos(f.t, "x", true);
        ctx.moveTo(x, top + height - 8 * dpr);
        ctx.lineTo(x, top + height);
      }
      ctx.stroke();
      ctx.strokeStyle = "rgba(255, 127, 14, 0.9)";
      ctx.setLineDash([4 * dpr, 3 * dpr]);
      ctx.beginPath();
      for (const e of events) {
        const x = u.valToPos(e.t, "x", true);
        ctx.moveTo(x, top);
        ctx.lineTo(x, top + height);
      }
      ctx.stroke();
    });
  }

  // Overshoot and settling of each step, drawn over the window the assertion checks.
  function stepsPlugin(plot, values) {
    return drawPlugin((u, ctx, { top, height }) => {
      ctx.font = 11 * dpr + "px sans-serif";
      ctx.textAlign = "left";
      ctx.textBaseline = "alphabetic";
      for (const s of plot.steps) {
        const to = Math.min(s.to_s, u.scales.x.max);
        const x0 = u.valToPos(s.from_s, "x", true);
        const x1 = u.valToPos(to, "x", true);
        ctx.fillStyle = s.passed === false ? "rgba(214,39,40,0.07)" : "rgba(31,119,180,0.06)";
        ctx.fillRect(x0, top, x1 - x0, height);
        const step = s.step_to - s.step_from;
        const band = s.settle_band * Math.abs(step);
        ctx.strokeStyle = "rgba(44,160,44,0.9)";
        ctx.lineWidth = dpr;
        ctx.setLineDash([5 * dpr, 4 * dpr]);
        for (const y of [s.step_to - band, s.step_to + band]) {
          const py = u.valToPos(y, "y", true);
          ctx.beginPath();
          ctx.moveTo(x0, py);
          ctx.lineTo(x1, py);
          ctx.stroke();
        }
        ctx.setLineDash([]);
        if (s.settling_s != null) {
          const xs = u.valToPos(s.from_s + s.settling_s, "x", true);
          ctx.strokeStyle = "rgba(44,160,44,1)";
          ctx.beginPath();
          ctx.moveTo(xs, top);
          ctx.lineTo(xs, top + height);
          ctx.stroke();
          ctx.fillStyle = "#1a6e1a";
          ctx.fillText("settled " + num(s.settling_s) + " s", xs + 3 * dpr, top + 12 * dpr);
        }
        // The peak in the step's direction inside the window.
        let best = -1;
        for (let i = 0; i < time.length; i++) {
          if (time[i] < s.from_s || time[i] > s.to_s || values[i] == null) continue;
          if (best < 0 || (step >= 0 ? values[i] > values[best] : values[i] < values[best]))
            best = i;
        }
        if (best >= 0) {
          const px = u.valToPos(time[best], "x", true);
          const py = u.valToPos(values[best], "y", true);
          ctx.fillStyle = "#d62728";
          ctx.beginPath();
          ctx.arc(px, py, 3.5 * dpr, 0, 2 * Math.PI);
          ctx.fill();
          const pct = s.overshoot_pct != null ? num(s.overshoot_pct) : "?";
          // Inside the plot, below the "settled" labels along its top.
          const ly = Math.min(top + height - 4 * dpr, Math.max(top + 26 * dpr, py + (step >= 0 ? -5 : 14) * dpr));
          ctx.fillText("overshoot " + pct + " %", px + 5 * dpr, ly);
        }
      }
    });
  }

  const charts = [];
  window.addEventListener("resize", () => {
    for (const c of charts) c.setSize({ width: width(), height: c.height });
  });

  function timePlot(container, plot) {
    const scale = plot.scale || 1;
    const series = [{ label: "t (s)" }];
    const columns = [time];
    let points = 0;
    plot.series.forEach((s, i) => {
      const raw = trace.values[s.column] || [];
      const v = scale === 1 ? raw : raw.map((x) => (x == null ? null : x * scale));
      for (const x of v) if (x != null) points++;
      columns.push(v);
      series.push({ label: s.label, stroke: palette[i % palette.length], width: 1.5, scale: "y" });
    });
    if (plot.reference) {
      columns.push(plot.reference);
      series.push({ label: "reference", stroke: "#555", dash: [6, 4], width: 1.2, scale: "y" });
    }
    const plugins = [markersPlugin()];
    if (plot.steps) plugins.push(stepsPlugin(plot, columns[1]));
    const title = plot.title + (plot.unit ? " (" + plot.unit + ")" : "");
    const box = el("div", { class: "plot", "data-kind": plot.kind || "" });
    box.appendChild(el("h3", { text: title }));
    container.appendChild(box);
    const chart = new uPlot(
      {
        width: width(),
        height: 230,
        scales: { x: { time: false } },
        axes: [{ label: "t (s)" }, { label: plot.unit || "" }],
        cursor: { sync: { key: sync.key } },
        series: series,
        plugins: plugins,
      },
      columns,
      box
    );
    sync.sub(chart);
    charts.push(chart);
    state.plots.push({ title: title, kind: plot.kind || "", series: plot.series.length, points: points });
    return chart;
  }

  // ---- time plots ------------------------------------------------------------------------
  {
    const s = section("Signals", "signals");
    const legend = el("p", { class: "legend" });
    legend.innerHTML = "";
    legend.appendChild(el("span", { class: "key events" }));
    legend.appendChild(document.createTextNode(" event (" + (markers.event_count || 0) + ")  "));
    legend.appendChild(el("span", { class: "key faults" }));
    legend.appendChild(document.createTextNode(
      " fault window / application (" + (markers.fault_count || 0) + " applied)  "));
    legend.appendChild(el("span", { class: "key band" }));
    legend.appendChild(document.createTextNode(" settling band of a step"));
    s.appendChild(legend);
    if (time.length === 0) s.appendChild(el("p", { text: "No trace rows." }));
    const plotsBox = el("div", {});
    s.appendChild(plotsBox);
    later.push(() => { for (const p of data.plots || []) timePlot(plotsBox, p); });
    // Any column on request.
    if (trace.columns.length > 1) {
      const pick = el("select", { id: "add-column" });
      trace.columns.slice(1).forEach((c, i) => pick.appendChild(el("option", { value: String(i + 1), text: c })));
      const button = el("button", { id: "add-plot", type: "button", text: "plot it" });
      const extra = el("div", { id: "extra-plots" });
      button.addEventListener("click", () => {
        const i = Number(pick.value);
        timePlot(extra, { title: trace.columns[i], unit: "", scale: 1, kind: "added",
          series: [{ column: i, label: trace.columns[i] }] });
      });
      s.appendChild(el("p", { class: "add" }, "Plot another trace column: ", pick, " ", button));
      s.appendChild(extra);
    }
  }

  // ---- events and faults -----------------------------------------------------------------
  {
    const s = section("Events and faults", "events");
    const rows = [];
    for (const e of events) rows.push([e.t, "event", e.kind, e.source, e.detail]);
    for (const w of faultWindows) {
      const where = w.never_opened ? "never opened: its event " + w.after_event + " never came" :
        "window " + secs(w.from) + " – " + (w.to != null ? secs(w.to) + " s" : "the end") +
        (w.after_event ? " (after " + w.after_event + ")" : "");
      rows.push([w.from != null ? w.from : Infinity, "fault", w.name, where, "applied " + num(w.applied) + " times"]);
    }
    rows.sort((a, b) => a[0] - b[0]);
    for (const r of rows) r[0] = r[0] === Infinity ? "—" : secs(r[0]);
    const shown = rows.slice(0, 200);
    const total = (markers.event_count || 0) + faultWindows.length;
    if (rows.length === 0) s.appendChild(el("p", { text: "No events, no faults." }));
    else s.appendChild(table(["t (s)", "", "kind", "source", "detail"], shown, "events"));
    if (total > shown.length)
      s.appendChild(el("p", { text: (total - shown.length) + " more rows: events.jsonl and faults.jsonl hold them all." }));
  }

  // ---- the controller's loop ------------------------------------------------------------
  {
    const s = section("The controller's loop", "loop");
    const pacing = summary.pacing || {};
    if (pacing.loops != null) {
      const p = pacing.period_ms || {};
      s.appendChild(el("p", { text:
        (pacing.loops) + " loops of " + (pacing.loop_request || "?") + "; period " +
        ["min", "p50", "p90", "p99", "max"].map((k) => k + " " + num(p[k]) + " ms").join(", ") +
        "; " + num(pacing.late) + " late (" + (pacing.late_rule || "") + ")" }));
    } else {
      s.appendChild(el("p", { text: "No loop was recognised in the controller's requests." }));
    }
    const loop = data.loop;
    const loopBox = el("div", {});
    s.appendChild(loopBox);
    later.push(() => {
    if (loop && loop.period_ms && loop.period_ms.length > 0) {
      const periods = loop.period_ms;
      // The bins span the 1st to the 99th percentile; periods outside go into the edge bins
      // (one 2 µs first period must not squeeze every other into one bar).
      const sorted = periods.filter((v) => v != null).sort((a, b) => a - b);
      const at = (q) => sorted[Math.min(sorted.length - 1, Math.floor(q * (sorted.length - 1)))];
      let lo = at(0.01), hi = at(0.99);
      if (!(hi > lo)) { const pad = Math.max(1e-3, Math.abs(lo) * 0.01); lo -= pad; hi += pad; }
      const bins = Math.max(10, Math.min(80, Math.ceil(Math.sqrt(periods.length))));
      const w = (hi - lo) / bins;
      const centers = [], counts = [];
      for (let i = 0; i < bins; i++) { centers.push(lo + (i + 0.5) * w); counts.push(0); }
      let outside = 0;
      for (const v of sorted) {
        if (v < lo || v > hi) outside++;
        counts[Math.max(0, Math.min(bins - 1, Math.floor((v - lo) / w)))]++;
      }
      const hist = el("div", { class: "plot", "data-kind": "histogram" });
      hist.appendChild(el("h3", { text: "Loop period histogram (ms)" + (outside > 0 ?
        "; " + outside + (outside === 1 ? " period" : " periods") + " outside " + num(lo) + "–" + num(hi) + " ms are in the edge bins" : "") }));
      loopBox.appendChild(hist);
      new uPlot({
        width: width(), height: 200,
        scales: { x: { time: false } },
        axes: [{ label: "period (ms)" }, { label: "loops" }],
        series: [{ label: "period (ms)" },
          { label: "loops", fill: "rgba(31,119,180,0.5)", stroke: "#1f77b4",
            paths: uPlot.paths.bars({ size: [0.95, 100] }), points: { show: false } }],
      }, [centers, counts], hist);
      state.plots.push({ title: "Loop period histogram", kind: "histogram", series: 1, points: periods.length });
      const lateValues = periods.map((v, i) => (loop.late[i] ? v : null));
      state.late = lateValues.filter((v) => v != null).length;
      const over = el("div", { class: "plot", "data-kind": "loop" });
      over.appendChild(el("h3", { text: "Loop period over time (ms); late periods in red" }));
      loopBox.appendChild(over);
      const chart = new uPlot({
        width: width(), height: 200,
        scales: { x: { time: false } },
        axes: [{ label: "t (s)" }, { label: "ms" }],
        cursor: { sync: { key: sync.key } },
        series: [{ label: "t (s)" },
          { label: "period", stroke: "#1f77b4", paths: () => null, points: { show: true, size: 3, fill: "#1f77b4" } },
          { label: "late", stroke: "#d62728", paths: () => null, points: { show: true, size: 6, fill: "#d62728" } }],
        plugins: [markersPlugin()],
      }, [loop.t, periods, lateValues], over);
      sync.sub(chart);
      charts.push(chart);
      state.plots.push({ title: "Loop period over time", kind: "loop", series: 2, points: periods.length });
      const late = [];
      for (let i = 0; i < periods.length && late.length < 50; i++)
        if (loop.late[i]) late.push([secs(loop.t[i]), num(periods[i])]);
      if (late.length > 0) {
        loopBox.appendChild(el("h3", { text: "Late periods" + (state.late > late.length ? " (first " + late.length + " of " + state.late + ")" : "") }));
        loopBox.appendChild(table(["t (s)", "period (ms)"], late, "late"));
      }
    }
    });
  }

  // ---- the bus --------------------------------------------------------------------------
  {
    const s = section("I2C bus", "bus");
    const rows = (data.bus || []).map((b) => [b.bus, b.address, b.device || "(nothing answers)",
      num(b.messages), num(b.per_s), num(b.reads), num(b.writes), num(b.bytes), num(b.failures)]);
    if (rows.length === 0) s.appendChild(el("p", { text: "No I2C messages in bus.pcapng." }));
    else s.appendChild(table(["bus", "address", "device", "messages", "messages/s", "reads", "writes",
      "data bytes", "failed"], rows, "bus"));
  }

  // ---- files ----------------------------------------------------------------------------
  {
    const s = section("Files", "files");
    const read = data.read || {};
    const now = {
      "trace.csv": read.trace_rows != null ? read.trace_rows + " rows" : "",
      "run.mcap": read.loop_periods != null ? read.loop_periods + " loop periods" : "",
      "bus.pcapng": read.bus_messages != null ? read.bus_messages + " messages" : "",
      "events.jsonl": read.events != null ? read.events + " events" : "",
      "faults.jsonl": read.fault_applications != null ? read.fault_applications + " applications" : "",
    };
    const files = summary.files && typeof summary.files === "object" ? summary.files : {};
    const rows = Object.entries(files).map(([name, f]) => [name,
      f && f.complete ? "complete" : "incomplete", Object.entries(f || {})
        .filter(([k]) => k !== "complete" && k !== "exists").map(([k, v]) => k + " = " + num(v)).join(", "),
      now[name] || ""]);
    s.appendChild(table(["file", "when the run ended", "(summary.json)", "read by this report"], rows, "files"));
  }

  // The charts are drawn after the first paint (the verdict and the tables show at once).
  window.hilPage.afterFirstPaint(() => {
    for (const f of later) f();
    state.ready = true;
  });
})();
