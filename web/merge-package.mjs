// Merges the npm package template (pkg-config/) into a package built by wasm-pack:
// the template's package.json fields override the generated ones (the version stays
// the crate's), and its other files (README.md, ...) replace the generated ones.
// Usage: node web/merge-package.mjs <template dir> <package dir>
import { readFileSync, writeFileSync, readdirSync, copyFileSync } from "node:fs";
import { join } from "node:path";

const [templateDir, packageDir] = process.argv.slice(2);
if (!templateDir || !packageDir) {
  console.error("usage: node web/merge-package.mjs <template dir> <package dir>");
  process.exit(2);
}

const readJson = (path) => JSON.parse(readFileSync(path, "utf8"));
const built = readJson(join(packageDir, "package.json"));
const template = readJson(join(templateDir, "package.json"));
const merged = { ...built, ...template, version: built.version };
writeFileSync(join(packageDir, "package.json"), JSON.stringify(merged, null, 2) + "\n");

for (const name of readdirSync(templateDir)) {
  if (name !== "package.json") copyFileSync(join(templateDir, name), join(packageDir, name));
}
