// The live view in a real browser (docs/live-view.md): Debian's chromium, headless, driven by
// playwright-core, against `follower run --dry-run --loop --web` started by run.sh on the
// bundled recording (samples/follow) with a token.
//
// Checks, each printed as one line ("ok" or "FAIL" with its figures):
//   1. the page loads with no console errors (nor uncaught exceptions);
//   2. the stream paints non-blank frames on the canvas;
//   3. the numbers follow the recording: the distance and bearing shown are the recording's
//      truth (samples/follow/truth.jsonl) for the frame shown, within the tracker's lag;
//   4. the overlay matches the detection within 2 px: the marker centre drawn for a frame is
//      where `follower detect` finds it in that frame's file, and the canvas holds the
//      crosshair's colour there;
//   5. STOP gives a stop line in the motor log within 100 ms, and the motors stay stopped;
//   6. RESUME lets motion resume;
//   7. a wrong or missing token gets 401;
// and saves a screenshot. Environment: URL (the page, without the token), TOKEN, MOTOR_LOG,
// DETECT (follower detect's lines for the recording), TRUTH, SCREENSHOT, CHROMIUM.

import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const env = (k) => {
  const v = process.env[k];
  if (!v) throw new Error(`${k} is not set`);
  return v;
};
const URL_BASE = env("URL");
const TOKEN = env("TOKEN");
const MOTOR_LOG = env("MOTOR_LOG");
const SCREENSHOT = env("SCREENSHOT");
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";

const lines = (file) => fs.readFileSync(file, "utf8").split("\n").filter((l) => l.trim()).map((l) => JSON.parse(l));
const detect = lines(env("DETECT"));
const truth = lines(env("TRUTH"));
const FRAMES = truth.length;

let failures = 0;
function check(name, ok, figures) {
  console.log(`${ok ? "ok  " : "FAIL"} ${name}: ${JSON.stringify(figures)}`);
  if (!ok) failures++;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const motorLines = () => fs.readFileSync(MOTOR_LOG, "utf8").split("\n").filter((l) => l.trim()).map((l) => JSON.parse(l));
const isStop = (r) => r.left === 0 && r.right === 0;

const profile = fs.mkdtempSync(path.join(os.tmpdir(), "follower-chromium-"));
// A fresh profile (playwright passes it as --user-data-dir).
const browser = await chromium.launchPersistentContext(profile, {
  executablePath: CHROMIUM,
  headless: true,
  viewport: { width: 1280, height: 900 },
  args: [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
  ],
});
try {
  const page = await browser.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));

  // 1. The page, with the token in its address (as the journal's line gives it).
  const started = Date.now();
  const response = await page.goto(`${URL_BASE}/?token=${TOKEN}`);
  await page.waitForFunction(() => window.liveView && window.liveView.frames >= 5, null, { timeout: 20000 });
  check("page loads and the stream runs", response.status() === 200, {
    status: response.status(), frames_within_ms: Date.now() - started,
  });

  // 2. Non-blank frames: the canvas' grey levels spread like a camera frame's.
  const pixels = await page.evaluate(() => {
    const c = document.getElementById("view");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let sum = 0, sq = 0, n = 0;
    for (let i = 0; i < d.length; i += 4 * 7) { const v = d[i]; sum += v; sq += v * v; n++; }
    const mean = sum / n;
    return { width: c.width, height: c.height, mean, std: Math.sqrt(sq / n - mean * mean) };
  });
  check("the stream paints non-blank frames", pixels.std > 10 && pixels.mean > 20, pixels);

  // 3. + 4. Over three seconds, twelve looks at what the page shows: the numbers against the
  // recording's truth for the frame shown, and the overlay against the detector's lines.
  const misses = [];
  let withCentre = 0;
  let worstCentre = 0, worstDistance = 0, worstBearing = 0, crosshairs = 0, looks = 0;
  const shownFrames = new Set();
  const distances = [];
  for (let i = 0; i < 12; i++) {
    await sleep(250);
    const seen = await page.evaluate(() => {
      // In one go (no frame is drawn meanwhile): the overlay drawn last and the canvas there.
      const o = window.liveView.lastOverlay, s = window.liveView.lastState;
      const c = document.getElementById("view").getContext("2d");
      let crosshair = null;
      if (o && o.center_px) {
        // The crosshair's horizontal stroke passes 6 px right of the centre: the most yellow
        // pixel within 2 px of that point (the tolerance of the check).
        const p = c.getImageData(Math.round(o.center_px[0] + 4), Math.round(o.center_px[1]) - 2, 5, 5).data;
        let best = -1;
        for (let i = 0; i < p.length; i += 4) {
          const score = p[i] + p[i + 1] - 2 * p[i + 2];
          if (score > best) { best = score; crosshair = [p[i], p[i + 1], p[i + 2]]; }
        }
      }
      return { overlay: o, state: s, crosshair, shown: document.getElementById("n-distance").textContent };
    });
    looks++;
    const o = seen.overlay;
    const file = o.frame % FRAMES;
    shownFrames.add(o.frame);
    const d = detect[file];
    if (o.center_px && d.found) {
      withCentre++;
      worstCentre = Math.max(worstCentre, Math.hypot(o.center_px[0] - d.center_px[0], o.center_px[1] - d.center_px[1]));
      const [r, g, b] = seen.crosshair;
      if (r > 200 && g > 200 && b < 120) crosshairs++;
      else misses.push({ frame: o.frame, center_px: o.center_px, colour: seen.crosshair });
    } else if (!!o.center_px !== !!d.found) {
      worstCentre = Infinity;
    }
    // The state shown is the tracker's at about the frame's time: its own frame's truth.
    // Compared where the tracker follows that frame's own detection, and not in the first
    // five frames after the recording loops back to its start (a jump no camera makes, which
    // the tracker's filters take a few frames to follow).
    const s = seen.state;
    const t = truth[s.overlay.frame % FRAMES];
    if (s.distance_m !== null && t.present && s.tracked === "detected" && s.overlay.frame % FRAMES >= 5) {
      worstDistance = Math.max(worstDistance, Math.abs(s.distance_m - t.distance_m) / t.distance_m);
      worstBearing = Math.max(worstBearing, Math.abs(s.bearing_deg - t.bearing_deg));
      distances.push(s.distance_m);
    }
  }
  const spread = Math.max(...distances) - Math.min(...distances);
  check("the overlay matches the detection within 2 px", withCentre >= 6 && worstCentre <= 2 && crosshairs === withCentre, {
    looks, with_marker: withCentre, worst_centre_px: +worstCentre.toFixed(3), crosshair_drawn: crosshairs, misses,
  });
  check("the numbers follow the recording", distances.length >= 6 && worstDistance < 0.1 && worstBearing < 3 && shownFrames.size >= 8, {
    looks: distances.length, frames_shown: shownFrames.size,
    worst_distance_error: +(worstDistance * 100).toFixed(2) + "%", worst_bearing_error_deg: +worstBearing.toFixed(2),
    distance_range_m: +spread.toFixed(3),
  });

  // 5. STOP: a stop line in the motor log within 100 ms of the click, then no motion.
  await page.waitForFunction(() => window.liveView.lastState && window.liveView.lastState.left !== 0, null, { timeout: 10000 });
  // Timed from the button's handler in the page (the moment the request leaves) to the
  // moment this process sees the stop line in the file: an upper bound.
  const before = motorLines().length;
  await page.click("#stop");
  let seenAt = null;
  const polling = Date.now();
  while (Date.now() - polling < 3000) {
    const r = motorLines().slice(before);
    if (r.some(isStop)) { seenAt = Date.now(); break; }
    await sleep(1);
  }
  const sentAt = await page.evaluate(() => window.liveView.stopSentAt);
  const stopMs = seenAt === null ? null : +(seenAt - sentAt).toFixed(1);
  await sleep(700);
  const afterStop = motorLines();
  const stopIndex = afterStop.slice(before).findIndex(isStop) + before;
  const heldStill = afterStop.slice(stopIndex).every(isStop);
  await page.waitForFunction(() => window.liveView.lastState.stopped === true, null, { timeout: 2000 });
  check("STOP gives a stop line in the motor log within 100 ms and holds", stopMs !== null && stopMs <= 100 && heldStill, {
    stop_line_after_ms: stopMs, held_for_ms: 700, lines_while_held: afterStop.length - stopIndex,
  });
  await page.screenshot({ path: SCREENSHOT, fullPage: true });

  // 6. RESUME: motion again.
  const resumed = Date.now();
  const n = motorLines().length;
  await page.click("#resume");
  let moveMs = null;
  while (Date.now() - resumed < 5000) {
    if (motorLines().slice(n).some((r) => !isStop(r))) { moveMs = Date.now() - resumed; break; }
    await sleep(5);
  }
  check("RESUME lets motion resume", moveMs !== null, { moving_after_ms: moveMs });

  // 7. The token: 401 without it or with a wrong one (the page and STOP need none).
  const status = async (p, init = {}) => (await fetch(URL_BASE + p, init)).status;
  const codes = {
    state_none: await status("/api/state"),
    state_wrong: await status("/api/state", { headers: { Authorization: "Bearer wrong-token" } }),
    stream_wrong: await status("/stream.mjpg?token=wrong-token"),
    events_none: await status("/api/events"),
    resume_none: await status("/api/resume", { method: "POST" }),
    state_right: await status("/api/state", { headers: { Authorization: `Bearer ${TOKEN}` } }),
    page_none: await status("/"),
  };
  check("a wrong or missing token gets 401", codes.state_none === 401 && codes.state_wrong === 401 &&
    codes.stream_wrong === 401 && codes.events_none === 401 && codes.resume_none === 401 &&
    codes.state_right === 200 && codes.page_none === 200, codes);

  // 1, at the end: nothing went to the console as an error all along.
  check("no console errors", errors.length === 0, { errors });
} finally {
  await browser.close();
  fs.rmSync(profile, { recursive: true, force: true });
}
console.log(failures === 0 ? "live view: all checks passed" : `live view: ${failures} check(s) failed`);
process.exit(failures === 0 ? 0 : 1);
