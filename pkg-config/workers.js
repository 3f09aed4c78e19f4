// The network on several cores from wasm, which has no threads: one mesh's queries are
// split into equal shares (whole chunks of the decoder, `options.part`), each decoded by
// `predict` in its own worker (Web Workers in a browser, worker threads in node; each
// loads the package and runs Sharp Edge Sampling, the queries and the encoder itself),
// and the shares concatenated in order are the one-process prediction bit for bit.

const inNode = Boolean(globalThis.process?.versions?.node);

/** Starts one worker running predict-worker.js. */
async function startWorker() {
  const url = new URL("./predict-worker.js", import.meta.url);
  if (inNode) {
    const { Worker } = await import("node:worker_threads");
    return new Worker(url);
  }
  return new Worker(url, { type: "module" });
}

/** Sends `message` to `worker` and resolves to its one reply's prediction (rejects with its error). */
function ask(worker, message) {
  return new Promise((resolve, reject) => {
    const reply = (data) =>
      data?.type === "prediction" ? resolve(data.prediction) : reject(new Error(data?.message ?? "a predict worker failed"));
    const failed = (err) => reject(new Error(`a predict worker failed: ${err?.message ?? err}`));
    if (inNode) {
      worker.once("message", reply);
      worker.once("error", failed);
    } else {
      worker.onmessage = ({ data }) => reply(data);
      worker.onerror = (event) => {
        event.preventDefault();
        failed(event);
      };
    }
    worker.postMessage(message);
  });
}

/** The shares' arrays concatenated, checked to cover every edge and face once, in order. */
function concatenate(shares) {
  const join = (key, range, width) => {
    let end = 0;
    for (const s of shares) {
      if (s[range][0] !== end || s[key].length !== (s[range][1] - s[range][0]) * width) {
        throw new Error(`the predict shares do not tile the mesh's ${range}`);
      }
      end = s[range][1];
    }
    const out = new Float32Array(end * width);
    for (const s of shares) out.set(s[key], s[range][0] * width);
    return out;
  };
  return { edgeProbabilities: join("edgeProbabilities", "edgeRange", 1), faceField: join("faceField", "faceRange", 4) };
}

/**
 * The network's prediction on `mesh` (TriangleArrays: a result's `input`, or `importMesh`'s)
 * decoded by `workers` workers at once with `options` (`backend`, `weights`, `seed`, ...);
 * `report.model.inference_ms` is the wall time of all of it, workers' start included. On a
 * mesh dense for `options`' density the arrays are of the coarser proxy the network reads
 * (`edges` are its edges, `model.proxy_triangles` its size); `remesh` with
 * `options.prediction` carries them back to the mesh.
 */
export async function predictInWorkers(mesh, options, workers) {
  const count = Math.max(1, Math.floor(workers));
  const t0 = performance.now();
  const started = [];
  try {
    for (let i = 0; i < count; i++) started.push(await startWorker());
    const arrays = { positions: mesh.positions, indices: mesh.indices };
    const shares = await Promise.all(started.map((worker, index) => ask(worker, { mesh: arrays, options: { ...options, part: { index, count } } })));
    const { edgeProbabilities, faceField } = concatenate(shares);
    return {
      edgeProbabilities,
      faceField,
      edges: shares[0].edges,
      edgeRange: [0, edgeProbabilities.length],
      faceRange: [0, faceField.length / 4],
      model: { backend: shares[0].model.backend, inference_ms: performance.now() - t0, workers: count, proxy_triangles: shares[0].model.proxy_triangles },
    };
  } finally {
    for (const worker of started) worker.terminate();
  }
}
