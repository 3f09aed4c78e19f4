// Benchmark of the whole pipeline, natively and as wasm in node, on the same input: the
// grid cube of fixtures.mjs (n = 91: 99,372 triangles) to 10,000 quads; the wasm in one
// instance (one thread), a second run in that instance, then through the package with the
// network in 2 worker threads
// (`options.workers`, as the page runs it; natively the CLI uses 2 threads as well). Needs
// `web/build.sh` (release) and `cargo build --release -p topgen`.
// Usage: node tests/bench-node.mjs [n] [faces]   -> one line per run, then the ratios.
import { execFileSync } from "node:child_process";
import { mkdtempSync, writeFileSync, existsSync } from "node:fs";
import { readFile } from "node:fs/promises";
import { tmpdir } from "node:os";
import { join } from "node:path";
import init, { remesh } from "../web/pkg/topgen.js";
import { remesh as remeshWithWorkers } from "../web/pkg/index.js";
import { gridCubeGlb } from "./fixtures.mjs";

const n = Number(process.argv[2] ?? 91);
const faces = Number(process.argv[3] ?? 10000);
const glb = gridCubeGlb(n);
const stageTimes = (report) =>
  report.stages.filter((s) => s.status === "ran").map((s) => `${s.name} ${s.ms.toFixed(0)}`).join(", ");
const summary = (report) =>
  `F ${report.quality.faces} I ${report.quality.irregular} corrupted ${report.quality.corrupted}`;

const native = new URL("../target/release/topgen", import.meta.url).pathname;
let nativeMs = null;
if (existsSync(native)) {
  const file = join(mkdtempSync(join(tmpdir(), "topgen-bench-")), "cube.glb");
  writeFileSync(file, glb);
  const t0 = performance.now();
  const out = execFileSync(native, ["remesh", file, "--faces", String(faces), "--json"], { encoding: "utf8" });
  nativeMs = performance.now() - t0;
  const report = JSON.parse(out);
  console.log(`native: ${report.input.triangles} triangles -> ${summary(report)} in ${nativeMs.toFixed(0)} ms (${stageTimes(report)})`);
} else {
  console.log(`native: ${native} not built (cargo build --release -p topgen)`);
}

await init({ module_or_path: await readFile(new URL("../web/pkg/topgen_bg.wasm", import.meta.url)) });
const t0 = performance.now();
const r = remesh(glb, "cube.glb", undefined, { targetFaces: faces });
const wasmMs = performance.now() - t0;
console.log(`wasm (node ${process.version}): ${r.report.input.triangles} triangles -> ${summary(r.report)} in ${wasmMs.toFixed(0)} ms (${stageTimes(r.report)})`);
if (nativeMs !== null) console.log(`wasm / native: ${(wasmMs / nativeMs).toFixed(2)}x`);

// The same again in the same instance: V8 runs a wasm function in its baseline code until
// it has been hot for a while and never swaps the code of a call already running, so the
// first run's long single calls (the field's factorisation, the proxy's collapses) stay in
// the baseline code; a second run (an edit, a new target) finds them optimised.
const t2 = performance.now();
const again = remesh(glb, "cube.glb", undefined, { targetFaces: faces });
const againMs = performance.now() - t2;
console.log(`wasm, a second run in the same instance: ${summary(again.report)} in ${againMs.toFixed(0)} ms (${stageTimes(again.report)})`);
if (nativeMs !== null) console.log(`second run / native: ${(againMs / nativeMs).toFixed(2)}x`);

const t1 = performance.now();
const w = await remeshWithWorkers(glb, { name: "cube.glb", targetFaces: faces, backend: "cpu", workers: 2 });
const workersMs = performance.now() - t1;
console.log(`wasm, network in 2 workers: ${w.report.input.triangles} triangles -> ${summary(w.report)} in ${workersMs.toFixed(0)} ms (${stageTimes(w.report)}, model given ${w.report.stages.find((st) => st.name === "model")?.ms.toFixed(0)})`);
if (nativeMs !== null) console.log(`wasm in 2 workers / native: ${(workersMs / nativeMs).toFixed(2)}x`);
