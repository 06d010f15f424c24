// SPDX-License-Identifier: MIT
// Opens a report.html (a run's or a campaign's) in Debian's headless Chromium through playwright-core (npm, installed in
// the build tree: web/package-lock.json) and prints what a viewer would see as one JSON object:
// console errors and page errors, every request the page made, what the page says it drew
// (window.hilReport), the verdict text, the first paint time, and the pixel variance of a
// full-page screenshot (0 for a blank page).
// Usage: node report_check.js NODE_MODULES_DIR REPORT_HTML SCREENSHOT_PNG [CLICK_COLUMN]
"use strict";
const path = require("path");
const [, , modules, report, screenshot, clickColumn] = process.argv;
const { chromium } = require(path.join(modules, "playwright-core"));

(async () => {
  const browser = await chromium.launch({
    executablePath: process.env.HIL_CHROMIUM || "/usr/bin/chromium",
    args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"],
  });
  const out = { console_errors: [], page_errors: [], requests: [] };
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
    page.on("console", (m) => { if (m.type() === "error") out.console_errors.push(m.text()); });
    page.on("pageerror", (e) => out.page_errors.push(String(e)));
    const url = "file://" + path.resolve(report);
    page.on("request", (r) => { if (r.url() !== url) out.requests.push(r.url()); });
    const started = Date.now();
    await page.goto(url, { waitUntil: "load" });
    // A run's page (window.hilReport) or a campaign's (window.hilCampaign).
    const page_state = () => window.hilReport || window.hilCampaign;
    await page.waitForFunction(() => (window.hilReport || window.hilCampaign || {}).ready, null, { timeout: 20000 });
    out.load_ms = Date.now() - started;
    if (clickColumn) {
      await page.selectOption("#add-column", { label: clickColumn });
      await page.click("#add-plot");
    }
    out.report = await page.evaluate(page_state);
    out.verdict = await page.textContent("#verdict");
    out.canvases = await page.evaluate(() => document.querySelectorAll("canvas").length);
    out.first_paint_ms = await page.evaluate(() => {
      const p = performance.getEntriesByName("first-contentful-paint")[0] ||
        performance.getEntriesByType("paint")[0];
      return p ? p.startTime : null;
    });
    const png = await page.screenshot({ path: screenshot, fullPage: true });
    // Pixel variance of the screenshot, computed by the browser on a blank page of its own.
    const blank = await browser.newPage();
    out.variance = await blank.evaluate(async (b64) => {
      const img = new Image();
      img.src = "data:image/png;base64," + b64;
      await img.decode();
      const c = document.createElement("canvas");
      c.width = img.width;
      c.height = img.height;
      const ctx = c.getContext("2d");
      ctx.drawImage(img, 0, 0);
      const d = ctx.getImageData(0, 0, c.width, c.height).data;
      let n = 0, sum = 0, sum2 = 0;
      for (let i = 0; i < d.length; i += 4) {
        const y = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
        sum += y;
        sum2 += y * y;
        n++;
      }
      const mean = sum / n;
      return { width: c.width, height: c.height, variance: sum2 / n - mean * mean };
    }, png.toString("base64"));
  } finally {
    await browser.close();
  }
  process.stdout.write(JSON.stringify(out) + "\n");
})().catch((e) => {
  process.stderr.write(String(e && e.stack ? e.stack : e) + "\n");
  process.exit(1);
});
