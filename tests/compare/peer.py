"""Runs one peer remesher on one triangle OBJ and writes its result as OBJ (quads kept).

    python peer.py METHOD INPUT.obj OUTPUT.obj FACES

METHOD: instant-meshes (pure quad), instant-meshes-qd (quad-dominant, the tool's
default), quadriflow.  Prints one JSON line {"seconds": ..., "faces_out": ...} where
seconds is the time of the library call (for Instant Meshes, which only has a\nfile-to-file call that keeps quads, including its own OBJ reading and writing).
run.py calls this in a subprocess with a timeout, so a crash only fails this run.
"""

import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from meshes import read_obj, read_polygons  # noqa: E402

# Settings given to the peers.  Feature handling is switched on where a tool has it,
# as ours detects sharp edges from 30 degrees (the --sharp-angle default).
IM_SETTINGS = dict(crease_angle=30.0, align_to_boundaries=True, deterministic=True)
QF_SETTINGS = dict(seed=0, flag_preserve_sharp=True, flag_preserve_boundary=True,
                   flag_adaptive_scale=False, flag_aggresive_sat=False,
                   flag_minimum_cost_flow=False)


def instant_meshes(src, dst, faces, pure_quad):
    """remesh_file, not remesh: pyinstantmeshes.remesh() reloads Instant Meshes'
    output through a loader that triangulates it, while remesh_file leaves the OBJ
    that Instant Meshes wrote (quads) at dst.  Pure-quad mode subdivides the
    quad-dominant mesh once (4x the faces), so it is asked for faces / 4."""
    import pyinstantmeshes
    target = max(1, faces // 4) if pure_quad else faces
    pyinstantmeshes.remesh_file(src, dst, target_face_count=target, pure_quad=pure_quad,
                                **IM_SETTINGS)


def quadriflow(v, f, faces):
    from pyQuadriFlow.pyQuadriFlow import pyquadriflow
    s = QF_SETTINGS
    out = pyquadriflow(faces, s["seed"], v.tolist(), f.tolist(), s["flag_preserve_sharp"],
                       s["flag_preserve_boundary"], s["flag_adaptive_scale"],
                       s["flag_aggresive_sat"], s["flag_minimum_cost_flow"])
    if out is None:
        raise RuntimeError("pyquadriflow returned nothing")
    return np.asarray(out["vertices"], float), out["faces"]


def clean_face(face):
    """Drops repeated corners (Instant Meshes stores a triangle as a quad with a
    repeated index) and -1 padding."""
    out = []
    for i in face:
        if i < 0:
            continue
        if out and out[-1] == i:
            continue
        out.append(i)
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def main():
    method, src, dst, faces = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    t = time.perf_counter()
    if method in ("instant-meshes", "instant-meshes-qd"):
        # Instant Meshes reads and writes the files itself; its time includes that I/O.
        instant_meshes(src, dst, faces, pure_quad=(method == "instant-meshes"))
        seconds = time.perf_counter() - t
        ov, of = read_polygons(dst)
    elif method == "quadriflow":
        v, f = read_obj(src)
        t = time.perf_counter()
        ov, of = quadriflow(v, f, faces)
        seconds = time.perf_counter() - t
    else:
        raise SystemExit("unknown method %s" % method)
    of = [c for c in (clean_face(face) for face in of) if len(c) >= 3]
    if len(ov) == 0 or len(of) == 0:
        raise SystemExit("%s produced an empty mesh" % method)
    with open(dst, "w") as out:
        out.write("".join("v %.9g %.9g %.9g\n" % tuple(p) for p in ov))
        out.write("".join("f " + " ".join(str(i + 1) for i in face) + "\n" for face in of))
    print(json.dumps({"seconds": seconds, "faces_out": len(of)}))


if __name__ == "__main__":
    main()
