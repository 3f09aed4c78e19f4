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
  sharpRange: $("sharp-range"),
  thresholdRange: $("threshold-range"),
  thresholdNumber: $("threshold-number"),
  thresholdHint: $("threshold-hint"),
  adaptiveOption: $("adaptive-option"),
  adaptive: $("adaptive"),
  classicalOption: $("classical-option"),
  classical: $("classical"),
  backendSelect: $("backend-select"),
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
  strokeMode: $("stroke-mode"),
  stroke: $("stroke").querySelector("polyline"),
  undo: $("undo"),
  editHint: $("edit-hint"),
};

const viewer = new Viewer($("canvas"));
const editor = new LayoutEditor();
/** The options this wasm build accepts (optionNames() from the worker's "ready"). */
let accepted = new Set(["targetFaces", "sharpAngleDeg"]);
let started = false;
// The first run (the sample) starts when the first worker is ready and has said its options.
const client = new RemeshClient({
  onReady: (names) => {
    configureOptions(names);
    if (!started) {
      started = true;
      run();
    }
  },
  onRestart: (reason) => showMessage(reason, "info"),
  onUnavailable: (reason) => {
    setStatus(`error: ${reason}`);
    showMessage(`${reason}. Was web/build.sh run?`);
  },
});

/**
 * Shows the controls of the options this build accepts: adaptive density, the network
 * switch and the network backend exist only in builds that have them. WebGPU is offered only where the browser
 * has `navigator.gpu` (TOOLCHAIN.md: wgpu must not be touched without it).
 */
function configureOptions(names) {
  accepted = new Set(names);
  ui.adaptiveOption.hidden = !accepted.has("adaptive");
  ui.classicalOption.hidden = !accepted.has("classical");
  const hasThreshold = accepted.has("lineThreshold") && accepted.has("backend");
  ui.thresholdNumber.disabled = ui.thresholdRange.disabled = !hasThreshold;
  if (!hasThreshold) ui.thresholdHint.textContent = "this build has no network: the crease angle chooses the lines";
  const hasBackend = accepted.has("backend");
  ui.backendSelect.disabled = !hasBackend;
  ui.backendSelect.title = hasBackend
    ? "where the network runs; the indicator says what the last run used"
    : "this build has no network stage: the whole pipeline runs on the CPU";
  ui.backendSelect.querySelector('option[value="webgpu"]').disabled = !("gpu" in navigator);
}

/** What the next "Run" remeshes: the last opened file, or the embedded sample (null). */
let input = null;
/** The network's weights from a dropped .topgenw file ({ name, bytes }), or null: the build's own. */
let weights = null;
let inputName = "sample";
/**
 * The result on screen: `result`, the name its downloads get, the `input` it came from,
 * the import's facts (`source`: format, source triangles, warnings; a re-run from the
 * field on has none of its own) and the line settings its automatic lines were made with
 * (`lineKey`, from lineSettings()).
 */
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

/** The run's options from the controls, only those this build accepts. */
function options() {
  const all = {
    targetFaces: Number(ui.facesNumber.value),
    sharpAngleDeg: Number(ui.sharpAngle.value),
    lineThreshold: Number(ui.thresholdNumber.value),
    adaptive: ui.adaptive.checked,
    backend: ui.backendSelect.value,
    weights: weights?.bytes,
    classical: ui.classical.checked,
  };
  return Object.fromEntries(Object.entries(all).filter(([key, value]) => accepted.has(key) && value !== undefined));
}

/** The options that decide the automatic lines (crease angle, line threshold, weights, network off), as one key. */
const lineSettings = () => {
  const { sharpAngleDeg, lineThreshold, classical } = options();
  return JSON.stringify([sharpAngleDeg, lineThreshold, weights?.name ?? null, classical ?? false]);
};

/**
 * Says whether the line threshold mattered: it applies to the network's edge probabilities,
 * so a classical run (no network in the build, or the network off) took its lines from the crease
 * angle alone.
 */
function describeThreshold(path) {
  ui.thresholdHint.textContent =
    path === "learned" ? "" : "the last run took the classical path: the crease angle chose its lines";
}

/** What the indicator shows: the backend the report says the network ran on, else cpu. */
const backendOf = (report) => (report.model?.backend === "wgpu" ? "webgpu" : "cpu");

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
 * Runs one request on the worker and shows its result. `request(onProgress)` resolves to
 * `{ result, full }`: the RemeshResult to show and, when the request imported the file,
 * that full run's result (its automatic lines and import facts). `edit` marks a result
 * of the same input (the camera and the undo stack stay); `onShown` runs once it is on
 * screen. Resolves to whether it was shown.
 */
async function execute(request, { edit = false, onShown } = {}) {
  const current = ++runNumber;
  const from = input;
  const lineKey = lineSettings();
  setRunning(true);
  showMessage("");
  const started = performance.now();
  const onProgress = (stage, fraction) => setStatus(`running: ${stage} (${Math.round(fraction * 100)}%)`);
  setStatus("running");
  try {
    const { result, full } = await request(onProgress);
    if (current !== runNumber) return false;
    viewer.show(result, { keepCamera: edit });
    if (!edit) editor.start(result);
    else if (full) editor.rebase(full.lines.edgeMask);
    editor.show(result);
    onShown?.();
    const source = full ? sourceOf(full.report) : shown.source;
    shown = { result, name: inputName, input: from, source, lineKey: full ? lineKey : shown.lineKey };
    const offTarget = result.report.warnings.find((w) => w.code === OFF_TARGET);
    if (offTarget) showMessage(offTarget.message, "info");
    describeThreshold(result.report.path);
    const backend = backendOf(result.report);
    ui.backend.textContent = backend;
    ui.stats.textContent = statsText(withSource(result.report, source), {
      backend,
      lineCount: result.lines.offsets.length - 1,
      edits: editor.undoStack.length,
      editedLines: editor.hasEdits,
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

/** The warning of a run whose quad count lands outside the contract's ±15% of the target. */
const OFF_TARGET = "face_count_off_target";

/** The import's facts of a full run's report (its warnings less the remesher's), which re-runs from the field on lack. */
const sourceOf = ({ input: { format, source_triangles }, warnings }) => ({
  format,
  source_triangles,
  warnings: warnings.filter((w) => w.code !== OFF_TARGET),
});

/** `report` with the import's facts of the file it came from, when it has none (a re-run): its own warnings after the import's. */
function withSource(report, source) {
  if (report.input.format !== null) return report;
  const { format, source_triangles, warnings } = source;
  return { ...report, input: { ...report.input, format, source_triangles }, warnings: [...warnings, ...report.warnings] };
}

/** The whole pipeline on the current input (its buffers are transferred, so copies go). */
function fullRun(onProgress) {
  return input
    ? client.remesh(input.bytes.slice(), input.name, copies(input.sideFiles), options(), onProgress)
    : client.sample(options(), onProgress);
}

/**
 * "Run": the whole pipeline; but when the shown result of this input has edited lines,
 * the edits are kept: with the same crease angle the stages from the field on re-run with
 * the edited mask, with another one the automatic lines are recomputed first and the
 * edits carried over onto them. `fresh` starts over (a newly chosen input).
 */
function run({ fresh = false } = {}) {
  const keepEdits = !fresh && shown && shown.input === input && editor.hasEdits;
  if (!keepEdits) {
    return execute(async (onProgress) => {
      const result = await fullRun(onProgress);
      return { result, full: result };
    });
  }
  if (lineSettings() === shown.lineKey) return rerun(shown.result.lines.edgeMask.slice());
  return execute(
    async (onProgress) => {
      const full = await fullRun(onProgress);
      const mask = editor.carried(full.lines.edgeMask);
      return { result: await client.remeshWithLines(full.input, mask, options(), onProgress), full };
    },
    { edit: true },
  );
}

/** Re-runs the field onwards on the shown mesh with the line mask `mask`. */
function rerun(mask, onShown) {
  const { input: mesh } = shown.result;
  return execute(async (onProgress) => ({ result: await client.remeshWithLines(mesh, mask, options(), onProgress) }), {
    edit: true,
    onShown,
  });
}

/** Whether an edit can start now: edit mode, a result shown, no run in flight. */
const canEdit = () => ui.editLines.checked && shown && ui.cancel.disabled;

/** A click (not a drag) on the canvas in edit mode toggles the nearest input edge. */
function editAt(event) {
  if (!canEdit()) return;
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

/**
 * A stroke (client points of a drag) in edit mode: the input vertices under points every
 * few pixels, joined by shortest edge paths, become lines (`on` = 1) or stop being lines
 * (`on` = 0). Where the stroke leaves the mesh it is split.
 */
function strokeEdit(points, on) {
  if (!canEdit()) return;
  const strokes = [[]];
  for (const [x, y] of resample(points, 6, 120)) {
    const v = viewer.pickVertex(x, y);
    const current = strokes.at(-1);
    if (v === null) {
      if (current.length) strokes.push([]);
    } else if (current.at(-1) !== v) {
      current.push(v);
    }
  }
  const { mask, changed } = editor.along(strokes, on);
  const verb = on ? "added" : "removed";
  if (changed === 0) {
    ui.editHint.textContent = `stroke: no edges ${verb}`;
    return;
  }
  const before = shown.result.lines.edgeMask;
  ui.editHint.textContent = `stroke: ${verb} ${changed} edges`;
  rerun(mask, () => editor.push(before));
}

/** Points along a polyline every `step` pixels (at most `limit`), its ends included. */
function resample(points, step, limit) {
  let length = 0;
  for (let i = 1; i < points.length; i++) length += Math.hypot(points[i][0] - points[i - 1][0], points[i][1] - points[i - 1][1]);
  const spacing = Math.max(step, length / (limit - 1));
  const out = [points[0]];
  let carry = 0;
  for (let i = 1; i < points.length; i++) {
    const [[x0, y0], [x1, y1]] = [points[i - 1], points[i]];
    const d = Math.hypot(x1 - x0, y1 - y0);
    let t = spacing - carry;
    for (; t <= d; t += spacing) out.push([x0 + ((x1 - x0) * t) / d, y0 + ((y1 - y0) * t) / d]);
    carry = d - (t - spacing);
  }
  out.push(points.at(-1));
  return out;
}

function undo() {
  const mask = editor.peek();
  if (mask) rerun(mask, () => editor.pop()).then((ok) => ok && (ui.editHint.textContent = "undone"));
}

const copies = (files) => Object.fromEntries(Object.entries(files).map(([k, v]) => [k, v.slice()]));

/** Names what the next run reads: the mesh (with a .gltf's side files) and the weights. */
function describeInput() {
  const sides = input ? Object.keys(input.sideFiles) : [];
  const mesh = input ? (sides.length ? `${input.name} + ${sides.join(", ")}` : input.name) : "sample";
  ui.fileName.textContent = weights ? `${mesh}; network weights ${weights.name}` : mesh;
}

async function open(files) {
  setStatus("reading files");
  try {
    const read = await readInput(files);
    if (read.weights && !accepted.has("weights")) throw new Error("this build has no network: weight files cannot be used");
    if (read.weights) weights = read.weights;
    if (read.input) {
      input = read.input;
      inputName = input.name.replace(/\.[^.]*$/, "");
    }
    describeInput();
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
  describeInput();
  run({ fresh: true });
});
ui.run.addEventListener("click", () => run());
ui.cancel.addEventListener("click", () => client.cancel());
ui.facesRange.addEventListener("input", () => { ui.facesNumber.value = ui.facesRange.value; });
ui.facesNumber.addEventListener("input", () => { ui.facesRange.value = ui.facesNumber.value; });
ui.sharpRange.addEventListener("input", () => { ui.sharpAngle.value = ui.sharpRange.value; });
ui.sharpAngle.addEventListener("input", () => { ui.sharpRange.value = ui.sharpAngle.value; });
ui.thresholdRange.addEventListener("input", () => { ui.thresholdNumber.value = ui.thresholdRange.value; });
ui.thresholdNumber.addEventListener("input", () => { ui.thresholdRange.value = ui.thresholdNumber.value; });
$("fit").addEventListener("click", () => viewer.fit());
ui.undo.addEventListener("click", undo);
ui.editLines.addEventListener("change", () => {
  $("canvas").classList.toggle("editing", ui.editLines.checked);
  viewer.setEditing(ui.editLines.checked);
});
// In edit mode the left button draws: a press and release within a few pixels is a
// click, anything longer a stroke (drawn on the SVG overlay while it lasts). Outside edit
// mode only clicks count (a drag orbits the camera).
let stroke = null;
const canvasRect = () => $("canvas").getBoundingClientRect();
function drawStroke() {
  const { left, top } = canvasRect();
  ui.stroke.setAttribute("points", (stroke ?? []).map(([x, y]) => `${x - left},${y - top}`).join(" "));
}
$("canvas").addEventListener("pointerdown", (e) => {
  if (e.button !== 0) return;
  stroke = [[e.clientX, e.clientY]];
  if (ui.editLines.checked) $("canvas").setPointerCapture(e.pointerId);
});
$("canvas").addEventListener("pointermove", (e) => {
  if (!stroke || !ui.editLines.checked) return;
  stroke.push([e.clientX, e.clientY]);
  drawStroke();
});
$("canvas").addEventListener("pointerup", (e) => {
  if (e.button !== 0 || !stroke) return;
  const points = stroke;
  stroke = null;
  drawStroke();
  const far = points.some(([x, y]) => Math.hypot(x - e.clientX, y - e.clientY) >= 4 || Math.hypot(x - points[0][0], y - points[0][1]) >= 4);
  if (!far) editAt(e);
  else if (ui.editLines.checked) {
    points.push([e.clientX, e.clientY]);
    const adds = (ui.strokeMode.value === "add") !== e.shiftKey;
    strokeEdit(points, adds ? 1 : 0);
  }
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
