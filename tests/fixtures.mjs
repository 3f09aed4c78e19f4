// Test meshes built in code, so the tests need no binary fixtures.

/**
 * A GLB of the cube [-1, 1]^3 with an n x n grid of quads (two triangles each) per side,
 * every side its own set of vertices (as exporters split at normal seams),
 * under a parent node with a translation. Welded it has 6n^2 + 2 vertices and 12n^2
 * triangles, one closed component. Indices are u16, or u32 when there are more than
 * 65535 vertices.
 */
export function gridCubeGlb(n = 6) {
  const { json, bin } = gridCubeGltf(n);
  delete json.buffers[0].uri;
  return glb(json, bin);
}

/**
 * The same cube as a `.gltf` document whose buffer is the external file `bufferName`.
 * @returns {{ json: object, bin: Uint8Array }}
 */
export function gridCubeGltf(n = 6, bufferName = "cube.bin") {
  const positions = [];
  const indices = [];
  for (let axis = 0; axis < 3; axis++) {
    for (const sign of [-1, 1]) {
      const base = positions.length / 3;
      for (let i = 0; i <= n; i++) {
        for (let j = 0; j <= n; j++) {
          const p = [0, 0, 0];
          p[axis] = sign;
          p[(axis + 1) % 3] = -1 + (2 * i) / n;
          p[(axis + 2) % 3] = -1 + (2 * j) / n;
          positions.push(...p);
        }
      }
      for (let i = 0; i < n; i++) {
        for (let j = 0; j < n; j++) {
          const a = base + i * (n + 1) + j;
          const [b, c, d] = [a + n + 1, a + n + 2, a + 1];
          indices.push(...(sign > 0 ? [a, b, c, a, c, d] : [a, c, b, a, d, c]));
        }
      }
    }
  }
  const wide = positions.length / 3 > 65535;
  const posBytes = new Uint8Array(new Float32Array(positions).buffer);
  const idxBytes = new Uint8Array((wide ? new Uint32Array(indices) : new Uint16Array(indices)).buffer);
  const idxOffset = posBytes.length;
  const bin = new Uint8Array(align4(idxOffset + idxBytes.length));
  bin.set(posBytes, 0);
  bin.set(idxBytes, idxOffset);
  const json = {
    asset: { version: "2.0", generator: "topgen tests" },
    scene: 0,
    scenes: [{ nodes: [0] }],
    nodes: [{ translation: [0.5, 0, 0], children: [1] }, { mesh: 0 }],
    meshes: [{ primitives: [{ attributes: { POSITION: 0 }, indices: 1, mode: 4 }] }],
    buffers: [{ byteLength: bin.length, uri: bufferName }],
    bufferViews: [
      { buffer: 0, byteOffset: 0, byteLength: posBytes.length },
      { buffer: 0, byteOffset: idxOffset, byteLength: idxBytes.length },
    ],
    accessors: [
      { bufferView: 0, componentType: 5126, count: positions.length / 3, type: "VEC3", min: [-1, -1, -1], max: [1, 1, 1] },
      { bufferView: 1, componentType: wide ? 5125 : 5123, count: indices.length, type: "SCALAR" },
    ],
  };
  return { json, bin };
}

/** A GLB container of a glTF document and its binary buffer. */
function glb(gltf, bin) {
  const json = new TextEncoder().encode(JSON.stringify(gltf));
  const jsonLength = align4(json.length);
  const total = 12 + 8 + jsonLength + 8 + bin.length;
  const out = new Uint8Array(total);
  const view = new DataView(out.buffer);
  view.setUint32(0, 0x46546c67, true); // "glTF"
  view.setUint32(4, 2, true);
  view.setUint32(8, total, true);
  view.setUint32(12, jsonLength, true);
  view.setUint32(16, 0x4e4f534a, true); // "JSON"
  out.fill(0x20, 20, 20 + jsonLength);
  out.set(json, 20);
  const binStart = 20 + jsonLength;
  view.setUint32(binStart, bin.length, true);
  view.setUint32(binStart + 4, 0x004e4942, true); // "BIN\0"
  out.set(bin, binStart + 8);
  return out;
}

const align4 = (n) => (n + 3) & ~3;
