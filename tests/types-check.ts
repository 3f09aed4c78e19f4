// Compiled, never run (tsc --noEmit in run-web-tests.sh): the TypeScript types that
// wasm-bindgen writes for the package (topgen.d.ts) are valid and say what the API takes.
import init, { remesh, sample, exportObj, exportGlb, exportLinesObj, type RemeshResult } from "../web/pkg/topgen.js";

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
  // @ts-expect-error options are checked: there is no `targetFace`
  remesh(s.bytes, s.name, undefined, { targetFace: 3 });
  const stages: string[] = r.report.stages.filter((st) => st.status === "ran").map((st) => st.name);
  return r.report.input.triangles + r.report.lines.polylines + stages.length;
}
