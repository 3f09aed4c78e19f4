"""Compares topgen with Instant Meshes and QuadriFlow on the same meshes at the same
target face count, measuring every output with the same tool (`topgen eval`).

    tests/compare/setup.sh                 # once: venv, peers, pyvista wheel, topgen
    tests/compare/.venv/bin/python tests/compare/run.py [--faces 5000 ...]
        [--meshes cube,torus] [--methods topgen,quadriflow] [--timeout 300]
        [--json results.json]

Prints a Markdown table and a per-method summary.  Every remesher runs in its own
subprocess with a timeout; a crash, a timeout, an error or an output that
`topgen eval` cannot read counts as "failed".
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import meshes  # noqa: E402

METHODS = ["topgen", "instant-meshes", "instant-meshes-qd", "quadriflow"]


def run(cmd, timeout):
    """(returncode or 'timeout', stdout, stderr, wall seconds)."""
    t = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stdout, p.stderr, time.perf_counter() - t
    except subprocess.TimeoutExpired:
        return "timeout", "", "", time.perf_counter() - t


def why(rc, stderr):
    if rc == "timeout":
        return "timeout"
    if isinstance(rc, int) and rc < 0:
        return "crashed (signal %d)" % -rc
    last = [l for l in stderr.strip().splitlines() if l.strip()]
    msg = last[-1] if last else ""
    return ("exit %s: %s" % (rc, msg[:120])).rstrip(": ")


def remesh(method, topgen, src, dst, faces, timeout):
    """Returns (seconds, None) or (None, failure reason)."""
    if os.path.exists(dst):
        os.remove(dst)
    if method == "topgen":
        rc, out, err, wall = run([topgen, "remesh", src, "-o", dst, "--faces", str(faces),
                                  "--json"], timeout)
        if rc != 0:
            return None, why(rc, err)
        with open(dst + ".json", "w") as report:  # topgen's own report, for diagnosis
            report.write(out)
        return wall, None
    rc, out, err, wall = run([sys.executable, os.path.join(HERE, "peer.py"), method, src, dst,
                              str(faces)], timeout)
    if rc != 0:
        return None, why(rc, err)
    try:
        return json.loads(out.strip().splitlines()[-1])["seconds"], None
    except (ValueError, KeyError, IndexError):
        return wall, None


def evaluate(topgen, src, dst, timeout):
    rc, out, err, _ = run([topgen, "eval", src, dst, "--json"], timeout)
    if rc != 0:
        return None, "eval " + why(rc, err)
    return json.loads(out), None


def corruption_reason(q):
    c = q["corruption"]
    parts = []
    names = [("non_manifold_edges", "non-manifold edges"),
             ("non_manifold_vertices", "non-manifold vertices"),
             ("inconsistent_edges", "inconsistent edges"),
             ("degenerate_faces", "degenerate faces"),
             ("flipped_faces", "flipped faces"),
             ("lost_components", "lost components")]
    for key, label in names:
        if c.get(key):
            parts.append("%d %s" % (c[key], label))
    if c["input_boundary_loops"] != c["output_boundary_loops"]:
        parts.append("boundary loops %d->%d" % (c["input_boundary_loops"],
                                                c["output_boundary_loops"]))
    return ", ".join(parts)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--faces", type=int, nargs="+", default=[5000])
    ap.add_argument("--meshes", default="", help="comma-separated names (default: all)")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--timeout", type=float, default=300)
    ap.add_argument("--topgen", default=os.path.join(REPO, "target", "release", "topgen"))
    ap.add_argument("--cache", default=os.path.join(HERE, "cache"))
    ap.add_argument("--out", default=os.path.join(HERE, "out"))
    ap.add_argument("--json", help="also write all results to this JSON file")
    args = ap.parse_args()

    if not os.path.exists(args.topgen):
        sys.exit("no %s: build it with cargo build --release -p topgen" % args.topgen)
    methods = args.methods.split(",")
    paths = meshes.write_all(args.cache)
    if args.meshes:
        wanted = args.meshes.split(",")
        paths = {k: v for k, v in paths.items() if k in wanted}
    os.makedirs(args.out, exist_ok=True)

    rows = []
    for faces in args.faces:
        for name, src in paths.items():
            for method in methods:
                dst = os.path.join(args.out, "%s-%d-%s.obj" % (name, faces, method))
                seconds, fail = remesh(method, args.topgen, src, dst, faces, args.timeout)
                q = None
                if fail is None:
                    q, fail = evaluate(args.topgen, src, dst, args.timeout)
                row = dict(mesh=name, faces_target=faces, method=method, seconds=seconds,
                           failed=fail, quality=q)
                rows.append(row)
                print(format_row(row), file=sys.stderr, flush=True)

    print_table(rows, methods, args.faces)
    if args.json:
        with open(args.json, "w") as out:
            json.dump(rows, out, indent=1)


def format_row(r):
    q = r["quality"]
    head = "| %s | %s |" % (r["mesh"] + ("" if r["faces_target"] == 5000 else
                                         " @%d" % r["faces_target"]), r["method"])
    if r["failed"]:
        return head + " – | – | – | – | – | – | **failed**: %s | %s |" % (
            r["failed"], "%.2f" % r["seconds"] if r["seconds"] is not None else "–")
    corrupt = "**yes**: " + corruption_reason(q) if q["corrupted"] else "no"
    return head + " %d | %d | %.1f | %d | %.3f | %.3f | %s | %.2f |" % (
        q["vertices"], q["faces"], 100 * q["quad_fraction"], q["irregular"],
        q["chamfer_e5"], q["sj_mean"], corrupt, r["seconds"])


def print_table(rows, methods, faces_list):
    print("| mesh | method | V | F | quads % | I | CD ×1e-5 | SJ | corrupted | time s |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---|---:|")
    for r in rows:
        print(format_row(r))
    print()
    for faces in faces_list:
        for m in methods:
            rs = [r for r in rows if r["method"] == m and r["faces_target"] == faces]
            ok = [r for r in rs if not r["failed"]]
            failed = len(rs) - len(ok)
            corrupted = sum(1 for r in ok if r["quality"]["corrupted"])
            med_i = statistics.median([r["quality"]["irregular"] for r in ok]) if ok else "–"
            med_t = "%.2f s" % statistics.median([r["seconds"] for r in ok]) if ok else "–"
            print("- **%s** @%d faces: broken %d of %d (failed %d, corrupted %d), "
                  "median I %s, median time %s" % (m, faces, failed + corrupted, len(rs),
                                                   failed, corrupted, med_i, med_t))


if __name__ == "__main__":
    main()
