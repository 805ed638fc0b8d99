#!/usr/bin/env python3
"""An independent subdivider (Catmull-Clark, bilinear, Loop) for the synchronisation tests (plain Python, no numpy).

Written from the published rules, sharing no code with cagemark or OpenSubdiv, so a suspect made
with it is what a foreign tool would hand the verifier:

  * Catmull-Clark (1978) face, edge and vertex points; sharp and semi-sharp creases after
    DeRose, Kass & Truong (1998): a crease of sharpness s uses the sharp rules while s >= 1,
    blends sharp and smooth rules by s when 0 < s < 1, and is s - 1 one level down; boundary
    edges are infinitely sharp and a boundary vertex of one face is a corner (OpenSubdiv's
    "edge and corner" boundary interpolation); `t corner` tags make corners.
  * --scheme bilinear: the cage's polygons split uniformly (face centroid, edge midpoints, the
    vertices kept), as a DCC tool's "simple" subdivision; --scheme loop: Loop (1987) on the
    cage triangulated (shorter diagonal), with Loop's weights (edge 3/8, 3/8, 1/8, 1/8; vertex
    beta = (5/8 - (3/8 + cos(2 pi / n) / 4)^2) / n), boundaries by the cubic B-spline rules
    (edge midpoints, vertex (a + 6 v + b) / 8); creases and corners are not honoured.
  * --smooth N [--smooth-factor F]: N passes of uniform Laplacian smoothing after subdivision,
    each vertex moved by F towards the mean of its edge neighbours (a DCC smoothing modifier).
  * --limit: every vertex of the last level is moved to the limit surface: smooth vertex of
    valence n: (n^2 v + 4 sum(e_i) + sum(f_i)) / (n (n + 5)) (Halstead et al. 1993); crease
    vertex: (a + 4 v + b) / 6 (the cubic B-spline limit); corner: v.
  * its own vertex order (face points, then edge points, then vertex points: OpenSubdiv numbers
    vertex points first), optionally shuffled; triangulation along the shorter diagonal;
    optional random rotation + uniform scale + translation, and uniform noise.
  * writes OBJ (text), PLY (binary little-endian, float32) or GLB (glTF 2.0 binary, float32
    positions, uint32 indices), chosen by the output's extension.

  independent_subdiv.py IN.obj OUT.{obj,ply,glb} --levels N [--scheme catmark|bilinear|loop]
      [--limit] [--triangulate] [--ignore-creases] [--smooth N [--smooth-factor F]] [--shuffle SEED] [--similarity SEED] [--noise FRACTION --seed SEED]
"""
import argparse
import json
import math
import random
import struct
import sys


def read_obj(path):
    verts, faces, creases, corners = [], [], {}, {}
    for line in open(path):
        t = line.split()
        if not t:
            continue
        if t[0] == "v":
            verts.append([float(x) for x in t[1:4]])
        elif t[0] == "f":
            faces.append([int(x.split("/")[0]) - 1 for x in t[1:]])
        elif t[0] == "t" and len(t) >= 3:
            ni, nf = [int(x) for x in t[2].split("/")[:2]]
            ints = [int(x) for x in t[3:3 + ni]]
            floats = [float(x) for x in t[3 + ni:3 + ni + nf]]
            if t[1] == "crease":
                for k in range(len(ints) - 1):
                    s = floats[min(k, len(floats) - 1)]
                    creases[frozenset((ints[k], ints[k + 1]))] = s
            elif t[1] == "corner":
                for k, v in enumerate(ints):
                    corners[v] = floats[min(k, len(floats) - 1)]
    return verts, faces, creases, corners


def add(a, b):
    return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]


def mul(a, s):
    return [a[0] * s, a[1] * s, a[2] * s]


def lerp(a, b, w):  # (1 - w) a + w b
    return [a[k] + w * (b[k] - a[k]) for k in range(3)]


def mean(points):
    s = [0.0, 0.0, 0.0]
    for p in points:
        s = add(s, p)
    return mul(s, 1.0 / len(points))


def edges_of(faces):
    """Edge -> list of (face, position) and vertex -> incident edges / faces."""
    edge_faces, vert_faces, vert_edges = {}, {}, {}
    for fi, f in enumerate(faces):
        for k, v in enumerate(f):
            e = frozenset((v, f[(k + 1) % len(f)]))
            edge_faces.setdefault(e, []).append(fi)
            vert_faces.setdefault(v, []).append(fi)
    for e in edge_faces:
        for v in e:
            vert_edges.setdefault(v, []).append(e)
    return edge_faces, vert_faces, vert_edges


def sharpness(e, edge_faces, creases):
    return math.inf if len(edge_faces[e]) == 1 else creases.get(e, 0.0)


def vertex_rule(v, vert_edges, vert_faces, edge_faces, creases, corners, shift=0.0):
    """'smooth', 'crease' (with its two crease neighbours) or 'corner' for sharpnesses - shift."""
    sharp = [e for e in vert_edges.get(v, []) if sharpness(e, edge_faces, creases) - shift > 0]
    boundary_corner = len(vert_faces.get(v, [])) == 1
    if corners.get(v, 0.0) - shift > 0 or boundary_corner or len(sharp) > 2:
        return "corner", sharp
    if len(sharp) == 2:
        return "crease", sharp
    return "smooth", sharp


def subdivide(verts, faces, creases, corners):
    edge_faces, vert_faces, vert_edges = edges_of(faces)
    face_pts = [mean([verts[v] for v in f]) for f in faces]
    edge_list = sorted(edge_faces, key=lambda e: tuple(sorted(e)))
    edge_index, edge_pts = {}, []
    for e in edge_list:
        a, b = sorted(e)
        mid = mean([verts[a], verts[b]])
        s = sharpness(e, edge_faces, creases)
        if s >= 1:
            p = mid
        else:
            smooth = mean([verts[a], verts[b]] + [face_pts[f] for f in edge_faces[e]])
            p = lerp(smooth, mid, s)
        edge_index[e] = len(edge_pts)
        edge_pts.append(p)
    vert_pts = []
    for v in range(len(verts)):
        if v not in vert_faces:
            vert_pts.append(verts[v])
            continue
        def rule_position(rule, sharp):
            if rule == "corner":
                return verts[v]
            if rule == "crease":
                others = [next(iter(e - {v})) for e in sharp]
                return mul(add(add(verts[others[0]], verts[others[1]]), mul(verts[v], 6)), 1.0 / 8)
            n = len(vert_edges[v])
            q = mean([face_pts[f] for f in vert_faces[v]])
            r = mean([mean([verts[a] for a in e]) for e in vert_edges[v]])
            return mul(add(add(q, mul(r, 2)), mul(verts[v], n - 3)), 1.0 / n)
        rule, sharp = vertex_rule(v, vert_edges, vert_faces, edge_faces, creases, corners)
        p = rule_position(rule, sharp)
        child_rule, child_sharp = vertex_rule(v, vert_edges, vert_faces, edge_faces, creases, corners, 1.0)
        if child_rule != rule:  # a semi-sharp feature fades out: blend by its fractional sharpness
            ss = [min(1.0, sharpness(e, edge_faces, creases)) for e in sharp] + \
                 ([min(1.0, corners[v])] if corners.get(v, 0.0) > 0 else [])
            w = sum(ss) / len(ss) if ss else 1.0
            p = lerp(rule_position(child_rule, child_sharp), p, w)
        vert_pts.append(p)
    # New numbering: face points, edge points, vertex points.
    nf, ne = len(face_pts), len(edge_pts)
    new_verts = face_pts + edge_pts + vert_pts
    new_faces, new_creases, new_corners = [], {}, {}
    for fi, f in enumerate(faces):
        n = len(f)
        for k in range(n):
            v, nxt, prv = f[k], f[(k + 1) % n], f[(k - 1) % n]
            e_next = nf + edge_index[frozenset((v, nxt))]
            e_prev = nf + edge_index[frozenset((prv, v))]
            new_faces.append([nf + ne + v, e_next, fi, e_prev])
    for e, s in creases.items():
        if e in edge_index and s > 1:
            a, b = sorted(e)
            m = nf + edge_index[e]
            new_creases[frozenset((nf + ne + a, m))] = s - 1
            new_creases[frozenset((m, nf + ne + b))] = s - 1
    for v, s in corners.items():
        if s > 1:
            new_corners[nf + ne + v] = s - 1
    return new_verts, new_faces, new_creases, new_corners


def subdivide_bilinear(verts, faces):
    """Uniform bilinear split: face centroid, edge midpoints, vertices kept; quads around each corner."""
    edge_faces, _, _ = edges_of(faces)
    face_pts = [mean([verts[v] for v in f]) for f in faces]
    edge_list = sorted(edge_faces, key=lambda e: tuple(sorted(e)))
    edge_index = {e: i for i, e in enumerate(edge_list)}
    edge_pts = [mean([verts[v] for v in e]) for e in edge_list]
    nf, ne = len(face_pts), len(edge_pts)
    new_faces = []
    for fi, f in enumerate(faces):
        n = len(f)
        for k in range(n):
            v, nxt, prv = f[k], f[(k + 1) % n], f[(k - 1) % n]
            new_faces.append([nf + ne + v, nf + edge_index[frozenset((v, nxt))], fi,
                              nf + edge_index[frozenset((prv, v))]])
    return face_pts + edge_pts + [list(p) for p in verts], new_faces


def subdivide_loop(verts, tris):
    """One Loop step of a triangle mesh: vertex points first (same index), then edge points."""
    edge_faces, vert_faces, vert_edges = edges_of(tris)
    edge_list = sorted(edge_faces, key=lambda e: tuple(sorted(e)))
    edge_index = {e: i for i, e in enumerate(edge_list)}
    edge_pts = []
    for e in edge_list:
        a, b = sorted(e)
        fs = edge_faces[e]
        if len(fs) != 2:
            edge_pts.append(mean([verts[a], verts[b]]))
            continue
        opp = [next(v for v in tris[f] if v != a and v != b) for f in fs]
        edge_pts.append(add(mul(add(verts[a], verts[b]), 3.0 / 8), mul(add(verts[opp[0]], verts[opp[1]]), 1.0 / 8)))
    vert_pts = []
    for v in range(len(verts)):
        es = vert_edges.get(v, [])
        if not es:
            vert_pts.append(list(verts[v]))
            continue
        boundary = [e for e in es if len(edge_faces[e]) != 2]
        if boundary:
            if len(boundary) == 2:
                o = [next(iter(e - {v})) for e in boundary]
                vert_pts.append(mul(add(add(verts[o[0]], verts[o[1]]), mul(verts[v], 6)), 1.0 / 8))
            else:
                vert_pts.append(list(verts[v]))
            continue
        n = len(es)
        beta = (5.0 / 8 - (3.0 / 8 + math.cos(2 * math.pi / n) / 4) ** 2) / n
        ring = [0.0, 0.0, 0.0]
        for e in es:
            ring = add(ring, verts[next(iter(e - {v}))])
        vert_pts.append(add(mul(verts[v], 1 - n * beta), mul(ring, beta)))
    nv = len(verts)
    new_tris = []
    for t in tris:
        a, b, c = t
        ab, bc, ca = (nv + edge_index[frozenset(p)] for p in ((a, b), (b, c), (c, a)))
        new_tris += [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
    return vert_pts + edge_pts, new_tris


def smooth(verts, faces, passes, factor):
    """Uniform Laplacian smoothing: each vertex moved by `factor` towards its edge neighbours' mean."""
    nbrs = [set() for _ in verts]
    for f in faces:
        for k in range(len(f)):
            a, b = f[k], f[(k + 1) % len(f)]
            nbrs[a].add(b)
            nbrs[b].add(a)
    for _ in range(passes):
        verts = [lerp(p, mean([verts[q] for q in nbrs[i]]), factor) if nbrs[i] else p for i, p in enumerate(verts)]
    return verts


def limit_positions(verts, faces, creases, corners):
    """Vertices of an all-quad Catmull-Clark mesh moved to the limit surface."""
    edge_faces, vert_faces, vert_edges = edges_of(faces)
    out = []
    for v in range(len(verts)):
        if v not in vert_faces:
            out.append(verts[v])
            continue
        rule, sharp = vertex_rule(v, vert_edges, vert_faces, edge_faces, creases, corners)
        if rule == "corner":
            out.append(verts[v])
        elif rule == "crease":
            a, b = [next(iter(e - {v})) for e in sharp]
            out.append(mul(add(add(verts[a], verts[b]), mul(verts[v], 4)), 1.0 / 6))
        else:
            n = len(vert_edges[v])
            e_sum = [0.0, 0.0, 0.0]
            for e in vert_edges[v]:
                e_sum = add(e_sum, verts[next(iter(e - {v}))])
            f_sum = [0.0, 0.0, 0.0]
            for fi in vert_faces[v]:
                f = faces[fi]
                f_sum = add(f_sum, verts[f[(f.index(v) + 2) % 4]])  # the diagonal corner
            out.append(mul(add(add(mul(verts[v], n * n), mul(e_sum, 4)), f_sum), 1.0 / (n * (n + 5))))
    return out


def triangulate(verts, faces):
    tris = []
    for f in faces:
        if len(f) == 4:
            d02 = sum((verts[f[0]][k] - verts[f[2]][k]) ** 2 for k in range(3))
            d13 = sum((verts[f[1]][k] - verts[f[3]][k]) ** 2 for k in range(3))
            if d02 <= d13:
                tris += [[f[0], f[1], f[2]], [f[0], f[2], f[3]]]
            else:
                tris += [[f[1], f[2], f[3]], [f[1], f[3], f[0]]]
        else:
            tris += [[f[0], f[k], f[k + 1]] for k in range(1, len(f) - 1)]
    return tris


def random_rotation(rng):
    q = [rng.gauss(0, 1) for _ in range(4)]
    n = math.sqrt(sum(x * x for x in q))
    w, x, y, z = [c / n for c in q]
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def write_obj(path, verts, faces):
    with open(path, "w") as f:
        f.write("# independent_subdiv.py\n")
        for p in verts:
            f.write("v %.9g %.9g %.9g\n" % tuple(p))
        for face in faces:
            f.write("f " + " ".join(str(v + 1) for v in face) + "\n")


def write_ply(path, verts, faces):
    with open(path, "wb") as f:
        f.write(("ply\nformat binary_little_endian 1.0\ncomment independent_subdiv.py\n"
                 "element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
                 "element face %d\nproperty list uchar int vertex_indices\nend_header\n"
                 % (len(verts), len(faces))).encode())
        for p in verts:
            f.write(struct.pack("<3f", *p))
        for face in faces:
            f.write(struct.pack("<B%di" % len(face), len(face), *face))


def write_glb(path, verts, tris):
    pos = b"".join(struct.pack("<3f", *p) for p in verts)
    idx = b"".join(struct.pack("<3I", *t) for t in tris)
    lo = [min(struct.unpack("<f", struct.pack("<f", p[k]))[0] for p in verts) for k in range(3)]
    hi = [max(struct.unpack("<f", struct.pack("<f", p[k]))[0] for p in verts) for k in range(3)]
    doc = {
        "asset": {"version": "2.0", "generator": "independent_subdiv.py"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "suspect"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(verts), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5125, "count": 3 * len(tris), "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos), "target": 34962},
                        {"buffer": 0, "byteOffset": len(pos), "byteLength": len(idx), "target": 34963}],
        "buffers": [{"byteLength": len(pos) + len(idx)}],
    }
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    binary = pos + idx
    binary += b"\0" * ((4 - len(binary) % 4) % 4)
    with open(path, "wb") as f:
        f.write(struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(binary)))
        f.write(struct.pack("<II", len(js), 0x4E4F534A) + js)
        f.write(struct.pack("<II", len(binary), 0x004E4942) + binary)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--levels", type=int, required=True)
    ap.add_argument("--scheme", choices=["catmark", "bilinear", "loop"], default="catmark")
    ap.add_argument("--smooth", type=int, default=0)
    ap.add_argument("--smooth-factor", type=float, default=0.5)
    ap.add_argument("--limit", action="store_true")
    ap.add_argument("--triangulate", action="store_true")
    ap.add_argument("--ignore-creases", action="store_true")
    ap.add_argument("--shuffle", type=int)
    ap.add_argument("--similarity", type=int)
    ap.add_argument("--noise", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    verts, faces, creases, corners = read_obj(a.input)
    if a.ignore_creases:
        creases, corners = {}, {}
    if a.scheme == "loop":
        faces = triangulate(verts, faces)
    for _ in range(a.levels):
        if a.scheme == "bilinear":
            verts, faces = subdivide_bilinear(verts, faces)
        elif a.scheme == "loop":
            verts, faces = subdivide_loop(verts, faces)
        else:
            verts, faces, creases, corners = subdivide(verts, faces, creases, corners)
    if a.limit and a.scheme != "catmark":
        sys.exit("--limit is for --scheme catmark only")
    if a.smooth > 0:
        verts = smooth(verts, faces, a.smooth, a.smooth_factor)
    if a.limit:
        if a.levels < 1:
            sys.exit("--limit needs --levels >= 1 (the limit rules here are for quads)")
        verts = limit_positions(verts, faces, creases, corners)
    if a.triangulate or a.output.endswith(".glb"):
        faces = triangulate(verts, faces)
    if a.shuffle is not None:
        rng = random.Random(a.shuffle)
        perm = list(range(len(verts)))
        rng.shuffle(perm)  # old index -> new index
        new = [None] * len(verts)
        for old, nw in enumerate(perm):
            new[nw] = verts[old]
        verts = new
        faces = [[perm[v] for v in f] for f in faces]
        rng.shuffle(faces)
        faces = [f[k:] + f[:k] for f in faces for k in [rng.randrange(len(f))]]
    if a.noise > 0:
        rng = random.Random(a.seed)
        side = max(max(p[k] for p in verts) - min(p[k] for p in verts) for k in range(3))
        verts = [[p[k] + rng.uniform(-a.noise, a.noise) * side for k in range(3)] for p in verts]
    if a.similarity is not None:
        rng = random.Random(a.similarity)
        r = random_rotation(rng)
        s = rng.uniform(0.3, 3.0)
        t = [rng.uniform(-5, 5) for _ in range(3)]
        verts = [[s * sum(r[i][k] * p[k] for k in range(3)) + t[i] for i in range(3)] for p in verts]
    if a.output.endswith(".obj"):
        write_obj(a.output, verts, faces)
    elif a.output.endswith(".ply"):
        write_ply(a.output, verts, faces)
    elif a.output.endswith(".glb"):
        write_glb(a.output, verts, faces)
    else:
        sys.exit("output must end in .obj, .ply or .glb")
    print("%d vertices, %d faces" % (len(verts), len(faces)))


if __name__ == "__main__":
    main()
