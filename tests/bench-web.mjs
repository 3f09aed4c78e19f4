// Benchmark of the page in headless Chromium: a ~100K-triangle GLB (the grid cube of
// fixtures.mjs, n = 91: 99,372 triangles) from file input to `done`, and how responsive
// the page stays meanwhile (the longest gap between animation frames on the main
// thread, while the pipeline runs and overall). Needs web/build.sh to have run (release for meaningful numbers).
// Usage: node tests/bench-web.mjs [n]   -> one JSON line
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";
import { serve } from "./static-server.mjs";
import { gridCubeGlb } from "./fixtures.mjs";
import { parseStats } from "../web/stats.js";

const n = Number(process.argv[2] ?? 91);
const root = fileURLToPath(new URL("..", import.meta.url));
const server = await serve(root);
const profile = mkdtempSync(join(tmpdir(), "topgen-chromium-"));
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  ignoreDefaultArgs: true,
  args: ["--headless=new", "--no-sandbox", "--disable-gpu-sandbox", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-quic", `--user-data-dir=${profile}`, "--remote-debugging-pipe", "about:blank"],
});
try {
  const page = await browser.newPage({ viewport: { width: 1200, height: 800 } });
  await page.goto(`${server.url}/index.html`);
  const status = () => page.getByTestId("status").textContent();
  await page.waitForFunction(() => document.querySelector('[data-testid="status"]').textContent === "done");

  const glb = gridCubeGlb(n);
  await page.evaluate(() => {
    window.benchGaps = [];
    let last = performance.now();
    const tick = (t) => {
      const running = document.querySelector('[data-testid="status"]').textContent.startsWith("running");
      window.benchGaps.push([t - last, running]);
      last = t;
      window.benchFrame = requestAnimationFrame(tick);
    };
    window.benchFrame = requestAnimationFrame(tick);
  });
  const started = Date.now();
  await page.getByTestId("file-input").setInputFiles({ name: "big.glb", mimeType: "model/gltf-binary", buffer: Buffer.from(glb) });
  await page.waitForFunction(() => {
    const s = document.querySelector('[data-testid="status"]').textContent;
    return s === "done" || s.startsWith("error");
  }, null, { timeout: 300_000 });
  const wallMs = Date.now() - started;
  const gaps = await page.evaluate(() => {
    cancelAnimationFrame(window.benchFrame);
    return window.benchGaps;
  });
  const s = parseStats(await page.getByTestId("stats").textContent());
  console.log(JSON.stringify({
    status: await status(),
    triangles: Number(s.triangles),
    file_bytes: glb.length,
    wall_ms: wallMs,
    page_total_ms: Number(s.total_ms),
    stages: Object.fromEntries(Object.entries(s).filter(([k]) => k.startsWith("stage."))),
    // While the worker runs the pipeline, and overall (which includes building the
    // three.js geometry and the first draw of the result, software GL when headless).
    longest_frame_gap_while_running_ms: Math.round(Math.max(0, ...gaps.filter(([, r]) => r).map(([g]) => g))),
    longest_frame_gap_ms: Math.round(Math.max(...gaps.map(([g]) => g))),
    frames: gaps.length,
  }));
} finally {
  await browser.close();
  await server.close();
  rmSync(profile, { recursive: true, force: true });
}
