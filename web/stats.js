// The stats panel: the run's report as `key=value` lines (a stable format that tests read).

/**
 * @param {object} report  the pipeline report (RemeshResult.report)
 * @param {{ backend: string, lineCount: number, edits?: number, editedLines?: boolean, totalMs: number }} extra
 *   page-side facts: the backend the network ran on (cpu without one), the number of
 *   polylines, the undo depth, whether the lines differ from the automatic ones
 * @returns {string}
 */
export function statsText(report, extra) {
  const lines = [];
  const put = (key, value) => lines.push(`${key}=${String(value).replace(/\s+/g, " ")}`);
  put("path", report.path);
  for (const [key, value] of Object.entries(report.input)) put(key, value);
  put("quad_faces", report.output_faces);
  for (const [key, value] of Object.entries(report.remesh)) put(`remesh.${key}`, value);
  const q = report.quality;
  put("V", q.vertices);
  put("F", q.faces);
  put("I", q.irregular);
  put("CD_e5", q.chamfer_e5.toFixed(3));
  put("SJ", q.sj_mean.toFixed(3));
  put("quad_fraction", q.quad_fraction);
  put("corrupted", q.corrupted);
  put("structure_lines", extra.lineCount);
  for (const [key, value] of Object.entries(report.lines)) put(`lines.${key}`, value);
  put("field.singularities", report.field.singularities);
  put("field.index_sum", report.field.index_sum);
  put("edits", extra.edits ?? 0);
  put("edited_lines", extra.editedLines ?? false);
  put("warnings", report.warnings.length);
  for (const w of report.warnings) put(`warning.${w.code}`, w.message);
  for (const s of report.stages) {
    put(`stage.${s.name}`, s.status === "ran" || s.status === "given" ? `${s.status} ${s.ms.toFixed(1)}ms` : s.status);
  }
  if (report.model) {
    put("model.inference_ms", report.model.inference_ms.toFixed(1));
    put("model.workers", report.model.workers);
    put("model.proxy_triangles", report.model.proxy_triangles ?? "none");
  }
  put("backend", extra.backend);
  put("total_ms", extra.totalMs.toFixed(0));
  return lines.join("\n");
}

/** Parses `key=value` lines back into an object (the end-to-end test reads the panel so). */
export function parseStats(text) {
  return Object.fromEntries(
    text.split("\n").filter(Boolean).map((line) => {
      const i = line.indexOf("=");
      return [line.slice(0, i), line.slice(i + 1)];
    }),
  );
}
