// Turning picked or dropped files into one pipeline input: the mesh file plus, for a
// .gltf, the files it refers to (its .bin buffers, textures) as side files by name.

const MESH_EXTENSIONS = ["glb", "gltf", "obj", "stl"];

const extension = (name) => name.slice(name.lastIndexOf(".") + 1).toLowerCase();

/**
 * Chooses the mesh among `files` (a FileList or array) and reads everything.
 * @returns {Promise<{ name: string, bytes: Uint8Array, sideFiles: Record<string, Uint8Array> }>}
 */
export async function readInput(files) {
  const list = [...files];
  const main = MESH_EXTENSIONS.map((ext) => list.find((f) => extension(f.name) === ext)).find(Boolean);
  if (!main) {
    const names = list.map((f) => f.name).join(", ") || "nothing";
    throw new Error(`no mesh among the files (${names}): expected .glb, .gltf, .obj or .stl`);
  }
  const sideFiles = {};
  for (const f of list) {
    if (f !== main) sideFiles[f.name] = new Uint8Array(await f.arrayBuffer());
  }
  return { name: main.name, bytes: new Uint8Array(await main.arrayBuffer()), sideFiles };
}
