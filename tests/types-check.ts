// Compiled, never run (tsc --noEmit in run-web-tests.sh): the TypeScript types that
// wasm-bindgen writes for the package (topgen.d.ts) are valid and say what the API takes.
import init, { remesh, remeshWithLines, sample, exportObj, exportGlb, exportLinesObj, type RemeshResult } from "../web/pkg/topgen.js";
import * as api from "../web/pkg/index.js";

export async function typesCheck(): Promise<number> {
  await init();
  const s = sample();
  const sideFiles = new Map([["scene.bin", new Uint8Array(4)]]);
  const r: RemeshResult = remesh(s.bytes, s.name, sideFiles, { targetFaces: 100, sharpAngleDeg: 30 }, (stage, fraction) => {
    console.log(stage.toUpperCase(), fraction.toFixed(2));
    return fraction < 1;
  });
  if (r.quads) {
    const obj: Uint8Array = exportObj(r.quads);
    const glb: Uint8Array = exportGlb(r.quads, r.lines);
    console.log(obj.length, glb.length, r.quads.edges.length);
  }
  exportLinesObj(r.lines);
  const names: string[] = api.optionNames();
  console.log(names.includes("targetFaces"));
  // @ts-expect-error options are checked: there is no `targetFace`
  remesh(s.bytes, s.name, undefined, { targetFace: 3 });
  const stages: string[] = r.report.stages.filter((st) => st.status === "ran").map((st) => st.name);
  const mask: Uint8Array = r.lines.edgeMask.slice();
  const edited: RemeshResult = remeshWithLines(r.input, mask, { targetFaces: 100 });
  const crosses: Float32Array = edited.field.positions;
  const viaPackage: api.RemeshResult = await api.remesh(s.bytes, { name: s.name, sideFiles, targetFaces: 100 }, () => true);
  await api.remeshWithLines(viaPackage.input, viaPackage.lines.edgeMask, { sharpAngleDeg: 20 });
  // @ts-expect-error the async remesh takes the name in its options
  await api.remesh(s.bytes, s.name);
  const learned = await api.remesh(s.bytes, { backend: "webgpu", weights: new Uint8Array(8) });
  const ran: "cpu" | "wgpu" | undefined = learned.report.model?.backend;
  // @ts-expect-error the backend is "auto", "cpu" or "webgpu"
  await api.remesh(s.bytes, { backend: "tpu" });
  console.log(ran ?? "classical", learned.report.model?.inference_ms);
  console.log(crosses.length, edited.report.input.format ?? "in memory");
  // The stages one by one: per-edge arrays in the order of `lines(...).edges`.
  const predicted: api.PredictionArrays = await api.predict(r.input, { weights: new Uint8Array(8), lineThreshold: 0.4 });
  const lines: api.LineArrays = await api.lines(r.input, { lineThreshold: 0.4 }, predicted.edgeProbabilities);
  const field: api.FieldArrays = await api.field(r.input, lines.edgeMask, {}, predicted.faceField);
  const { quads, quality }: api.QuadStage = await api.quadrangulate(r.input, lines.edgeMask, field.directions, { targetFaces: 100 });
  // @ts-expect-error the mask is one byte per edge, not a list of edges
  await api.field(r.input, [1, 2]);
  console.log(lines.edges.length, field.report.singularities, quads.faceOffsets.length, quality.irregular);
  // The network's queries decoded in workers, then the run with that prediction.
  const imported: api.InputArrays = api.importMesh(s.bytes, s.name);
  const shared: api.PredictionArrays = await api.predictInWorkers(imported, { seed: 1 }, 2);
  const share: [number, number] = (await api.predict(imported, { part: { index: 0, count: 2 } })).edgeRange;
  const viaWorkers = await api.remesh(s.bytes, { name: s.name, workers: 2 });
  const given = await api.remesh(s.bytes, { name: s.name, prediction: shared });
  const workersUsed: number | undefined = viaWorkers.report.model?.workers;
  console.log(share, workersUsed, given.report.stages.some((st) => st.status === "given"));
  return r.report.input.triangles + r.report.lines.polylines + stages.length;
}
