// SPDX-License-Identifier: MIT
// What both pages of apps/hil/web/ share (report.js: a run; campaign.js: a campaign): small DOM
// helpers and number formats, as window.hilPage. Inlined before the page's own script.
(function () {
  "use strict";
  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "class") e.className = v;
      else if (k === "text") e.textContent = v;
      else e.setAttribute(k, v);
    }
    for (const c of children) {
      if (c == null) continue;
      e.appendChild(typeof c === "string" ? document.createTextNode(c) : c);
    }
    return e;
  }
  /// A measured value: integers as they are, others to 4 significant digits.
  function num(v) {
    if (v === null || v === undefined) return "—";
    if (typeof v !== "number") return typeof v === "object" ? JSON.stringify(v) : String(v);
    if (!Number.isFinite(v)) return String(v);
    if (Number.isInteger(v)) return String(v);
    const a = Math.abs(v);
    if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(3);
    return String(+v.toPrecision(4));
  }
  /// A time in seconds: fixed to 0.1 µs, without trailing zeros.
  function secs(v) {
    if (typeof v !== "number" || !Number.isFinite(v)) return num(v);
    return String(+v.toFixed(7));
  }
  /// A fraction as a percentage to 0.1 %.
  function pct(v) {
    return typeof v === "number" && Number.isFinite(v) ? (100 * v).toFixed(1) + " %" : "—";
  }
  function table(headers, rows, cls) {
    const t = el("table", { class: cls || "" });
    t.appendChild(el("thead", {}, el("tr", {}, ...headers.map((h) => el("th", { text: h })))));
    const body = el("tbody");
    for (const r of rows) {
      body.appendChild(
        el("tr", {}, ...r.map((c) => (c instanceof Node ? el("td", {}, c) : el("td", { text: c }))))
      );
    }
    t.appendChild(body);
    return t;
  }
  function section(root, title, id) {
    const s = el("section", { id: id });
    s.appendChild(el("h2", { text: title }));
    root.appendChild(s);
    return s;
  }
  /// A chart's width: the window's, within 480..1200 px.
  function width() {
    return Math.max(480, Math.min(1200, document.documentElement.clientWidth - 48));
  }
  /// Runs `fn` once, right after the first paint (so the verdict and the tables show before the
  /// charts are drawn), or after 200 ms in a page opened in the background (no frames there).
  function afterFirstPaint(fn) {
    let done = false;
    const once = () => {
      if (done) return;
      done = true;
      fn();
    };
    requestAnimationFrame(() => setTimeout(once, 0));
    setTimeout(once, 200);
  }
  const palette = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b"];
  window.hilPage = { el, num, secs, pct, table, section, width, palette, afterFirstPaint };
})();
