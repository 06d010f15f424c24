// SPDX-License-Identifier: MIT
// The campaign page (`hil campaign report DIR --html`, apps/hil/report.hpp): built from the
// campaign report the file embeds (#hil-data) with uPlot. Pass rates with their 95 % Wilson
// interval per group, heat maps of the pass rate over every pair of swept axes, each metric
// against each parameter, ECDFs of the metrics, the worst runs with links to their own reports,
// the first failing points, every run. What it drew is in window.hilCampaign (the tests read it).
(function () {
  "use strict";
  const state = (window.hilCampaign = { ready: false, plots: [], heatmaps: [], errors: [] });
  window.addEventListener("error", (e) => state.errors.push(String(e.message)));
  const { el, num, pct, table, palette, width } = window.hilPage;
  const root = document.getElementById("report");
  const section = (title, id) => window.hilPage.section(root, title, id);

  const data = JSON.parse(document.getElementById("hil-data").textContent);
  const rep = data.report || {};
  const runs = rep.runs || [];
  const groups = rep.groups || [];
  const sweeps = data.sweeps || [];
  const cases = data.cases || [];
  const links = data.links || [];
  const later = [];

  function link(index) {
    const href = links[index];
    const text = "run " + index;
    return href ? el("a", { href: href, text: text }) : el("span", { text: text });
  }
  const axisLabel = (a) => a.keys.join(" + ");
  const pointLabel = (p) => p.map((v) => num(v)).join(", ");
  // A group's case and point on each axis (the campaign's numbering: the case outermost, then
  // the axes in the plan's order, the last innermost).
  function place(g) {
    let rest = g;
    const point = new Array(sweeps.length).fill(0);
    for (let a = sweeps.length - 1; a >= 0; a--) {
      const n = sweeps[a].points.length;
      point[a] = rest % n;
      rest = Math.floor(rest / n);
    }
    return { case: rest, point: point };
  }
  const caseName = (c) => (cases.length > 1 && cases[c] ? cases[c].scenario + ": " + (cases[c].command || "(scenario's command)") : "");

  // ---- what the campaign is and how it went --------------------------------------------
  {
    const head = el("header", {});
    head.appendChild(el("h1", { text: data.title || "campaign" }));
    const counts = rep.counts || {};
    const pr = rep.pass_rate || {};
    const judged = pr.judged || 0;
    // Everything that makes the figures less than the plan asked for, as `hil campaign report`
    // names it on the terminal: first, and in the headline's colour.
    const problems = [];
    const without = (counts.missing || 0) + (counts.refused || 0);
    if (!rep.complete || without > 0)
      problems.push("INCOMPLETE: " + without + " of " + (rep.runs_planned || 0) +
        " runs have no verdict that counts (missing " + (counts.missing || 0) + ", refused " +
        (counts.refused || 0) + "); the figures below are of the runs that have one");
    for (const m of rep.mixed_inputs || []) problems.push("MIXED INPUTS: " + m);
    if (rep.foreign_runs > 0)
      problems.push("FOREIGN: " + rep.foreign_runs + " run directories hold another plan's or another run's files (counted as without a verdict)");
    if (counts.invalid > 0)
      problems.push("INVALID: " + counts.invalid + " runs could not be judged as asked (a fault that did not act, a refused call): they are neither passes nor failures, and left out of every rate");
    if (problems.length > 0) {
      const box = el("div", { class: "verdict incomplete", id: "verdict" });
      problems.forEach((t, i) => { if (i > 0) box.appendChild(el("br")); box.appendChild(document.createTextNode(t)); });
      head.appendChild(box);
    } else {
      head.appendChild(el("div", { class: "verdict campaign", id: "verdict" },
        "complete: every one of the " + (rep.runs_planned || 0) + " runs has its verdict"));
    }
    head.appendChild(el("p", { id: "pass-rate", text:
      "pass " + (pr.pass || 0) + " of " + judged + " judged runs" +
      (judged > 0 ? " (" + pct(pr.rate) + ", 95 % interval " + pct(pr.wilson95[0]) + " – " + pct(pr.wilson95[1]) + ")" : "") +
      "; fail " + (counts.fail || 0) + ", invalid " + (counts.invalid || 0) }));
    const facts = [
      ["plan", rep.plan || ""],
      ["plan sha256", rep.plan_sha256 || ""],
      ["cases", cases.map((c) => c.scenario + (c.command ? ": " + c.command : "")).join("; ")],
      ["swept", sweeps.map((a) => axisLabel(a) + " ∈ {" + a.points.map(pointLabel).join("; ") + "}").join(", ") || "nothing"],
      ["Monte Carlo", data.monte_carlo_n > 0 ? data.monte_carlo_n + " samples per point" : "no"],
    ];
    head.appendChild(table(["", ""], facts, "facts"));
    root.appendChild(head);
  }

  // ---- pass rate per group -------------------------------------------------------------
  const keys = [];
  for (const g of groups) for (const k of Object.keys(g.params || {})) if (!keys.includes(k)) keys.push(k);
  {
    const s = section("Pass rate per group", "groups");
    s.appendChild(el("p", { class: "note", text:
      "Each group is one point of the plan (a case and a value on each swept axis) and its Monte " +
      "Carlo samples. The bar is the pass rate, the whisker its 95 % Wilson interval." }));
    const rows = groups.map((g) => {
      const bar = el("div", { class: "rate" });
      if (g.pass_rate != null) {
        bar.appendChild(el("div", { class: "fill", style: "width:" + (100 * g.pass_rate).toFixed(1) + "%" }));
        bar.appendChild(el("div", { class: "ci", style: "left:" + (100 * g.wilson95[0]).toFixed(1) +
          "%;width:" + (100 * (g.wilson95[1] - g.wilson95[0])).toFixed(1) + "%" }));
      }
      return [...keys.map((k) => num((g.params || {})[k])), String(g.runs), String(g.pass), String(g.fail),
        String(g.invalid), String(g.missing + (g.refused || 0)), pct(g.pass_rate),
        g.pass_rate == null ? "—" : pct(g.wilson95[0]) + " – " + pct(g.wilson95[1]), bar];
    });
    s.appendChild(el("div", { class: "wide" },
      table([...keys, "runs", "pass", "fail", "invalid", "missing", "pass rate", "95 % interval", ""], rows, "groups")));
  }

  // ---- heat maps ----------------------------------------------------------------------
  {
    const s = section("Pass rate over two swept axes", "heatmaps");
    const ncases = Math.max(1, cases.length);
    let drawn = 0;
    for (let c = 0; c < ncases; c++) {
      for (let i = 0; i < sweeps.length; i++) {
        for (let j = i + 1; j < sweeps.length; j++) {
          const cells = sweeps[i].points.map(() => sweeps[j].points.map(() => ({ pass: 0, judged: 0, missing: 0, invalid: 0 })));
          groups.forEach((g, gi) => {
            const p = place(gi);
            if (p.case !== c) return;
            const cell = cells[p.point[i]][p.point[j]];
            cell.pass += g.pass;
            cell.judged += g.pass + g.fail;
            cell.missing += g.missing + (g.refused || 0);
            cell.invalid += g.invalid || 0;
          });
          const others = sweeps.filter((_, k) => k !== i && k !== j).map(axisLabel);
          const title = axisLabel(sweeps[i]) + " × " + axisLabel(sweeps[j]) +
            (caseName(c) ? " — " + caseName(c) : "") + (others.length ? " (over every " + others.join(", ") + ")" : "");
          const t = el("table", { class: "heatmap" });
          t.appendChild(el("caption", { text: title }));
          t.appendChild(el("tr", {}, el("th", { text: axisLabel(sweeps[i]) + " \\ " + axisLabel(sweeps[j]) }),
            ...sweeps[j].points.map((p) => el("th", { text: pointLabel(p) }))));
          cells.forEach((row, ri) => {
            t.appendChild(el("tr", {}, el("th", { text: pointLabel(sweeps[i].points[ri]) }),
              ...row.map((cell) => {
                const marks = (cell.missing ? " *" : "") + (cell.invalid ? " †" : "");
                const more = (cell.missing ? ", " + cell.missing + " without a verdict" : "") +
                  (cell.invalid ? ", " + cell.invalid + " INVALID" : "");
                if (cell.judged === 0)
                  return el("td", { class: "empty", title: "no judged run" + more,
                    text: (cell.missing ? "missing" : cell.invalid ? "invalid" : "—") + marks });
                const r = cell.pass / cell.judged;
                // Red (0) to green (1) through yellow.
                const hue = Math.round(120 * r);
                return el("td", { style: "background:hsl(" + hue + ",70%,72%)",
                  title: cell.pass + " of " + cell.judged + " judged runs passed" + more,
                  text: pct(r) + marks });
              })));
          });
          s.appendChild(t);
          state.heatmaps.push({ case: c, rows: axisLabel(sweeps[i]), columns: axisLabel(sweeps[j]),
            cells: cells.map((row) => row.map((cell) => [cell.pass, cell.judged])) });
          drawn++;
        }
      }
    }
    if (drawn === 0)
      s.appendChild(el("p", { text: "The plan sweeps fewer than two axes: no heat map." }));
    else
      s.appendChild(el("p", { class: "note", text: "* some runs of the cell have no verdict that counts (missing or refused); † some are INVALID (left out of the rate)." }));
  }

  // ---- charts --------------------------------------------------------------------------
  const metricNames = rep.metric_names || [];
  const params = (rep.param_names || []).filter((k) => !k.startsWith("case.") && k !== "mc.sample" && k !== "run.seed" &&
    runs.some((r) => typeof (r.params || {})[k] === "number"));

  function chart(container, title, kind, opts, columns, points) {
    const box = el("div", { class: "plot", "data-kind": kind });
    box.appendChild(el("h3", { text: title }));
    container.appendChild(box);
    // The y axis wide enough for its label (the title above names the metric in full).
    if (opts.axes && opts.axes[1]) opts.axes[1] = Object.assign({ size: 70, labelSize: 20 }, opts.axes[1]);
    new uPlot(Object.assign({ width: width(), height: 220, scales: { x: { time: false } } }, opts), columns, box);
    state.plots.push({ title: title, kind: kind, points: points });
  }

  {
    const s = section("Each metric against each parameter", "scatter");
    const box = el("div", {});
    s.appendChild(box);
    if (metricNames.length === 0 || params.length === 0)
      box.appendChild(el("p", { text: "No metric, or no numeric parameter that varies." }));
    later.push(() => {
      for (const m of metricNames) {
        for (const k of params) {
          const pts = runs.filter((r) => typeof (r.params || {})[k] === "number" && typeof (r.metrics || {})[m] === "number")
            .map((r) => [r.params[k], r.metrics[m], r.result]).sort((a, b) => a[0] - b[0]);
          if (pts.length === 0) continue;
          chart(box, m + " against " + k, "scatter", {
            axes: [{ label: k }, { label: m.length <= 24 ? m : "value (see the title)" }],
            scales: { x: { time: false, range: (u, lo, hi) => {
              const pad = hi > lo ? 0.04 * (hi - lo) : Math.max(1e-9, Math.abs(lo) * 0.05 || 1);
              return [lo - pad, hi + pad];
            } } },
            // Drawn in this order: a failure is never hidden under a pass or an INVALID run.
            series: [{ label: k },
              { label: "INVALID", stroke: "#c99a1c", paths: () => null, points: { show: true, size: 9, fill: "#f0d488" } },
              { label: "PASS", stroke: "#2e7d32", paths: () => null, points: { show: true, size: 6, fill: "#2e7d32" } },
              { label: "FAIL", stroke: "#c0392b", paths: () => null, points: { show: true, size: 6, fill: "#c0392b" } }],
          }, [pts.map((p) => p[0]),
            pts.map((p) => (p[2] === "INVALID" ? p[1] : null)),
            pts.map((p) => (p[2] === "PASS" ? p[1] : null)),
            pts.map((p) => (p[2] === "FAIL" ? p[1] : null))], pts.length);
        }
      }
    });
  }

  {
    const s = section("ECDFs of the metrics", "ecdf");
    const box = el("div", {});
    s.appendChild(box);
    if (metricNames.length === 0)
      box.appendChild(el("p", { text: "The runs' summaries have no metrics (this rig reports none yet)." }));
    later.push(() => {
      const ncases = Math.max(1, cases.length);
      for (const m of metricNames) {
        // One step curve per case: the fraction of its runs with the metric at most x.
        const byCase = [];
        for (let c = 0; c < ncases; c++) byCase.push([]);
        for (const r of runs) {
          if (typeof (r.metrics || {})[m] !== "number") continue;
          byCase[cases.length > 1 ? place(r.group).case : 0].push(r.metrics[m]);
        }
        const xs = [...new Set(byCase.flat())].sort((a, b) => a - b);
        if (xs.length === 0) continue;
        const columns = [xs];
        const series = [{ label: m }];
        byCase.forEach((values, c) => {
          const v = values.slice().sort((a, b) => a - b);
          let k = 0;
          columns.push(xs.map((x) => { while (k < v.length && v[k] <= x) k++; return v.length ? k / v.length : null; }));
          series.push({ label: (caseName(c) || "all runs") + " (" + v.length + ")", stroke: palette[c % palette.length],
            width: 1.5, paths: uPlot.paths.stepped({ align: 1 }), points: { show: false } });
        });
        chart(box, "ECDF of " + m, "ecdf", { axes: [{ label: m }, { label: "fraction at most x" }],
          scales: { x: { time: false }, y: { range: [0, 1] } }, series: series }, columns,
          byCase.reduce((n, v) => n + v.length, 0));
      }
    });
  }

  // ---- worst runs, first failing points, every run -------------------------------------
  {
    const s = section("Worst runs", "worst");
    const rows = [];
    for (const m of metricNames) {
      const w = ((rep.metrics || {})[m] || {}).worst;
      if (!w) continue;
      rows.push([m, num(w.value) + " (" + w.direction + ")", link(w.index), el("code", { text: w.replay || "" })]);
    }
    if (rows.length === 0) s.appendChild(el("p", { text: "No metrics." }));
    else s.appendChild(table(["metric", "worst", "run", "replays it alone"], rows, "worst"));
  }
  {
    const s = section("First failing point along each swept axis", "first-failing");
    const rows = (rep.first_failing || []).map((f) => [
      (f.axis || []).join(" + "),
      Object.entries(f.held || {}).map(([k, v]) => k + " = " + num(v)).join(", "),
      num(f.last_passing), num(f.first_failing)]);
    if (rows.length === 0) s.appendChild(el("p", { text: "No swept axis, or none fails." }));
    else s.appendChild(table(["axis", "the others held at", "last passing", "first failing"], rows, "first-failing"));
  }
  {
    const s = section("Every run", "runs");
    const shown = runs.slice(0, 3000);
    const varying = rep.param_names || [];
    const rows = shown.map((r) => [link(r.index), r.result || "—", (r.causes || []).join(", "),
      ...varying.map((k) => num((r.params || {})[k])), ...metricNames.map((m) => num((r.metrics || {})[m]))]);
    s.appendChild(el("div", { class: "wide" },
      table(["", "verdict", "causes", ...varying, ...metricNames], rows, "runs")));
    if (runs.length > shown.length)
      s.appendChild(el("p", { text: (runs.length - shown.length) + " more runs: report.csv lists them all." }));
  }

  window.hilPage.afterFirstPaint(() => {
    for (const f of later) f();
    state.ready = true;
  });
})();
