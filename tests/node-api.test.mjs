// The wasm package as a JS user sees it (node:test): the same web/pkg build the page
// loads, initialised from bytes. Import from bytes, errors as exceptions with the Rust
// message, the sample, the exporters.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFile } from "node:fs/promises";
import init, { remesh, remeshWithLines, sample, exportObj, exportGlb, exportLinesObj } from "../web/pkg/topgen.js";
import * as api from "../web/pkg/index.js";
import { gridCubeGlb } from "./fixtures.mjs";

await init({ module_or_path: await readFile(new URL("../web/pkg/topgen_bg.wasm", import.meta.url)) });

test("a GLB with split seams is welded into one closed cube", () => {
  const n = 6;
  const r = remesh(gridCubeGlb(n), "cube.glb", undefined, { targetFaces: 500 });
  assert.equal(r.report.input.format, "glb");
  assert.equal(r.report.input.triangles, 12 * n * n);
  assert.equal(r.report.input.vertices, 6 * n * n + 2);
  assert.equal(r.report.input.components, 1);
  assert.equal(r.report.input.boundary_edges, 0);
  assert.ok(r.input.positions instanceof Float32Array);
  assert.equal(r.input.positions.length, 3 * r.report.input.vertices);
  assert.equal(r.input.indices.length, 3 * r.report.input.triangles);
  // The parent node's translation is applied: x spans [-0.5, 1.5].
  const xs = r.input.positions.filter((_, i) => i % 3 === 0);
  assert.deepEqual([Math.min(...xs), Math.max(...xs)], [-0.5, 1.5]);
  assert.ok(r.report.warnings.some((w) => w.code === "welded_vertices"));
  assert.equal(r.report.stages[0].name, "import");
  assert.equal(r.report.stages[0].status, "ran");
  assert.equal(r.report.output_faces, r.quads.faceOffsets.length - 1);
});

test("bad bytes and bad options throw Errors with the Rust message", () => {
  assert.throws(() => remesh(new Uint8Array(), "empty.obj"), {
    name: "Error",
    message: "cannot import: empty.obj: the file is empty",
  });
  assert.throws(() => remesh(gridCubeGlb().slice(0, 40), "cut.glb"), /^Error: cannot import: cut\.glb: /);
  assert.throws(() => remesh(gridCubeGlb(), "cube.glb", undefined, { targetFace: 3 }), /unknown field `targetFace`/);
  assert.throws(() => remesh(gridCubeGlb(), "cube.glb", "not files"), /sideFiles must be a Map or an object/);
  // The instance is still fine.
  assert.equal(remesh(gridCubeGlb(2), "cube.glb").report.input.triangles, 48);
});

test("progress is reported and returning false cancels", () => {
  const stages = [];
  remesh(gridCubeGlb(2), "cube.glb", undefined, undefined, (stage, fraction) => {
    stages.push(stage);
    assert.ok(fraction >= 0 && fraction <= 1);
  });
  assert.equal(stages[0], "import");
  assert.throws(() => remesh(gridCubeGlb(2), "cube.glb", undefined, undefined, () => false), /^Error: cancelled$/);
});

test("the embedded sample is a file the pipeline reads", () => {
  const s = sample();
  assert.match(s.name, /\.(obj|glb|gltf|stl)$/);
  const r = remesh(s.bytes, s.name);
  assert.equal(r.report.input.components, 1);
  assert.ok(r.report.lines.polylines > 0, "the sample has creases");
  assert.equal(r.lines.offsets.length, r.report.lines.polylines + 1);
});

test("the report has the shape topgen.d.ts declares", () => {
  // When this fails, update the Report interface in crate/src/wasm.rs (and web/stats.js).
  const r = remesh(gridCubeGlb(2), "cube.glb");
  assert.deepEqual(Object.keys(r.report), ["path", "input", "warnings", "lines", "field", "stages", "output_faces", "remesh", "quality", "model"]);
  assert.deepEqual(Object.keys(r.report.model), ["backend", "inference_ms", "workers", "proxy_triangles"]);
  assert.equal(r.report.model.proxy_triangles, null, "a small mesh is read as it is");
  assert.deepEqual(Object.keys(r.report.remesh), ["pieces", "retried_pieces", "fallback_pieces", "unlined_pieces", "field_tries"]);
  assert.equal(r.report.remesh.pieces, 1, "a grid cube is one manifold piece");
  assert.equal(r.report.remesh.fallback_pieces, 0);
  assert.ok(r.report.remesh.field_tries >= 1);
  assert.equal(r.report.quality.corrupted, false);
  assert.equal(r.report.quality.faces, r.quads.faceOffsets.length - 1);
  assert.deepEqual(Object.keys(r.report.field), ["singularities", "index_sum", "singular_vertices"]);
  assert.equal(r.report.field.index_sum, 2, "the sample is a sphere topologically");
  assert.deepEqual(Object.keys(r.report.input), [
    "format", "source_triangles", "vertices", "triangles", "edges", "boundary_edges", "non_manifold_edges", "components",
  ]);
  assert.deepEqual(Object.keys(r.report.lines), ["sharp_edges", "line_edges", "polylines", "junctions"]);
  for (const stage of r.report.stages) {
    assert.deepEqual(Object.keys(stage), ["name", "status", "ms"]);
    assert.ok(["ran", "skipped", "not_available", "given"].includes(stage.status));
  }
  assert.deepEqual(Object.keys(r.input), ["positions", "indices", "edges"]);
  assert.equal(r.input.edges.length, 2 * r.report.input.edges);
  assert.deepEqual(Object.keys(r.lines), ["positions", "offsets", "edgeMask"]);
  assert.ok(r.lines.edgeMask instanceof Uint8Array);
  assert.equal(r.lines.edgeMask.reduce((a, b) => a + b, 0), r.report.lines.line_edges);
  assert.deepEqual(Object.keys(r.field), ["positions", "offsets"]);
  assert.equal(r.field.positions.length, 3 * 4 * r.report.input.triangles, "a cross (two segments) per face");
  assert.equal(r.field.offsets.length, 2 * r.report.input.triangles + 1);
  for (const s of r.report.field.singular_vertices) assert.ok(s.vertex < r.report.input.vertices);
  assert.deepEqual(Object.keys(r.quads), ["positions", "faceOffsets", "faceIndices", "triangles", "edges"]);
});

test("exporters write quads, GLB and polylines", () => {
  const quad = {
    positions: new Float32Array([0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0]),
    faceOffsets: new Uint32Array([0, 4]),
    faceIndices: new Uint32Array([0, 1, 2, 3]),
  };
  const obj = new TextDecoder().decode(exportObj(quad));
  assert.match(obj, /^f 1 2 3 4$/m);
  const glb = exportGlb(quad);
  assert.equal(new TextDecoder().decode(glb.slice(0, 4)), "glTF");
  assert.equal(remesh(glb, "quad.glb").report.input.triangles, 2);
  const lines = { positions: quad.positions, offsets: new Uint32Array([0, 4]) };
  assert.match(new TextDecoder().decode(exportLinesObj(lines)), /^l 1 2 3 4$/m);
  assert.throws(() => exportObj({ ...quad, faceOffsets: new Uint32Array([1, 4]) }), /^Error: cannot export: faceOffsets/);
});

test("remeshWithLines keeps an edited line mask and skips the import", () => {
  const r = remesh(sample().bytes, "sample.obj");
  const mask = r.lines.edgeMask.slice();
  const e = mask.indexOf(0);
  mask[e] = 1;
  const stages = [];
  const edited = remeshWithLines(r.input, mask, { targetFaces: 500 }, (stage) => { stages.push(stage); });
  assert.deepEqual(edited.lines.edgeMask, mask);
  assert.equal(edited.report.lines.line_edges, r.report.lines.line_edges + 1);
  assert.equal(edited.report.input.format, null);
  assert.equal(edited.report.input.edges, r.report.input.edges);
  assert.equal(edited.report.stages.find((s) => s.name === "import").status, "skipped");
  assert.equal(edited.report.stages.find((s) => s.name === "field").status, "ran");
  assert.equal(stages.at(-1), "done");
  const back = remeshWithLines(edited.input, r.lines.edgeMask);
  assert.equal(back.report.lines.line_edges, r.report.lines.line_edges);
  assert.throws(() => remeshWithLines(r.input, mask.subarray(1)), /edge probabilities for/);
  assert.throws(() => remeshWithLines({ positions: r.input.positions, indices: new Uint32Array([0, 1]) }, mask), /multiple of 3/);
  assert.throws(() => remeshWithLines(r.input, mask, undefined, () => false), /^Error: cancelled$/);
});

test("the package's async API loads the module itself and runs in node", async () => {
  const s = api.sample();
  const r = await api.remesh(s.bytes, { name: s.name, targetFaces: 300 });
  assert.equal(r.report.input.components, 1);
  const mask = r.lines.edgeMask.slice();
  mask[mask.indexOf(1)] = 0;
  const edited = await api.remeshWithLines(r.input, mask, { targetFaces: 300 });
  assert.equal(edited.report.lines.line_edges, r.report.lines.line_edges - 1);
  await assert.rejects(api.remesh(new Uint8Array(), { name: "empty.obj" }), /the file is empty/);
  await assert.rejects(api.remesh(s.bytes, { targetFace: 3 }), /unknown field `targetFace`/);
});

test("optionNames lists the options remesh accepts", async () => {
  await api.load();
  const names = api.optionNames();
  assert.ok(names.includes("targetFaces") && names.includes("sharpAngleDeg"), names.join(", "));
  const defaults = { targetFaces: 200, sharpAngleDeg: 30, seed: 0, maxTriangles: 2_000_000, weldTolerance: 1e-6, targetEdgeLength: null, lineThreshold: 0.5, adaptive: false };
  const known = Object.fromEntries(Object.entries(defaults).filter(([k]) => names.includes(k)));
  const s = api.sample();
  const r = await api.remesh(s.bytes, { name: s.name, ...known });
  assert.equal(r.report.input.components, 1);
});

test("the network's options are checked: backend and weights", async () => {
  const s = api.sample();
  await assert.rejects(api.remesh(s.bytes, { weights: new Uint8Array([1, 2, 3]) }), /not a TopGen weight file/);
  await assert.rejects(api.remesh(s.bytes, { backend: "tpu", weights: new Uint8Array(3) }), /backend must be cpu, wgpu or auto/);
  await assert.rejects(api.remesh(s.bytes, { weights: "bytes" }), /weights must be a Uint8Array/);
  assert.throws(() => remesh(s.bytes, s.name, undefined, { backend: 3 }), /backend must be/);
  await assert.rejects(api.remesh(s.bytes, { classical: "yes" }), /classical must be true or false/);
  // With `classical` the network is skipped, whatever the backend.
  const r = await api.remesh(s.bytes, { backend: "webgpu", targetFaces: 300, classical: true });
  assert.equal(r.report.path, "classical");
  assert.equal(r.report.model, undefined);
});

test("without weights the built-in trained network runs on the CPU (node has no WebGPU)", async () => {
  const s = api.sample();
  const r = await api.remesh(s.bytes, { targetFaces: 300 });
  assert.equal(r.report.path, "learned");
  assert.equal(r.report.model.backend, "cpu");
  assert.ok(r.report.model.inference_ms > 0);
  assert.equal(r.report.quality.corrupted, false);
  await assert.rejects(api.remesh(s.bytes, { backend: "webgpu", targetFaces: 300 }), /WebGPU/);
});

test("the stages one by one give remesh's lines and quads (classical path)", async () => {
  const s = api.sample();
  const options = { targetFaces: 300, classical: true };
  const r = await api.remesh(s.bytes, { name: s.name, ...options });
  const lines = await api.lines(r.input, options);
  assert.deepEqual(lines.edges, r.input.edges);
  assert.deepEqual(lines.edgeMask, r.lines.edgeMask);
  assert.deepEqual(lines.offsets, r.lines.offsets);
  const field = await api.field(r.input, lines.edgeMask, options);
  assert.equal(field.directions.length, r.input.indices.length);
  assert.equal(field.report.singularities, r.report.field.singularities);
  assert.deepEqual(field.crosses.positions, r.field.positions);
  const { quads, quality } = await api.quadrangulate(r.input, lines.edgeMask, field.directions, options);
  assert.deepEqual(quads.faceIndices, r.quads.faceIndices);
  assert.equal(quality.faces, r.report.output_faces);
  assert.equal(quality.corrupted, false);
  // Arrays that do not fit the mesh, and a network stage with the network off, are errors.
  await assert.rejects(api.field(r.input, lines.edgeMask.subarray(1)), /edgeMask has \d+ entries but the mesh has \d+ edges/);
  await assert.rejects(api.quadrangulate(r.input, lines.edgeMask, new Float32Array(3)), /directions must hold 3 finite numbers per face/);
  await assert.rejects(api.lines(r.input, { lineThreshold: 1 }, new Float32Array(r.input.edges.length / 2)), /lineThreshold must be/);
  await assert.rejects(api.predict(r.input, { classical: true }), /no network: options.classical is set/);
});

test("the network's queries decoded in two workers give the one-process prediction and result", async () => {
  const s = api.sample();
  const options = { targetFaces: 300 };
  const one = await api.remesh(s.bytes, { name: s.name, ...options });
  const mesh = api.importMesh(s.bytes, s.name, undefined, options);
  assert.deepEqual(mesh.positions, one.input.positions);
  assert.deepEqual(mesh.edges, one.input.edges);
  const whole = await api.predict(mesh, options);
  assert.deepEqual(whole.edgeRange, [0, mesh.edges.length / 2]);
  const shares = [0, 1].map((index) => api.predict(mesh, { ...options, part: { index, count: 2 } }));
  const [first, second] = await Promise.all(shares);
  assert.deepEqual([first.edgeRange[0], first.edgeRange[1], second.edgeRange[1]], [0, second.edgeRange[0], mesh.edges.length / 2]);
  assert.deepEqual([...first.edgeProbabilities, ...second.edgeProbabilities], [...whole.edgeProbabilities]);
  const shared = await api.predictInWorkers(mesh, options, 2);
  assert.deepEqual(shared.edgeProbabilities, whole.edgeProbabilities);
  assert.deepEqual(shared.faceField, whole.faceField);
  assert.equal(shared.model.workers, 2);
  // remesh splits meshes of 20,000 triangles and more (a grid cube of 40,368), not the sample.
  const small = await api.remesh(s.bytes, { name: s.name, ...options, workers: 2 });
  assert.equal(small.report.model.workers, 1);
  assert.deepEqual(small.quads.faceIndices, one.quads.faceIndices);
  // That cube is also dense for 300 quads (4 times the proxy's 10,000 triangles): the
  // network reads its proxy, and the workers' shares are of the proxy's edges, carried back
  // to the cube's by the run they are given to.
  const cube = gridCubeGlb(58);
  const single = await api.remesh(cube, { name: "cube.glb", ...options });
  const viaWorkers = await api.remesh(cube, { name: "cube.glb", ...options, workers: 2 });
  assert.equal(viaWorkers.report.path, "learned");
  assert.equal(viaWorkers.report.model.workers, 2);
  assert.ok(single.report.model.proxy_triangles < single.report.input.triangles, "the cube is read through a proxy");
  assert.equal(viaWorkers.report.model.proxy_triangles, single.report.model.proxy_triangles);
  const cubeMesh = api.importMesh(cube, "cube.glb", undefined, options);
  const proxyShare = await api.predict(cubeMesh, { ...options, part: { index: 0, count: 2 } });
  assert.ok(proxyShare.edges.length < cubeMesh.edges.length, "a share's edges are the proxy's");
  assert.equal(proxyShare.model.proxy_triangles, single.report.model.proxy_triangles);
  const cubeWhole = await api.predict(cubeMesh, options);
  assert.equal(cubeWhole.edgeProbabilities.length, cubeMesh.edges.length / 2, "the whole prediction is carried back");
  assert.equal(viaWorkers.report.stages.find((st) => st.name === "model").status, "given");
  assert.deepEqual(viaWorkers.quads.faceIndices, single.quads.faceIndices);
  assert.deepEqual(viaWorkers.quads.positions, single.quads.positions);
  // A prediction that does not fit the mesh, a share that does not exist, and a
  // prediction with the network switched off are errors.
  const short = { ...whole, edgeProbabilities: whole.edgeProbabilities.subarray(1) };
  await assert.rejects(api.remesh(s.bytes, { name: s.name, prediction: short }), /the prediction has \d+ edge probabilities/);
  await assert.rejects(api.predict(mesh, { part: { index: 2, count: 2 } }), /part must be \{ index, count \}/);
  await assert.rejects(api.remesh(s.bytes, { name: s.name, prediction: whole, classical: true }), /contradict/);
});
