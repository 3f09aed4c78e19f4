// Drops the `name` custom section of a wasm file in place: function names for stack traces,
// about a fifth of the page's wasm (5.8 of 30 MB raw, 1 MB gzipped, with WebGPU in the
// build). wasm-opt would do it, but binaryen is not part of this toolchain (TOOLCHAIN.md);
// the format of the sections is simple enough: id byte, LEB128 size, payload, and a custom
// section (id 0) starts with its LEB128-prefixed name.
// Usage: node web/strip-wasm-names.mjs FILE.wasm
import { readFileSync, writeFileSync } from "node:fs";

const file = process.argv[2];
if (!file) {
  console.error("usage: node web/strip-wasm-names.mjs FILE.wasm");
  process.exit(2);
}
const bytes = readFileSync(file);
if (bytes.length < 8 || bytes.readUInt32LE(0) !== 0x6d736100) {
  console.error(`${file}: not a wasm module`);
  process.exit(1);
}

/** The unsigned LEB128 number at `at`: [value, next offset]. */
function leb(at) {
  let value = 0;
  let shift = 0;
  for (;;) {
    if (at >= bytes.length) throw new Error(`${file}: truncated section header`);
    const b = bytes[at++];
    value += (b & 0x7f) * 2 ** shift;
    shift += 7;
    if (b < 0x80) return [value, at];
  }
}

const kept = [bytes.subarray(0, 8)];
let removed = 0;
for (let at = 8; at < bytes.length; ) {
  const start = at;
  const id = bytes[at++];
  const [size, body] = leb(at);
  const end = body + size;
  if (end > bytes.length) throw new Error(`${file}: a section runs past the end`);
  let isName = false;
  if (id === 0) {
    const [length, name] = leb(body);
    isName = bytes.subarray(name, name + length).toString("latin1") === "name";
  }
  if (isName) removed += end - start;
  else kept.push(bytes.subarray(start, end));
  at = end;
}
if (removed > 0) writeFileSync(file, Buffer.concat(kept));
console.log(`web/strip-wasm-names.mjs: ${removed} bytes of names removed from ${file}`);
