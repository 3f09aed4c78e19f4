// The page: wires the controls, the worker client and the viewer together. The pipeline
// runs in a Web Worker (client.js), so the page stays responsive during a run.
import { RemeshClient, Interrupted } from "./client.js";
import { readInput } from "./files.js";
import { LayoutEditor } from "./edit.js";
import { statsText } from "./stats.js";
import { Viewer } from "./viewer.js";

const $ = (id) => document.getElementById(id);
const ui = {
  file: $("file-input"),
  sample: $("sample"),
  facesRange: $("faces-range"),
  facesNumber: $("faces-number"),
  sharpAngle: $("sharp-angle"),
  run: $("run"),
  cancel: $("cancel"),
  status: $("status"),
  backend: $("backend"),
  stats: $("stats"),
  message: $("message"),
  dropOverlay: $("drop-overlay"),
  downloadHint: $("download-hint"),
  downloads: { obj: $("download-obj"), glb: $("download-glb"), lines: $("download-lines") },
  fileName: $("file-name"),
  views: {
    input: $("view-input"),
    inputWire: $("view-input-wire"),
    lines: $("view-lines"),
    field: $("view-field"),
    singularities: $("view-singularities"),
    quads: $("view-quads"),
    wire: $("view-wire"),
  },
  editLines: $("edit-lines"),
  undo: $("undo"),
  editHint: $("edit-hint"),
};

// Only the CPU path exists until the network lands; WebGPU is detected for the indicator's
// tooltip and for later (TOOLCHAIN.md: check navigator.gpu before touching wgpu).
const backend = "cpu";
ui.backend.textContent = backend;
ui.backend.title = "gpu" in navigator
  ? "WebGPU is available here; this build has no network stage yet, so everything runs on the CPU"
  : "WebGPU is not available here; the pipeline runs on the CPU";

const viewer = new Viewer($("canvas"));
const editor = new LayoutEditor();
const client = new RemeshClient({
  onRestart: (reason) => showMessage(reason, "info"),
  onUnavailable: (reason) => {
    setStatus(`error: ${reason}`);
    showMessage(`${reason}. Was web/build.sh run?`);
  },
});

/** What the next "Run" remeshes: the last opened file, or the embedded sample. */
let input = null;
let inputName = "sample";
/** The result on screen and the name its downloads get. */
let shown = null;
/** Number of the latest run: an older run that was superseded leaves the UI alone. */
let runNumber = 0;

function showMessage(text, kind = "error") {
  ui.message.textContent = text;
  ui.message.className = kind;
  ui.message.hidden = !text;
}

function setStatus(text) {
  ui.status.textContent = text;
}

function options() {
  return {
    targetFaces: Number(ui.facesNumber.value),
    sharpAngleDeg: Number(ui.sharpAngle.value),
  };
}

/** Run, undo and downloads are off during a run (the worker serves one request at a time). */
function setRunning(running) {
  ui.run.disabled = running;
  ui.cancel.disabled = !running;
  ui.undo.disabled = running || !editor.canUndo;
  if (running) for (const button of Object.values(ui.downloads)) button.disabled = true;
  else if (shown) enableDownloads(shown.result);
}

function enableDownloads(result) {
  const hasQuads = Boolean(result.quads);
  ui.downloads.obj.disabled = !hasQuads;
  ui.downloads.glb.disabled = !hasQuads;
  ui.downloads.lines.disabled = result.lines.offsets.length < 2;
  ui.downloadHint.textContent = hasQuads
    ? ""
    : "No quad mesh: the remesher is not in this build yet (see the stages in Stats).";
}

/**
 * Runs one request on the worker (`request(onProgress)` resolves to a RemeshResult) and
 * shows its result. An `edit` result keeps the camera and the undo stack; `onShown` runs
 * once it is on screen. Resolves to whether it was shown.
 */
async function execute(request, { edit = false, onShown } = {}) {
  const current = ++runNumber;
  setRunning(true);
  showMessage("");
  const started = performance.now();
  const onProgress = (stage, fraction) => setStatus(`running: ${stage} (${Math.round(fraction * 100)}%)`);
  setStatus("running");
  try {
    const result = await request(onProgress);
    if (current !== runNumber) return false;
    viewer.show(result, { keepCamera: edit });
    if (edit) editor.show(result);
    else editor.reset(result);
    onShown?.();
    shown = { result, name: inputName };
    ui.stats.textContent = statsText(result.report, {
      backend,
      lineCount: result.lines.offsets.length - 1,
      edits: editor.undoStack.length,
      totalMs: performance.now() - started,
    });
    setStatus("done");
    return true;
  } catch (err) {
    if (current !== runNumber) return false;
    if (err instanceof Interrupted) {
      setStatus(err.message);
    } else {
      setStatus(`error: ${err.message}`);
      showMessage(err.message);
    }
    return false;
  } finally {
    if (current === runNumber) setRunning(false);
  }
}

/** Remeshes the current input from its file (the input's buffers are transferred, so copies go). */
function run() {
  return execute((onProgress) =>
    input
      ? client.remesh(input.bytes.slice(), input.name, copies(input.sideFiles), options(), onProgress)
      : client.sample(options(), onProgress),
  );
}

/** Re-runs the field onwards on the shown mesh with the line mask `mask`. */
function rerun(mask, onShown) {
  const { input: mesh } = shown.result;
  return execute((onProgress) => client.remeshWithLines(mesh, mask, options(), onProgress), { edit: true, onShown });
}

/** A click (not a drag) on the canvas in edit mode toggles the nearest input edge. */
function editAt(event) {
  if (!ui.editLines.checked || !shown || !ui.cancel.disabled) return;
  const edge = viewer.pickEdge(event.clientX, event.clientY);
  const mask = edge && editor.toggled(...edge);
  if (!mask) {
    ui.editHint.textContent = "no edge there";
    return;
  }
  const before = shown.result.lines.edgeMask;
  ui.editHint.textContent = `${mask[editor.edgeId(...edge)] ? "added" : "removed"} edge ${edge.join("-")}`;
  rerun(mask, () => editor.push(before));
}

function undo() {
  const mask = editor.peek();
  if (mask) rerun(mask, () => editor.pop()).then((ok) => ok && (ui.editHint.textContent = "undone"));
}

const copies = (files) => Object.fromEntries(Object.entries(files).map(([k, v]) => [k, v.slice()]));

async function open(files) {
  setStatus("reading files");
  try {
    input = await readInput(files);
    inputName = input.name.replace(/\.[^.]*$/, "");
    const sides = Object.keys(input.sideFiles);
    ui.fileName.textContent = sides.length ? `${input.name} + ${sides.join(", ")}` : input.name;
  } catch (err) {
    setStatus(`error: ${err.message}`);
    showMessage(err.message);
    return;
  }
  await run();
}

async function download(format) {
  try {
    const { bytes, mime } = await client.exportFile(format, shown.result);
    const suffix = { obj: "-quads.obj", glb: "-quads.glb", lines: "-lines.obj" }[format];
    const link = document.createElement("a");
    link.href = URL.createObjectURL(new Blob([bytes], { type: mime }));
    link.download = shown.name + suffix;
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 10_000);
  } catch (err) {
    showMessage(`cannot export: ${err.message}`);
  }
}

ui.file.addEventListener("change", () => {
  if (ui.file.files.length) open(ui.file.files);
});
ui.sample.addEventListener("click", () => {
  input = null;
  inputName = "sample";
  ui.fileName.textContent = "sample";
  run();
});
ui.run.addEventListener("click", run);
ui.cancel.addEventListener("click", () => client.cancel());
ui.facesRange.addEventListener("input", () => { ui.facesNumber.value = ui.facesRange.value; });
ui.facesNumber.addEventListener("input", () => { ui.facesRange.value = ui.facesNumber.value; });
$("fit").addEventListener("click", () => viewer.fit());
ui.undo.addEventListener("click", undo);
ui.editLines.addEventListener("change", () => $("canvas").classList.toggle("editing", ui.editLines.checked));
// Orbiting drags the canvas too: only a press and release within a few pixels is a click.
let pressed = null;
$("canvas").addEventListener("pointerdown", (e) => { pressed = [e.clientX, e.clientY]; });
$("canvas").addEventListener("pointerup", (e) => {
  if (pressed && Math.hypot(e.clientX - pressed[0], e.clientY - pressed[1]) < 4) editAt(e);
  pressed = null;
});
for (const [format, button] of Object.entries(ui.downloads)) {
  button.addEventListener("click", () => download(format));
}
for (const [name, box] of Object.entries(ui.views)) {
  box.addEventListener("change", () => viewer.setVisible(name, box.checked));
}

// Drag and drop anywhere on the page; a .gltf comes with its .bin files in the same drop.
let dragDepth = 0;
window.addEventListener("dragenter", (e) => { e.preventDefault(); dragDepth++; ui.dropOverlay.hidden = false; });
window.addEventListener("dragleave", () => { if (--dragDepth <= 0) { dragDepth = 0; ui.dropOverlay.hidden = true; } });
window.addEventListener("dragover", (e) => e.preventDefault());
window.addEventListener("drop", (e) => {
  e.preventDefault();
  dragDepth = 0;
  ui.dropOverlay.hidden = true;
  if (e.dataTransfer.files.length) open(e.dataTransfer.files);
});

run();
