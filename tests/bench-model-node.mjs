// Inference time of the TopGen network (small(), seeded random weights) as wasm on the CPU
// in node against native, on the same meshes and weights: the grid cubes of fixtures.mjs
// with n = 29 (10,092 triangles) and n = 91 (99,372). Prints report.model.inference_ms
// (encoder + decoder + readback) of each run, then the wasm / native ratio; then the same
// network decoded in worker threads (the package's predictInWorkers: one wasm instance per
// core, each running sampling, queries, the encoder and its share of the decoder; the
// time is the wall time of all of it, the workers' start included) and its ratio.
// TOPGEN_WORKERS sets the worker count (default: the machine's cores).
// Needs web/build.sh (release), a weight file and, for the native column,
// `cargo build --release -p topgen --features model` (or wgpu):
//   cargo run --release -p topgen --features model --example bench_model -- --write-weights /tmp/small.topgenw
//   node tests/bench-model-node.mjs /tmp/small.topgenw [n ...]
import { execFileSync } from "node:child_process";
import { mkdtempSync, writeFileSync, existsSync } from "node:fs";
import { readFile } from "node:fs/promises";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { availableParallelism } from "node:os";
import init, { remesh } from "../web/pkg/topgen.js";
import * as api from "../web/pkg/index.js";
import { gridCubeGlb } from "./fixtures.mjs";

const [weightsPath, ...sizes] = process.argv.slice(2);
if (!weightsPath) {
  console.error("usage: node tests/bench-model-node.mjs WEIGHTS [n ...]");
  process.exit(2);
}
const weights = new Uint8Array(await readFile(weightsPath));
const ns = sizes.length ? sizes.map(Number) : [29, 91];
const native = new URL("../target/release/topgen", import.meta.url).pathname;
const workers = Number(process.env.TOPGEN_WORKERS ?? availableParallelism());
await init({ module_or_path: await readFile(new URL("../web/pkg/topgen_bg.wasm", import.meta.url)) });

// One small warm-up run, as the native side's process start is not counted either.
remesh(gridCubeGlb(4), "cube.glb", undefined, { weights, backend: "cpu", targetFaces: 100 });
for (const n of ns) {
  const glb = gridCubeGlb(n);
  let nativeMs = null;
  if (existsSync(native)) {
    const file = join(mkdtempSync(join(tmpdir(), "topgen-bench-")), "cube.glb");
    writeFileSync(file, glb);
    const args = ["remesh", file, "--faces", "2000", "--weights", weightsPath, "--backend", "cpu", "--json"];
    const report = JSON.parse(execFileSync(native, args, { encoding: "utf8", maxBuffer: 1 << 28 }));
    nativeMs = report.model.inference_ms;
    console.log(`native cpu: ${report.input.triangles} triangles: inference ${nativeMs.toFixed(0)} ms`);
  } else {
    console.log(`native: ${native} not built (cargo build --release -p topgen --features model)`);
  }
  const r = remesh(glb, "cube.glb", undefined, { weights, backend: "cpu", targetFaces: 2000 });
  const wasmMs = r.report.model.inference_ms;
  console.log(`wasm cpu (node ${process.version}): ${r.report.input.triangles} triangles: inference ${wasmMs.toFixed(0)} ms`);
  if (nativeMs !== null) console.log(`  wasm / native: ${(wasmMs / nativeMs).toFixed(2)}x`);
  await api.load();
  const mesh = api.importMesh(glb, "cube.glb");
  const shared = await api.predictInWorkers(mesh, { weights, backend: "cpu" }, workers);
  const sharedMs = shared.model.inference_ms;
  console.log(`wasm cpu in ${workers} worker threads: inference ${sharedMs.toFixed(0)} ms (wall, workers' start included)`);
  if (nativeMs !== null) console.log(`  wasm in ${workers} workers / native: ${(sharedMs / nativeMs).toFixed(2)}x`);
}
