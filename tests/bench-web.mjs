// Benchmark of the page in headless Chromium, CPU path: a ~100K-triangle glTF (the grid
// cube of fixtures.mjs as a GLB, n = 91: 99,372 triangles) dropped on the page as a user's
// drag and drop, until the quad OBJ is downloaded; and how responsive the page stays
// meanwhile: the longest gap between animation frames on the main thread and the long
// tasks (over 50 ms) the browser reports, while the worker runs the pipeline and over the
// whole drop-to-download span (which includes building the three.js geometry of the
// result and its first draw, on software GL when headless). Needs web/build.sh to have
// run (release for meaningful numbers).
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
  const context = await browser.newContext({ acceptDownloads: true, viewport: { width: 1200, height: 800 } });
  const page = await context.newPage();
  const glb = gridCubeGlb(n);
  // The file reaches the page before the clock starts, as a file on the user's disk would.
  await page.route("**/bench-input.glb", (route) => route.fulfill({ body: Buffer.from(glb), contentType: "model/gltf-binary" }));
  await page.goto(`${server.url}/index.html`);
  await page.waitForFunction(() => document.querySelector('[data-testid="status"]').textContent === "done");
  await page.evaluate(async () => {
    const bytes = await (await fetch("/bench-input.glb")).arrayBuffer();
    window.benchFile = new File([bytes], "big.glb", { type: "model/gltf-binary" });
    window.benchLongTasks = [];
    new PerformanceObserver((list) => {
      for (const e of list.getEntries()) window.benchLongTasks.push([e.startTime, e.duration]);
    }).observe({ type: "longtask" });
  });

  const started = Date.now();
  await page.evaluate(() => {
    window.benchGaps = [];
    window.benchStart = performance.now();
    let last = performance.now();
    const tick = (t) => {
      const running = document.querySelector('[data-testid="status"]').textContent.startsWith("running");
      window.benchGaps.push([t - last, running]);
      last = t;
      window.benchFrame = requestAnimationFrame(tick);
    };
    window.benchFrame = requestAnimationFrame(tick);
    const transfer = new DataTransfer();
    transfer.items.add(window.benchFile);
    const target = document.getElementById("view");
    for (const type of ["dragenter", "dragover", "drop"]) {
      target.dispatchEvent(new DragEvent(type, { dataTransfer: transfer, bubbles: true, cancelable: true }));
    }
  });
  await page.waitForFunction(() => {
    const s = document.querySelector('[data-testid="status"]').textContent;
    return s === "done" || s.startsWith("error");
  }, null, { timeout: 600_000, polling: 100 });
  const doneMs = Date.now() - started;
  const [download] = await Promise.all([page.waitForEvent("download"), page.getByTestId("download-obj").click()]);
  await download.path();
  const downloadMs = Date.now() - started;
  const { gaps, longTasks } = await page.evaluate(() => {
    cancelAnimationFrame(window.benchFrame);
    const since = window.benchLongTasks.filter(([t]) => t >= window.benchStart);
    return { gaps: window.benchGaps, longTasks: since.map(([t, d]) => [t - window.benchStart, d]) };
  });
  const s = parseStats(await page.getByTestId("stats").textContent());
  const max = (xs) => Math.round(Math.max(0, ...xs));
  console.log(JSON.stringify({
    status: await page.getByTestId("status").textContent(),
    triangles: Number(s.triangles),
    quad_faces: Number(s.quad_faces),
    file_bytes: glb.length,
    backend: s.backend,
    drop_to_done_ms: doneMs,
    drop_to_download_ms: downloadMs,
    page_total_ms: Number(s.total_ms),
    stages: Object.fromEntries(Object.entries(s).filter(([k]) => k.startsWith("stage."))),
    longest_frame_gap_while_running_ms: max(gaps.filter(([, r]) => r).map(([g]) => g)),
    longest_frame_gap_ms: max(gaps.map(([g]) => g)),
    frames: gaps.length,
    long_tasks: longTasks.length,
    longest_task_ms: max(longTasks.map(([, d]) => d)),
    long_tasks_total_ms: Math.round(longTasks.reduce((sum, [, d]) => sum + d, 0)),
    // Each long task as [start after the drop, duration] in ms, to place it against drop_to_done_ms.
    long_tasks_at_ms: longTasks.map(([t, d]) => [Math.round(t), Math.round(d)]),
  }));
} finally {
  await browser.close();
  await server.close();
  rmSync(profile, { recursive: true, force: true });
}
