// Page weight: what the page downloads to show the sample, measured in headless Chromium
// (every request of the page and its worker, mapped back to the files on disk), raw and
// gzipped (level 9, as a static server with compression would send it), by kind (wasm,
// JS, HTML/CSS, network weights). Fails when a request leaves the page's own server (the
// page must work offline, no CDN) or the gzipped total exceeds the budget of issue 7.
// Needs web/build.sh to have run.
// Usage: node tests/page-weight.mjs   -> a table, then one JSON line
import { mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, extname } from "node:path";
import { fileURLToPath } from "node:url";
import { gzipSync } from "node:zlib";
import { chromium } from "playwright-core";
import { serve } from "./static-server.mjs";

const BUDGET_GZIP_BYTES = 6 * 1024 * 1024;
const KINDS = { ".wasm": "wasm", ".js": "js", ".mjs": "js", ".html": "html/css", ".css": "html/css", ".tgw": "weights" };

const root = fileURLToPath(new URL("..", import.meta.url));
const server = await serve(root);
const profile = mkdtempSync(join(tmpdir(), "topgen-chromium-"));
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  ignoreDefaultArgs: true,
  args: ["--headless=new", "--no-sandbox", "--disable-gpu-sandbox", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-quic", `--user-data-dir=${profile}`, "--remote-debugging-pipe", "about:blank"],
});
const urls = new Set();
try {
  const page = await browser.newPage();
  page.on("request", (r) => urls.add(r.url()));
  await page.goto(`${server.url}/index.html`);
  await page.waitForFunction(() => document.querySelector('[data-testid="status"]').textContent === "done", null, { timeout: 120_000 });
} finally {
  await browser.close();
  await server.close();
  rmSync(profile, { recursive: true, force: true });
}

const outside = [...urls].filter((u) => !u.startsWith(server.url) && !/^(data|blob):/.test(u));
const files = [...urls]
  .filter((u) => u.startsWith(server.url))
  .map((u) => {
    const path = decodeURIComponent(new URL(u).pathname);
    const bytes = readFileSync(join(root, path));
    return { path, kind: KINDS[extname(path)] ?? "other", raw: bytes.length, gzip: gzipSync(bytes, { level: 9 }).length };
  })
  .sort((a, b) => b.raw - a.raw);

const kb = (n) => (n / 1024).toFixed(1).padStart(8);
const width = Math.max(...files.map((f) => f.path.length)) + 1;
const row = (name, kind, raw, gzip) => console.log(`${name.padEnd(width)} ${kind.padEnd(9)} ${raw} ${gzip}`);
row("file", "kind", "raw KiB".padStart(8), "gz KiB".padStart(8));
for (const f of files) row(f.path, f.kind, kb(f.raw), kb(f.gzip));
const byKind = {};
for (const f of files) {
  byKind[f.kind] ??= { raw: 0, gzip: 0 };
  byKind[f.kind].raw += f.raw;
  byKind[f.kind].gzip += f.gzip;
}
byKind.weights ??= { raw: 0, gzip: 0 };
const total = files.reduce((t, f) => ({ raw: t.raw + f.raw, gzip: t.gzip + f.gzip }), { raw: 0, gzip: 0 });
for (const [kind, t] of Object.entries(byKind)) row(`total ${kind}`, "", kb(t.raw), kb(t.gzip));
row("total", "", kb(total.raw), kb(total.gzip));
console.log(JSON.stringify({ files: files.length, total, by_kind: byKind, budget_gzip: BUDGET_GZIP_BYTES, outside_requests: outside }));
if (outside.length) {
  console.error(`page-weight: requests outside the page's server: ${outside.join(", ")}`);
  process.exit(1);
}
if (total.gzip > BUDGET_GZIP_BYTES) {
  console.error(`page-weight: ${total.gzip} bytes gzipped, over the budget of ${BUDGET_GZIP_BYTES}`);
  process.exit(1);
}
