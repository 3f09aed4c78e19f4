// Turning picked or dropped files into one pipeline input: the mesh file plus, for a
// .gltf, the files it refers to (its .bin buffers, textures) as side files by name; and a
// TopGen weight file (.topgenw), which is the network's, not part of the mesh.

const MESH_EXTENSIONS = ["glb", "gltf", "obj", "stl"];

const extension = (name) => name.slice(name.lastIndexOf(".") + 1).toLowerCase();

/**
 * Chooses the mesh and the weight file among `files` (a FileList or array) and reads them;
 * either may be missing, not both.
 * @returns {Promise<{ input: { name: string, bytes: Uint8Array, sideFiles: Record<string, Uint8Array> } | null,
 *   weights: { name: string, bytes: Uint8Array } | null }>}
 */
export async function readInput(files) {
  const all = [...files];
  const weightsFile = all.find((f) => extension(f.name) === "topgenw");
  const list = all.filter((f) => f !== weightsFile);
  const weights = weightsFile ? { name: weightsFile.name, bytes: new Uint8Array(await weightsFile.arrayBuffer()) } : null;
  const main = MESH_EXTENSIONS.map((ext) => list.find((f) => extension(f.name) === ext)).find(Boolean);
  if (!main) {
    if (weights && !list.length) return { input: null, weights };
    const names = all.map((f) => f.name).join(", ") || "nothing";
    throw new Error(`no mesh among the files (${names}): expected .glb, .gltf, .obj or .stl (and optionally .topgenw weights)`);
  }
  const sideFiles = {};
  for (const f of list) {
    if (f !== main) sideFiles[f.name] = new Uint8Array(await f.arrayBuffer());
  }
  return { input: { name: main.name, bytes: new Uint8Array(await main.arrayBuffer()), sideFiles }, weights };
}
