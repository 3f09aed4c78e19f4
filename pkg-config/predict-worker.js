// One worker of workers.js: loads the package, then answers each { mesh, options } message
// with { type: "prediction", prediction } (predict's arrays, transferred) or
// { type: "error", message }.
import { predict } from "./index.js";

const port = globalThis.process?.versions?.node ? (await import("node:worker_threads")).parentPort : self;

async function answer({ mesh, options }) {
  try {
    const p = await predict(mesh, options);
    port.postMessage({ type: "prediction", prediction: p }, [p.edgeProbabilities.buffer, p.faceField.buffer, p.edges.buffer]);
  } catch (err) {
    port.postMessage({ type: "error", message: err instanceof Error ? err.message : String(err) });
  }
}

if (port === globalThis.self) port.onmessage = ({ data }) => answer(data);
else port.on("message", answer);
