// Test meshes built in code, so the tests need no binary fixtures.

/**
 * A GLB of the cube [-1, 1]^3 with an n x n grid of quads (two triangles each) per side,
 * every side its own set of vertices (as exporters split at normal seams), u16 indices,
 * under a parent node with a translation. Welded it has 6n^2 + 2 vertices and 12n^2
 * triangles, one closed component.
 */
export function gridCubeGlb(n = 6) {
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
  const pos = new Float32Array(positions);
  const idx = new Uint16Array(indices);
  const posBytes = new Uint8Array(pos.buffer);
  const idxBytes = new Uint8Array(idx.buffer);
  const idxOffset = posBytes.length;
  const binLength = align4(idxOffset + idxBytes.length);
  const gltf = {
    asset: { version: "2.0", generator: "topgen tests" },
    scene: 0,
    scenes: [{ nodes: [0] }],
    nodes: [{ translation: [0.5, 0, 0], children: [1] }, { mesh: 0 }],
    meshes: [{ primitives: [{ attributes: { POSITION: 0 }, indices: 1, mode: 4 }] }],
    buffers: [{ byteLength: binLength }],
    bufferViews: [
      { buffer: 0, byteOffset: 0, byteLength: posBytes.length },
      { buffer: 0, byteOffset: idxOffset, byteLength: idxBytes.length },
    ],
    accessors: [
      { bufferView: 0, componentType: 5126, count: pos.length / 3, type: "VEC3", min: [-1, -1, -1], max: [1, 1, 1] },
      { bufferView: 1, componentType: 5123, count: idx.length, type: "SCALAR" },
    ],
  };
  let json = new TextEncoder().encode(JSON.stringify(gltf));
  const jsonLength = align4(json.length);
  const total = 12 + 8 + jsonLength + 8 + binLength;
  const out = new Uint8Array(total);
  const view = new DataView(out.buffer);
  view.setUint32(0, 0x46546c67, true); // "glTF"
  view.setUint32(4, 2, true);
  view.setUint32(8, total, true);
  view.setUint32(12, jsonLength, true);
  view.setUint32(16, 0x4e4f534a, true); // "JSON"
  out.fill(0x20, 20, 20 + jsonLength);
  out.set(json, 20);
  const bin = 20 + jsonLength;
  view.setUint32(bin, binLength, true);
  view.setUint32(bin + 4, 0x004e4942, true); // "BIN\0"
  out.set(posBytes, bin + 8);
  out.set(idxBytes, bin + 8 + idxOffset);
  return out;
}

const align4 = (n) => (n + 3) & ~3;
