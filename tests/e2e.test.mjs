// End-to-end test of the page in Debian's headless Chromium (playwright-core, no browser
// download), against the repository root served on 127.0.0.1 by a server started here.
// Needs web/build.sh to have run. Screenshots go to $TOPGEN_SCREENSHOTS (default
// tests/screenshots/). $TOPGEN_TEST_WEIGHTS names a weight file (tests/run-web-tests.sh
// writes seeded tiny() weights) for the tests of the network on WebGPU and the CPU.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { readFile } from "node:fs/promises";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";
import { serve } from "./static-server.mjs";
import { gridCubeGlb, gridCubeGltf } from "./fixtures.mjs";
import { parseStats } from "../web/stats.js";
import * as api from "../web/pkg/index.js";

const root = fileURLToPath(new URL("..", import.meta.url));
const shots = process.env.TOPGEN_SCREENSHOTS ?? join(root, "tests", "screenshots");
const CHROMIUM = process.env.CHROMIUM ?? "/usr/bin/chromium";

let server;
let browser;
let page;
let profile;
const pageErrors = [];
/** Every URL the page requested: the page must work offline (no CDN). */
const requested = [];

before(async () => {
  mkdirSync(shots, { recursive: true });
  server = await serve(root);
  profile = mkdtempSync(join(tmpdir(), "topgen-chromium-"));
  browser = await chromium.launch({
    executablePath: CHROMIUM,
    ignoreDefaultArgs: true,
    args: [
      "--headless=new",
      "--no-sandbox",
      "--disable-gpu-sandbox",
      "--no-first-run",
      "--disable-background-networking",
      "--disable-component-update",
      "--disable-sync",
      "--disable-quic",
      // WebGPU without a GPU: a software (SwiftShader) adapter, so both backends run here.
      "--enable-unsafe-webgpu",
      `--user-data-dir=${profile}`,
      "--remote-debugging-pipe",
      "about:blank",
    ],
  });
  const context = await browser.newContext({ acceptDownloads: true, viewport: { width: 1200, height: 800 } });
  page = await context.newPage();
  page.on("pageerror", (e) => pageErrors.push(e.message));
  page.on("request", (r) => requested.push(r.url()));
  page.on("console", (m) => m.type() === "error" && pageErrors.push(m.text()));
  await page.goto(`${server.url}/index.html`);
});

after(async () => {
  await browser?.close();
  await server?.close();
  if (profile) rmSync(profile, { recursive: true, force: true });
});

const byId = (id) => page.getByTestId(id);

/** Waits until the status is `done` or an error, and returns it. */
async function settled() {
  await page.waitForFunction(
    () => {
      const s = document.querySelector('[data-testid="status"]').textContent;
      return s === "done" || s.startsWith("error");
    },
    null,
    { timeout: 60_000 },
  );
  return byId("status").textContent();
}

const stats = async () => parseStats(await byId("stats").textContent());

/** Counts canvas pixels: those that differ from the background, those of the
 * structure-line colour (#ff7a1a in web/viewer.js), the cross-field's (#52e0c4) and the
 * valence-3 singularities' (#ff3355), as fractions of all pixels. */
async function pixels() {
  return page.evaluate(async () => {
    // The viewer draws on demand: let the frame after the result happen first.
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
    const src = document.getElementById("canvas");
    const c = document.createElement("canvas");
    [c.width, c.height] = [src.width, src.height];
    const g = c.getContext("2d");
    g.drawImage(src, 0, 0);
    const { data } = g.getImageData(0, 0, c.width, c.height);
    const [r0, g0, b0] = [data[0], data[1], data[2]];
    let [drawn, line, field, singular] = [0, 0, 0, 0];
    for (let i = 0; i < data.length; i += 4) {
      const [r, g, b] = [data[i], data[i + 1], data[i + 2]];
      if (Math.abs(r - r0) + Math.abs(g - g0) + Math.abs(b - b0) > 30) drawn++;
      if (r > 200 && g > 80 && g < 160 && b < 80) line++;
      if (r < 150 && g > 170 && b > 140 && g - r > 60) field++;
      if (r > 220 && g < 80 && b > 60 && b < 130) singular++;
    }
    const total = data.length / 4;
    return { drawn: drawn / total, line: line / total, field: field / total, singular: singular / total };
  });
}

test("the sample is shown at start, on the cpu backend", async () => {
  assert.equal(await settled(), "done");
  assert.equal(await byId("backend").textContent(), "cpu");
  const s = await stats();
  assert.equal(s.components, "1");
  assert.equal(s["stage.import"].startsWith("ran"), true);
  await page.screenshot({ path: join(shots, "sample.png") });
  const { drawn, line } = await pixels();
  assert.ok(drawn > 0.05, "the sample mesh covers part of the canvas");
  if (Number(s.structure_lines) > 0) {
    assert.ok(line > 0.0005, `structure lines drawn (${line} of the pixels have their colour)`);
    const [download] = await Promise.all([page.waitForEvent("download"), byId("download-lines").click()]);
    const text = await readFile(await download.path(), "utf8");
    const polylines = text.split("\n").filter((l) => l.startsWith("l "));
    assert.equal(polylines.length, Number(s.structure_lines), "the lines download has every polyline");
  } else {
    console.log("no structure lines in this build (stage.lines=%s): overlay pixel check skipped", s["stage.lines"]);
  }
});

test("the page loads only files from its own server (works offline, no CDN)", () => {
  const outside = requested.filter((url) => !url.startsWith(server.url) && !url.startsWith("blob:") && !url.startsWith("data:"));
  assert.deepEqual(outside, []);
  for (const file of ["/web/pkg/topgen_bg.wasm", "/web/vendor/three/three.core.js", "/web/worker.js"]) {
    assert.ok(requested.includes(server.url + file), `${file} was loaded`);
  }
});

test("the backend indicator says what ran; the switch is on exactly in builds with the network", async () => {
  const s = await stats();
  assert.equal(await byId("backend").textContent(), s.backend);
  if (s["stage.model"] !== "ran") assert.equal(s.backend, "cpu");
  await api.load();
  const hasNetwork = api.optionNames().includes("backend");
  assert.equal(await byId("backend-select").isDisabled(), !hasNetwork);
});

/**
 * The network ran: in the page's worker (`ran`, one worker), or on the CPU in several
 * workers whose prediction the run was given (`given`).
 */
function assertNetworkRan(s) {
  const workers = Number(s["model.workers"]);
  assert.match(s["stage.model"], workers > 1 ? /^given \d/ : /^ran \d/, `stage.model=${s["stage.model"]} with ${workers} workers`);
}

test("the built-in network ran at start; switched off, the classical path runs", async () => {
  const s = await stats();
  assert.equal(s.path, "learned", "the build's trained weights are the default");
  assertNetworkRan(s);
  await byId("classical-input").check();
  await byId("run").click();
  assert.equal(await settled(), "done");
  const off = await stats();
  assert.equal(off.path, "classical");
  assert.match(await page.locator("#threshold-hint").textContent(), /classical path/);
});

test("the crease angle changes the structure lines and the result (classical path)", async () => {
  const before = await stats();
  assert.equal(before.path, "classical");
  await byId("crease-angle").fill("100");
  await byId("run").click();
  assert.equal(await settled(), "done");
  const after = await stats();
  assert.equal(after["lines.sharp_edges"], "0", "the sample's creases are 90 degrees: none is sharp at 100");
  assert.equal(after.structure_lines, "0");
  assert.ok(Number(before["lines.sharp_edges"]) > 0 && Number(before.structure_lines) > 0);
  await byId("crease-angle").fill("30");
  await byId("run").click();
  assert.equal(await settled(), "done");
  const back = await stats();
  for (const key of ["lines.line_edges", "structure_lines", "V", "F", "I", "field.singularities"]) {
    assert.equal(back[key], before[key], `${key} is the same at 30 degrees again`);
  }
});

test("the line threshold reaches the pipeline: out of range is a readable error, then it runs again", async () => {
  await byId("line-threshold").fill("1");
  await byId("run").click();
  assert.match(await settled(), /^error: .*lineThreshold must be a probability/);
  await byId("line-threshold").fill("0.5");
  await byId("classical-input").uncheck();
  await byId("run").click();
  assert.equal(await settled(), "done");
  const s = await stats();
  assert.equal(s.path, "learned");
  assert.equal(await page.locator("#threshold-hint").textContent(), "");
});

test("the cross-field toggle draws crosses over the sample", async () => {
  const s = await stats();
  assert.equal(s["stage.field"].startsWith("ran"), true);
  const { field: before, singular } = await pixels();
  assert.ok(Number(s["field.singularities"]) > 0, "the sample's corners are singular");
  assert.ok(singular > 0.0001, `singularity dots drawn (${singular} of the pixels have the valence-3 colour)`);
  await byId("view-field").check();
  const after = (await pixels()).field;
  await page.screenshot({ path: join(shots, "sample-field.png") });
  assert.ok(after > before + 0.002, `cross pixels: ${before} before the toggle, ${after} after`);
  // The crosses are drawn over the quad mesh, not hidden under it.
  await page.locator("#view-quads").uncheck();
  const withoutQuads = (await pixels()).field;
  await page.locator("#view-quads").check();
  assert.ok(after > 0.8 * withoutQuads, `cross pixels: ${after} over the quads, ${withoutQuads} without them`);
  await byId("view-field").uncheck();
  assert.ok((await pixels()).field < after / 2, "the toggle hides the crosses again");
});

test("a click on an edge toggles it as a structure line, undo restores it", async () => {
  const lineEdges = async () => Number((await stats())["lines.line_edges"]);
  const original = await lineEdges();
  await byId("edit-lines").check();
  const box = await page.locator("#canvas").boundingBox();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
  assert.equal(await settled(), "done");
  const edited = await lineEdges();
  assert.equal(Math.abs(edited - original), 1, `line edges ${original} -> ${edited}`);
  const s = await stats();
  assert.equal(s.edits, "1");
  assert.equal(s["stage.import"], "skipped", "the edit re-runs from the field on, without re-importing");
  assert.match(await page.locator("#edit-hint").textContent(), /^(added|removed) edge \d+-\d+$/);
  await page.screenshot({ path: join(shots, "sample-edited.png") });
  await byId("undo").click();
  assert.equal(await settled(), "done");
  assert.equal(await lineEdges(), original);
  assert.equal((await stats()).edits, "0");
  assert.equal(await byId("undo").isDisabled(), true);
  await byId("edit-lines").uncheck();
});

/** Drags the mouse from (x0, y0) to (x1, y1) in canvas fractions, with `modifiers` held. */
async function drag([x0, y0], [x1, y1], modifiers = []) {
  const box = await page.locator("#canvas").boundingBox();
  const at = (fx, fy) => [box.x + fx * box.width, box.y + fy * box.height];
  for (const key of modifiers) await page.keyboard.down(key);
  await page.mouse.move(...at(x0, y0));
  await page.mouse.down();
  await page.mouse.move(...at(x1, y1), { steps: 12 });
  await page.mouse.up();
  for (const key of modifiers) await page.keyboard.up(key);
}

test("a stroke adds lines along its path; Run keeps the edit, also with a new crease angle", async () => {
  const lineEdges = async () => Number((await stats())["lines.line_edges"]);
  // On the classical path the crease angle alone chooses the automatic lines.
  await byId("classical-input").check();
  await byId("run").click();
  assert.equal(await settled(), "done");
  const original = await lineEdges();
  await byId("edit-lines").check();
  // Across the top face of the bracket's lower block (the sample's start view).
  await drag([0.48, 0.59], [0.66, 0.62]);
  assert.equal(await settled(), "done");
  const edited = await lineEdges();
  const hint = await page.locator("#edit-hint").textContent();
  const added = Number(hint.match(/^stroke: added (\d+) edges$/)?.[1]);
  assert.ok(added >= 3, `a stroke over ~200 px adds a chain of edges (${hint})`);
  assert.equal(edited, original + added);
  let s = await stats();
  assert.equal(s.edits, "1");
  assert.equal(s.edited_lines, "true");
  assert.equal(s["stage.import"], "skipped");
  assert.equal(s.format, "obj", "a re-run reports the format of the file it came from");
  await page.screenshot({ path: join(shots, "sample-stroke.png") });

  await byId("run").click();
  assert.equal(await settled(), "done");
  assert.equal(await lineEdges(), edited, "Run keeps the edited lines");
  assert.equal((await stats())["stage.import"], "skipped", "same crease angle: from the field on");

  await byId("crease-angle").fill("100");
  await byId("run").click();
  assert.equal(await settled(), "done");
  s = await stats();
  assert.equal(s["stage.import"], "skipped");
  assert.equal(Number(s["lines.line_edges"]), added, "no sharp edges at 100 degrees: only the stroke's lines are left");
  assert.equal(s.edited_lines, "true");

  // A stroke with Shift removes the lines again.
  await drag([0.48, 0.59], [0.66, 0.62], ["Shift"]);
  assert.equal(await settled(), "done");
  assert.match(await page.locator("#edit-hint").textContent(), /^stroke: removed \d+ edges$/);
  assert.ok((await lineEdges()) < added);

  await byId("undo").click();
  assert.equal(await settled(), "done");
  assert.equal(await lineEdges(), added);
  await byId("edit-lines").uncheck();
  await byId("crease-angle").fill("30");
  await page.locator("#sample").click();
  assert.equal(await settled(), "done");
  assert.equal(await lineEdges(), original, "Sample starts over with the automatic lines");
  assert.equal((await stats()).edits, "0");
  await byId("classical-input").uncheck();
});

test("a GLB set on the file input is imported and shown", async () => {
  const n = 6;
  await byId("faces-input").fill("800");
  await byId("file-input").setInputFiles({ name: "cube.glb", mimeType: "model/gltf-binary", buffer: Buffer.from(gridCubeGlb(n)) });
  assert.equal(await settled(), "done");
  const s = await stats();
  assert.equal(s.format, "glb");
  assert.equal(s.triangles, String(12 * n * n));
  assert.equal(s.vertices, String(6 * n * n + 2));
  assert.equal(s.boundary_edges, "0");
  assert.equal(s.backend, "cpu");
  await page.screenshot({ path: join(shots, "cube.png") });
  assert.ok((await pixels()).drawn > 0.05, "the cube covers part of the canvas");

  assert.equal(s.corrupted, "false");
  assert.equal(s.quad_fraction, "1");
  const [download] = await Promise.all([page.waitForEvent("download"), byId("download-obj").click()]);
  const obj = await readFile(await download.path(), "utf8");
  const faces = obj.split("\n").filter((l) => l.startsWith("f "));
  assert.equal(faces.length, Number(s.quad_faces));
  assert.ok(faces.every((f) => f.trim().split(/\s+/).length === 5), "every face is a quad");
  assert.ok(faces.length >= 400 && faces.length <= 1600, `${faces.length} faces for a target of 800`);
  console.log("downloaded OBJ: %d faces, all quads", faces.length);
});

/** Drops files (name -> bytes) on the page as a user's drag and drop would. */
async function drop(files) {
  const payload = Object.entries(files).map(([name, bytes]) => [name, [...bytes]]);
  await page.evaluate((entries) => {
    const transfer = new DataTransfer();
    for (const [name, bytes] of entries) transfer.items.add(new File([new Uint8Array(bytes)], name));
    const target = document.getElementById("view");
    for (const type of ["dragenter", "dragover", "drop"]) {
      target.dispatchEvent(new DragEvent(type, { dataTransfer: transfer, bubbles: true, cancelable: true }));
    }
  }, payload);
}

test("a .gltf dropped together with its .bin is imported", async () => {
  const n = 4;
  const { json, bin } = gridCubeGltf(n, "cube.bin");
  await drop({ "cube.bin": bin, "cube.gltf": new TextEncoder().encode(JSON.stringify(json)) });
  assert.equal(await settled(), "done");
  const s = await stats();
  assert.equal(s.format, "gltf");
  assert.equal(s.vertices, String(6 * n * n + 2));
  assert.equal(await page.locator("#drop-overlay").isVisible(), false);

  await drop({ "cube.gltf": new TextEncoder().encode(JSON.stringify(json)) });
  assert.match(await settled(), /^error: cannot import: cube\.gltf: .*cube\.bin/);
});

test("a malformed file shows an error and the page stays usable", async () => {
  await byId("file-input").setInputFiles({ name: "broken.glb", mimeType: "model/gltf-binary", buffer: Buffer.from("glTF\x02\0\0\0garbage") });
  const status = await settled();
  assert.match(status, /^error: cannot import: broken\.glb/);
  assert.equal(await page.locator("#message").isVisible(), true);

  await byId("file-input").setInputFiles({ name: "notes.txt", mimeType: "text/plain", buffer: Buffer.from("hello") });
  assert.match(await settled(), /^error: no mesh among the files/);

  await byId("file-input").setInputFiles({ name: "cube.glb", mimeType: "model/gltf-binary", buffer: Buffer.from(gridCubeGlb(3)) });
  assert.equal(await settled(), "done");
  assert.equal((await stats()).triangles, "108");
  assert.equal(await page.locator("#message").isVisible(), false);
});

test("cancel stops a long run, a new worker takes over and the page stays usable", async () => {
  const big = gridCubeGlb(220); // 580,800 triangles: long enough to cancel mid-run
  await byId("file-input").setInputFiles({ name: "big.glb", mimeType: "model/gltf-binary", buffer: Buffer.from(big) });
  await page.waitForFunction(() => document.querySelector('[data-testid="status"]').textContent.startsWith("running"));
  await page.locator("#cancel").click();
  await page.waitForFunction(() => !document.querySelector('[data-testid="status"]').textContent.startsWith("running"));
  assert.equal(await byId("status").textContent(), "cancelled");
  assert.equal(await byId("run").isDisabled(), false);

  await byId("file-input").setInputFiles({ name: "cube.glb", mimeType: "model/gltf-binary", buffer: Buffer.from(gridCubeGlb(2)) });
  assert.equal(await settled(), "done");
  const s = await stats();
  assert.equal(s.triangles, "48");
  // Exports work with the new worker: the page sends the arrays, the worker keeps nothing.
  const [download] = await Promise.all([page.waitForEvent("download"), byId("download-lines").click()]);
  const text = await readFile(await download.path(), "utf8");
  assert.equal(text.split("\n").filter((l) => l.startsWith("l ")).length, Number(s.structure_lines));
});

test("the page logged no errors", () => {
  assert.deepEqual(pageErrors, []);
});

test("a worker whose wasm instance dies is replaced and the user told", async () => {
  const fresh = await browser.newPage();
  // The first worker script answers every request as a dead instance does; the worker
  // started in its place is the real one.
  let served = 0;
  await fresh.route("**/web/worker.js", (route) => {
    if (served++ > 0) return route.continue();
    return route.fulfill({
      contentType: "text/javascript",
      body: `self.postMessage({ type: "ready", optionNames: ["targetFaces", "sharpAngleDeg"] });
        self.onmessage = ({ data }) => self.postMessage({ id: data.id, type: "crashed", message: "RuntimeError: unreachable" });`,
    });
  });
  await fresh.goto(`${server.url}/index.html`);
  const status = () => fresh.getByTestId("status").textContent();
  await fresh.waitForFunction(() => document.querySelector('[data-testid="status"]').textContent.startsWith("error"));
  assert.match(await status(), /^error: the wasm instance died \(RuntimeError: unreachable\); a new worker was started/);
  assert.match(await fresh.locator("#message").textContent(), /a new worker was started/);
  await fresh.getByTestId("run").click();
  await fresh.waitForFunction(() => document.querySelector('[data-testid="status"]').textContent === "done");
  assert.equal(served, 2);
  await fresh.close();
});

test("a page whose wasm cannot load says so instead of hanging", async () => {
  const broken = await browser.newPage();
  await broken.route("**/topgen_bg.wasm", (route) => route.fulfill({ status: 404, body: "gone" }));
  await broken.goto(`${server.url}/index.html`);
  await broken.waitForFunction(() => document.querySelector('[data-testid="status"]').textContent.startsWith("error"));
  assert.match(await broken.getByTestId("status").textContent(), /^error: cannot load the wasm module/);
  await broken.close();
});

const weightsPath = process.env.TOPGEN_TEST_WEIGHTS;
const noWeights = weightsPath ? false : "TOPGEN_TEST_WEIGHTS is not set (tests/run-web-tests.sh sets it)";

/** A fresh page of the app with the test weights served at /test.topgenw. */
async function networkPage() {
  const p = await browser.newPage();
  const body = await readFile(weightsPath);
  await p.route("**/test.topgenw", (route) => route.fulfill({ body, contentType: "application/octet-stream" }));
  await p.goto(`${server.url}/index.html`);
  await p.waitForFunction(() => document.querySelector('[data-testid="status"]').textContent === "done");
  return p;
}

test("the network gives the same prediction on WebGPU and on the CPU in the browser", { skip: noWeights }, async () => {
  const p = await networkPage();
  const r = await p.evaluate(async () => {
    const adapter = await navigator.gpu?.requestAdapter();
    const api = await import("/web/pkg/index.js");
    await api.load();
    const weights = new Uint8Array(await (await fetch("/test.topgenw")).arrayBuffer());
    const s = api.sample();
    const { input } = await api.remesh(s.bytes, { name: s.name, targetFaces: 300 });
    const cpu = await api.predict(input, { weights, backend: "cpu" });
    const out = { adapter: Boolean(adapter), edges: cpu.edgeProbabilities.length, cpu: cpu.model.backend };
    if (!adapter) return out;
    const gpu = await api.predict(input, { weights, backend: "webgpu" });
    const diff = (a, b) => a.reduce((m, x, i) => Math.max(m, Math.abs(x - b[i])), 0);
    return {
      ...out,
      gpu: gpu.model.backend,
      probabilities: diff(cpu.edgeProbabilities, gpu.edgeProbabilities),
      field: diff(cpu.faceField, gpu.faceField),
    };
  });
  await p.close();
  assert.equal(r.cpu, "cpu");
  assert.ok(r.edges > 0);
  // Chromium's --enable-unsafe-webgpu gives a software adapter (TOOLCHAIN.md).
  assert.ok(r.adapter, "headless Chromium with --enable-unsafe-webgpu has a WebGPU adapter");
  assert.equal(r.gpu, "wgpu");
  console.log(`webgpu vs cpu in Chromium: max abs diff ${r.probabilities.toExponential(2)} (edge probabilities), ${r.field.toExponential(2)} (face field)`);
  assert.ok(r.probabilities < 1e-3 && r.field < 1e-3, JSON.stringify(r));
});

test("a dropped .topgenw gives the page's runs the network, on WebGPU or the CPU as switched", { skip: noWeights }, async () => {
  const p = await networkPage();
  const settledOn = async () => {
    await p.waitForFunction(() => {
      const s = document.querySelector('[data-testid="status"]').textContent;
      return s === "done" || s.startsWith("error");
    }, null, { timeout: 300_000 });
    return { status: await p.getByTestId("status").textContent(), stats: parseStats(await p.getByTestId("stats").textContent()) };
  };
  const weights = await readFile(weightsPath);
  // Random weights mark scattered edges as lines: few quads and a high threshold keep the
  // remesh short (SwiftShader's first WebGPU run alone takes about a minute here).
  await p.getByTestId("faces-input").fill("300");
  await p.getByTestId("line-threshold").fill("0.95");
  for (const [choice, expected] of [["webgpu", "webgpu"], ["cpu", "cpu"]]) {
    await p.getByTestId("backend-select").selectOption(choice);
    if (choice === "webgpu") {
      await p.getByTestId("file-input").setInputFiles({ name: "tiny.topgenw", mimeType: "application/octet-stream", buffer: weights });
    } else {
      await p.getByTestId("run").click();
    }
    const { status, stats: s } = await settledOn();
    assert.equal(status, "done");
    assert.equal(s.path, "learned");
    assertNetworkRan(s);
    // The sample is under the package's 20,000 triangles from which the page splits the
    // network over workers (the node test covers the split).
    if (choice === "cpu") assert.equal(Number(s["model.workers"]), 1);
    assert.equal(await p.getByTestId("backend").textContent(), expected);
    assert.equal(await p.locator("#threshold-hint").textContent(), "");
  }
  assert.match(await p.locator("#file-name").textContent(), /network weights tiny\.topgenw/);
  await p.close();
});
