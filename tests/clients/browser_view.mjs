// The live page in a real browser: Debian's chromium, driven by puppeteer-core, opens the page
// segway-bridge serves, and the test reads what a person would see: that the drawing moves and
// that the φ1 shown follows the plant's state. It writes the samples (plant time, φ1 shown) for
// the C++ test to compare with the plant's telemetry, and a screenshot.
//
//   node browser_view.mjs --url http://127.0.0.1:PORT/ [--seconds 3] [--out FILE] [--screenshot PNG]
//                         [--max-seconds 60] [--chromium /usr/bin/chromium]
// --max-seconds bounds the sampling (a loaded machine or a sanitizer build draws slowly). Progress
// goes to stderr with the seconds since start, so a slow run says where its time went.
// Exit 0: the page connected, decoded states, showed them and the drawing moved.
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import puppeteer from "puppeteer-core";

const args = { url: "", seconds: 3, maxSeconds: 60, out: "", screenshot: "", chromium: "/usr/bin/chromium" };
for (let i = 2; i < process.argv.length; ++i) {
  const a = process.argv[i], v = process.argv[i + 1];
  if (a === "--url") { args.url = v; ++i; }
  else if (a === "--seconds") { args.seconds = Number(v); ++i; }
  else if (a === "--out") { args.out = v; ++i; }
  else if (a === "--max-seconds") { args.maxSeconds = Number(v); ++i; }
  else if (a === "--screenshot") { args.screenshot = v; ++i; }
  else if (a === "--chromium") { args.chromium = v; ++i; }
  else { console.error(`browser_view: unknown argument ${a}`); process.exit(2); }
}
if (!fs.existsSync(args.chromium)) {
  console.error(`browser_view: no browser at ${args.chromium} (Debian's chromium: tools/dev/install-deps.sh installs it)`);
  process.exit(1);
}
const started = Date.now();
const progress = (what) => console.error(`browser_view: ${((Date.now() - started) / 1000).toFixed(1)} s: ${what}`);
const failures = [];
const profile = fs.mkdtempSync(path.join(os.tmpdir(), "segway-chromium-"));
const browser = await puppeteer.launch({
  executablePath: args.chromium, headless: true, userDataDir: profile,
  // As root chromium needs --no-sandbox; the rest keep it from reaching for the network this
  // machine does not have.
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--window-size=1280,800"],
});
progress("chromium launched");
const result = { samples: [], frames_differ: 0, console_errors: [] };
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 800 });
  page.on("console", (m) => { if (m.type() === "error") result.console_errors.push(m.text()); });
  page.on("pageerror", (e) => result.console_errors.push(String(e)));
  const requests = [];
  page.on("request", (r) => requests.push(r.url()));
  // A server still starting refuses the connection: try again for up to 15 s, as a person would.
  for (let tries = 0; ; ++tries) {
    try {
      await page.goto(args.url, { waitUntil: "load", timeout: 15000 });
      break;
    } catch (e) {
      if (tries >= 30 || !/ERR_CONNECTION_REFUSED/.test(e.message)) throw e;
      await new Promise((r) => setTimeout(r, 500));
    }
  }
  progress("page loaded");
  await page.waitForFunction(() => typeof shown !== "undefined" && shown !== null, { timeout: 30000 });
  progress("first state drawn");
  const t0 = Date.now();
  let previous = null;
  // At least --seconds and 8 samples (a loaded machine draws slowly), at most --max-seconds.
  while ((Date.now() - t0 < args.seconds * 1000 || result.samples.length < 8) && Date.now() - t0 < args.maxSeconds * 1000) {
    // The page draws on animation frames: the header shows the state of the last frame drawn.
    const check = await page.evaluate(() => ({
      text: document.getElementById("phi1").textContent, sim_time: shown.sim_time, seq: shown.seq,
      phi1: shown.phi1, mode: document.getElementById("mode").textContent,
      link: document.getElementById("link").textContent }));
    if (check.text !== check.phi1) failures.push(`the header shows φ1 ${check.text}, its frame's state ${check.phi1}`);
    result.samples.push({ sim_time: check.sim_time, shown_phi1_deg: Number(check.text), seq: check.seq,
                          mode: check.mode, link: check.link });
    // A checksum of the drawing's pixels, computed in the page (a PNG of it each time is slow).
    const img = await page.$eval("#machine", (c) => {
      const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
      let h = 0;
      for (let i = 0; i < d.length; i += 16) h = (h * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) >>> 0;
      return h;
    });
    if (previous !== null && img !== previous) ++result.frames_differ;
    previous = img;
    progress(`sample ${result.samples.length}`);
    await new Promise((r) => setTimeout(r, 150));
  }
  if (args.screenshot) await page.screenshot({ path: args.screenshot });
  progress("screenshot taken");
  const foreign = requests.filter((u) => !u.startsWith(new URL(args.url).origin) && !u.startsWith("data:"));
  if (foreign.length) failures.push(`the page asked for something elsewhere: ${foreign.join(", ")}`);
  result.requests = requests.length;
} catch (e) {
  failures.push(`browser: ${e.message}`);
} finally {
  await browser.close();
  fs.rmSync(profile, { recursive: true, force: true });
}
if (result.samples.length < 5) failures.push(`only ${result.samples.length} samples of the page`);
if (result.frames_differ < 3) failures.push(`the drawing changed only ${result.frames_differ} times`);
const seqs = new Set(result.samples.map((s) => s.seq));
if (seqs.size < 3) failures.push("the state shown did not change");
if (result.console_errors.length) failures.push(`console errors: ${result.console_errors.join(" | ")}`);
result.failures = failures;
if (args.out) fs.writeFileSync(args.out, JSON.stringify(result));
console.log(JSON.stringify({ samples: result.samples.length, frames_differ: result.frames_differ, failures }, null, 1));
process.exit(failures.length ? 1 : 0);
