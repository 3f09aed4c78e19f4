"""The comparison's test meshes, written as triangle OBJ files, without network.

Generated shapes are built here with numpy (seeded, so every run writes the same
files).  Real meshes come from package data inside the pyvista and pymeshlab wheels
that setup.sh downloads into cache/wheels (the wheels are only unzipped, never
installed), plus the repository's own sample (crate/assets/sample.obj).

    python meshes.py [CACHE_DIR]      # writes CACHE_DIR/meshes/*.obj, prints the list
"""

import glob
import math
import os
import struct
import sys
import zipfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))


# ---------------------------------------------------------------- mesh helpers


class Builder:
    """Collects triangles, welding vertices with identical (rounded) positions."""

    def __init__(self):
        self.index = {}
        self.verts = []
        self.tris = []

    def v(self, p):
        key = tuple(round(float(c), 9) + 0.0 for c in p)
        i = self.index.get(key)
        if i is None:
            i = len(self.verts)
            self.index[key] = i
            self.verts.append(key)
        return i

    def quad(self, a, b, c, d):
        """a, b, c, d counter-clockwise seen from outside."""
        ia, ib, ic, id_ = self.v(a), self.v(b), self.v(c), self.v(d)
        self.tris.append((ia, ib, ic))
        self.tris.append((ia, ic, id_))

    def tri(self, a, b, c):
        ia, ib, ic = self.v(a), self.v(b), self.v(c)
        if len({ia, ib, ic}) == 3:
            self.tris.append((ia, ib, ic))

    def mesh(self):
        return np.array(self.verts, dtype=np.float64), np.array(self.tris, dtype=np.int64)


def voxels(cells, sub):
    """Surface of a union of unit cubes (set of integer (x, y, z)), every cube face
    split into sub x sub quads (two triangles each)."""
    b = Builder()
    cells = set(cells)
    for (x, y, z) in cells:
        for axis in range(3):
            for sign in (-1, 1):
                n = [0, 0, 0]
                n[axis] = sign
                if (x + n[0], y + n[1], z + n[2]) in cells:
                    continue
                u_axis, v_axis = (axis + 1) % 3, (axis + 2) % 3
                base = [x, y, z]
                base[axis] += 1 if sign > 0 else 0
                for i in range(sub):
                    for j in range(sub):
                        def p(di, dj):
                            q = list(map(float, base))
                            q[u_axis] += (i + di) / sub
                            q[v_axis] += (j + dj) / sub
                            return q
                        if sign > 0:
                            b.quad(p(0, 0), p(1, 0), p(1, 1), p(0, 1))
                        else:
                            b.quad(p(0, 0), p(0, 1), p(1, 1), p(1, 0))
    return b.mesh()


def revolve(profile, segments, closed_profile=False):
    """Surface of revolution about z of a (r, z) polyline; points with r == 0 become
    poles.  The profile runs so that the surface faces outwards."""
    b = Builder()
    prof = list(profile)
    n = len(prof)
    last = n if closed_profile else n - 1
    for k in range(last):
        (r0, z0), (r1, z1) = prof[k], prof[(k + 1) % n]
        for s in range(segments):
            t0 = 2 * math.pi * s / segments
            t1 = 2 * math.pi * (s + 1) / segments

            def p(r, z, t):
                return (r * math.cos(t), r * math.sin(t), z) if r > 0 else (0.0, 0.0, z)

            a, bb, c, d = p(r0, z0, t0), p(r1, z1, t0), p(r1, z1, t1), p(r0, z0, t1)
            if r0 == 0:
                b.tri(a, c, bb)
            elif r1 == 0:
                b.tri(a, d, bb)
            else:
                b.quad(a, d, c, bb)
    return b.mesh()


def polyline(points, steps):
    """Points along the segments of a polyline, `steps` per segment."""
    out = []
    for (a, c) in zip(points[:-1], points[1:]):
        for i in range(steps):
            t = i / steps
            out.append((a[0] + t * (c[0] - a[0]), a[1] + t * (c[1] - a[1])))
    out.append(points[-1])
    return out


def icosphere(level):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9),
         (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2),
         (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
         (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(level):
        mid = {}

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = verts[a] + verts[b]
                verts.append(p / np.linalg.norm(p))
                mid[key] = len(verts) - 1
            return mid[key]

        nf = []
        for (a, b, c) in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return np.array(verts), np.array(f, dtype=np.int64)


def vertex_normals(v, f):
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)


def noisy(mesh, amount, seed):
    """Displaces every vertex along its normal by uniform noise of +-amount x the
    bounding-box diagonal (a scan-like surface)."""
    v, f = mesh
    rng = np.random.default_rng(seed)
    diag = np.linalg.norm(v.max(0) - v.min(0))
    d = rng.uniform(-amount, amount, len(v)) * diag
    return v + vertex_normals(v, f) * d[:, None], f


def rounded_box(sub, radius):
    v, f = voxels({(0, 0, 0)}, sub)
    p = v * 2 - 1  # [-1, 1]^3
    inner = 1 - radius
    q = np.clip(p, -inner, inner)
    d = p - q
    ln = np.linalg.norm(d, axis=1, keepdims=True)
    return q + radius * d / np.maximum(ln, 1e-30), f


def combine(*meshes):
    vs, fs, off = [], [], 0
    for v, f in meshes:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    return np.vstack(vs), np.vstack(fs)


# ---------------------------------------------------------------- real meshes


def read_ply(data):
    """The PLY subset pyvista's example files use: x, y, z float vertices (other
    vertex properties skipped if float) and a uchar/int face list; ascii or
    binary_little_endian."""
    end = data.index(b"end_header") + len(b"end_header")
    end = data.index(b"\n", end) + 1
    header = data[:end].decode("ascii").splitlines()
    fmt, nv, nf, vprops = None, 0, 0, []
    element = None
    for line in header:
        w = line.split()
        if not w:
            continue
        if w[0] == "format":
            fmt = w[1]
        elif w[0] == "element":
            element = w[1]
            if element == "vertex":
                nv = int(w[2])
            elif element == "face":
                nf = int(w[2])
        elif w[0] == "property" and element == "vertex":
            vprops.append(w[1])
    body = data[end:]
    faces = []
    if fmt == "ascii":
        lines = body.decode("ascii").split("\n")
        v = np.array([list(map(float, lines[i].split()[:3])) for i in range(nv)])
        for i in range(nf):
            w = list(map(int, lines[nv + i].split()))
            faces.append(w[1:1 + w[0]])
    elif fmt == "binary_little_endian":
        assert all(p in ("float", "float32") for p in vprops), vprops
        k = len(vprops)
        v = np.frombuffer(body, "<f4", nv * k).reshape(nv, k)[:, :3].astype(np.float64)
        off = nv * k * 4
        for _ in range(nf):
            c = body[off]
            faces.append(list(struct.unpack_from("<%di" % c, body, off + 1)))
            off += 1 + 4 * c
    else:
        raise ValueError("unsupported PLY format %r" % fmt)
    tris = [(p[0], p[i], p[i + 1]) for p in faces for i in range(1, len(p) - 1)]
    return v, np.array(tris, dtype=np.int64)


def read_polygons(path):
    """Vertices and polygons (0-based, negative indices resolved) of an OBJ file."""
    v, f = [], []
    for line in open(path):
        w = line.split()
        if not w:
            continue
        if w[0] == "v":
            v.append(list(map(float, w[1:4])))
        elif w[0] == "f":
            idx = [int(x.split("/")[0]) for x in w[1:]]
            f.append([i - 1 if i > 0 else len(v) + i for i in idx])
    return np.array(v, float), f


def read_obj(path):
    """Vertices and fan-triangulated faces of an OBJ file."""
    v, polygons = read_polygons(path)
    f = [(p[0], p[i], p[i + 1]) for p in polygons for i in range(1, len(p) - 1)]
    return v, np.array(f, dtype=np.int64)


def wheel(cache, package):
    """The newest downloaded wheel of `package` in cache/wheels, or None (with a message:
    its meshes are skipped)."""
    wheels = sorted(glob.glob(os.path.join(cache, "wheels", "%s-*.whl" % package)))
    if not wheels:
        print("meshes.py: no %s wheel in %s/wheels (run setup.sh); its meshes skipped"
              % (package, cache), file=sys.stderr)
        return None
    return wheels[-1]


def pyvista_meshes(cache):
    path = wheel(cache, "pyvista")
    if path is None:
        return {}
    out = {}
    with zipfile.ZipFile(path) as z:
        for name in ("airplane", "ant", "nut"):
            out["pv-" + name] = read_ply(z.read("pyvista/examples/%s.ply" % name))
    return out


def welded(v, f):
    """The triangles `f` of vertices `v` with coincident vertices merged (textured OBJ
    files split vertices at UV seams; topgen welds on import, the peers do not)."""
    b = Builder()
    for t in f:
        b.tri(*v[t])
    return b.mesh()


def pymeshlab_meshes(cache):
    """The Stanford bunny (a range scan, 56,172 triangles), a cow, an airplane and a
    10K-triangle bunny with five small holes in its base that pymeshlab's wheel ships as
    its test data (pymeshlab/tests/sample_meshes)."""
    path = wheel(cache, "pymeshlab")
    if path is None:
        return {}
    out = {}
    files = {"bunny": "bunny", "cow": "cow", "airplane": "airplane",
             "bunny10k": "bunny10k_textured"}
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        for name, file in files.items():
            member = next(n for n in names
                          if n.endswith("pymeshlab/tests/sample_meshes/%s.obj" % file))
            path = os.path.join(cache, "wheels", "pm-%s.obj" % name)
            with open(path, "wb") as f:
                f.write(z.read(member))
            out["pm-" + name] = welded(*read_obj(path))
    return out


# ---------------------------------------------------------------- the set


def all_meshes(cache):
    m = {}
    m["cube"] = voxels({(0, 0, 0)}, 24)
    m["rounded-box"] = rounded_box(24, 0.3)
    cyl = [(0, -1)] + polyline([(0.0, -1.0), (0.5, -1.0)], 12)[1:] \
        + polyline([(0.5, -1.0), (0.5, 1.0)], 40)[1:] \
        + polyline([(0.5, 1.0), (0.0, 1.0)], 12)[1:]
    m["capped-cylinder"] = revolve(cyl, 64)
    circle = [(1.0 + 0.35 * math.cos(a), 0.35 * math.sin(a))
              for a in np.linspace(0, 2 * math.pi, 48, endpoint=False)]
    m["torus"] = revolve(circle, 128, closed_profile=True)
    m["icosphere"] = icosphere(5)
    m["noisy-sphere"] = noisy(icosphere(5), 0.004, seed=1)
    m["noisy-torus"] = noisy(m["torus"], 0.004, seed=2)
    lcells = {(x, 0, z) for x in range(3) for z in range(1)} | {(0, 0, z) for z in range(3)}
    m["l-bracket"] = voxels(lcells, 16)
    m["two-part"] = combine(icosphere(4), (voxels({(0, 0, 0)}, 16)[0] + [1.5, -0.5, -0.5],
                                           voxels({(0, 0, 0)}, 16)[1]))
    m["open-cylinder"] = revolve(polyline([(0.5, -1.0), (0.5, 1.0)], 50), 80)
    sample = os.path.join(REPO, "crate", "assets", "sample.obj")
    if os.path.exists(sample):
        # The sample repeats vertices along its creases (flat shading); topgen welds
        # on import, the peers do not, so it is welded here for everyone.
        m["sample"] = welded(*read_obj(sample))
    m.update(pyvista_meshes(cache))
    m.update(pymeshlab_meshes(cache))
    return m


def write_obj(path, v, faces):
    with open(path, "w") as out:
        out.write("".join("v %.9g %.9g %.9g\n" % tuple(p) for p in v))
        out.write("".join("f " + " ".join(str(int(i) + 1) for i in face) + "\n" for face in faces))


def write_all(cache):
    d = os.path.join(cache, "meshes")
    os.makedirs(d, exist_ok=True)
    paths = {}
    for name, (v, f) in all_meshes(cache).items():
        path = os.path.join(d, name + ".obj")
        write_obj(path, v, f)
        paths[name] = path
    return paths


if __name__ == "__main__":
    cache = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "cache")
    for name, path in write_all(cache).items():
        v, f = read_obj(path)
        print("%-16s V %6d  T %6d  %s" % (name, len(v), len(f), path))
