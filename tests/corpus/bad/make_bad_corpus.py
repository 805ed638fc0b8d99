#!/usr/bin/env python3
"""Writes the bad-input corpus of tests/test_bad_corpus.cpp into this folder: malformed and
adversarial files, every byte made here (no third-party data). The exact error each must give
(exit code and a message substring) is in expected.json, which this script does not touch:
the expectations are written by hand, from the documented behaviour.

Draco files come from Debian's `draco_encoder` run on cages made here; the record files need
a record made by `cagemark embed` (pass --cagemark PATH; without it they are left as they are).
Deterministic: running it again gives the same bytes (given the same draco_encoder).

Usage: tests/corpus/bad/make_bad_corpus.py [--cagemark build/tools/cagemark]
"""
import argparse
import base64
import json
import os
import struct
import subprocess
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
KEY = b"bad-corpus-test-key-0123456789"  # also in tests/test_bad_corpus.cpp


def write(name, data):
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data)


# ---- a small valid closed cage: an octahedron (6 vertices, 8 triangles) -------------------
OCTA_V = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
OCTA_F = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]


def obj(verts, faces, extra=""):
    s = "".join("v %r %r %r\n" % tuple(float(c) for c in v) for v in verts)
    s += "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in faces)
    return s + extra


def cage_files():
    write("obj_index_out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    write("obj_index_zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")
    write("obj_relative_index_before_first.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -7\n")
    write("obj_nan_position.obj", obj([(float("nan"), 0, 0)] + OCTA_V[1:], OCTA_F).replace("nan", "NaN"))
    write("obj_inf_position.obj", obj(OCTA_V, OCTA_F).replace("v 1.0 0.0 0.0", "v 1e999 0.0 0.0"))
    write("obj_degenerate_face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n")
    write("obj_two_vertex_face.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n")
    # Three triangles on one edge (0, 1).
    write("obj_nonmanifold_edge.obj",
          obj([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)], [(0, 1, 2), (1, 0, 3), (0, 1, 4)]))
    # Two triangles touching at one vertex only (a bow-tie).
    write("obj_bowtie_vertex.obj",
          obj([(0, 0, 0), (1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0)], [(0, 1, 2), (0, 3, 4)]))
    # The octahedron with one face flipped.
    flipped = list(OCTA_F)
    flipped[0] = (0, 4, 2)
    write("obj_inconsistent_orientation.obj", obj(OCTA_V, flipped))
    write("obj_isolated_vertex.obj", obj(OCTA_V + [(5, 5, 5)], OCTA_F))
    write("obj_binary_garbage.obj", b"v 0 0 0\nv 1 0 \x00\x01\x02 0\nf 1 2 3\n")
    write("obj_line_continuation.obj", "v 0 0 0 \\\n 1\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    write("obj_bad_crease_tag.obj", obj(OCTA_V, OCTA_F, "t crease 2/1/0 0 99 2.0\n"))
    write("obj_only_points.obj", obj(OCTA_V, []))
    # Within every byte limit, over --max-vertices (the manifest passes a small limit).
    write("obj_over_vertex_limit.obj", obj(OCTA_V, OCTA_F))

    write("off_huge_count.off", "OFF\n1000000000 1000000000 0\n0 0 0\n")
    write("off_truncated.off", "OFF\n6 8 0\n1 0 0\n-1 0 0\n0 1 0\n")
    write("off_index_out_of_range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")
    write("off_binary.off", "OFF BINARY\n3 1 0\n")

    # PLY: a binary header declaring 4e9 vertices over 12 bytes of body.
    write("ply_huge_count.ply",
          b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
          b"property float x\nproperty float y\nproperty float z\nend_header\n" + b"\0" * 12)
    body = b"".join(struct.pack("<3f", *v) for v in OCTA_V)
    faces = b"".join(struct.pack("<B3i", 3, *f) for f in OCTA_F)
    header = (b"ply\nformat binary_little_endian 1.0\nelement vertex 6\nproperty float x\n"
              b"property float y\nproperty float z\nelement face 8\n"
              b"property list uchar int vertex_indices\nend_header\n")
    write("ply_truncated_binary.ply", header + body + faces[:-7])
    write("ply_face_count_255.ply", header + body + b"\xff" + faces[1:])
    # A PLY point cloud: vertices and no faces.
    write("ply_point_cloud.ply",
          b"ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\n"
          b"property float z\nend_header\n" + "".join("%d %d %d\n" % v for v in OCTA_V).encode())


# ---- glTF / GLB ------------------------------------------------------------------------------
def gltf_doc(positions, indices, mode=4, count=None, index_count=None, uri=None, byte_length=None,
             index_max=None):
    pos = b"".join(struct.pack("<3f", *p) for p in positions)
    idx = b"".join(struct.pack("<H", i) for i in indices)
    while len(idx) % 4:
        idx += b"\0"
    buf = pos + idx
    doc = {
        "asset": {"version": "2.0", "generator": "cagemark bad corpus"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "m", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": mode}]}],
        "buffers": [{"byteLength": len(buf) if byte_length is None else byte_length,
                     "uri": uri if uri is not None else
                     "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos), "target": 34962},
                        {"buffer": 0, "byteOffset": len(pos), "byteLength": 2 * len(indices), "target": 34963}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(positions) if count is None else count,
             "type": "VEC3", "min": [-1, -1, -1], "max": [1, 1, 1]},
            {"bufferView": 1, "componentType": 5123, "count": len(indices) if index_count is None else index_count,
             "type": "SCALAR"}],
    }
    if index_max is not None:
        doc["accessors"][1]["max"] = [index_max]
    return doc, buf


def glb(doc, bin_chunk):
    js = json.dumps(doc, separators=(",", ":")).encode()
    while len(js) % 4:
        js += b" "
    while len(bin_chunk) % 4:
        bin_chunk += b"\0"
    total = 12 + 8 + len(js) + 8 + len(bin_chunk)
    return (b"glTF" + struct.pack("<II", 2, total) + struct.pack("<I", len(js)) + b"JSON" + js +
            struct.pack("<I", len(bin_chunk)) + b"BIN\0" + bin_chunk)


def gltf_files():
    octa_idx = [i for f in OCTA_F for i in f]

    def put(name, doc):
        write(name, json.dumps(doc, indent=1))

    doc, _ = gltf_doc(OCTA_V, octa_idx, count=1000)
    put("gltf_accessor_beyond_buffer.gltf", doc)
    bad_idx = list(octa_idx)
    bad_idx[5] = 40
    put("gltf_index_out_of_range.gltf", gltf_doc(OCTA_V, bad_idx)[0])
    put("gltf_nan_position.gltf", gltf_doc([(float("nan"), 0, 0)] + OCTA_V[1:], octa_idx)[0])
    put("gltf_inf_position.gltf", gltf_doc([(float("inf"), 0, 0)] + OCTA_V[1:], octa_idx)[0])
    put("gltf_points_mode.gltf", gltf_doc(OCTA_V, octa_idx, mode=0)[0])
    doc, buf = gltf_doc(OCTA_V, octa_idx)
    # External URIs that leave the asset's folder, or are not files at all.
    for name, uri in [("gltf_uri_parent_escape.gltf", "../../../../../../../../../../etc/hostname"),
                      ("gltf_uri_parent_escape_encoded.gltf", "%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/hostname"),
                      ("gltf_uri_absolute.gltf", "/etc/hostname"),
                      ("gltf_uri_file_scheme.gltf", "file:///etc/hostname"),
                      ("gltf_uri_http.gltf", "http://example.invalid/octa.bin"),
                      ("gltf_uri_home.gltf", "~/octa.bin")]:
        d, _ = gltf_doc(OCTA_V, octa_idx, uri=uri, byte_length=len(buf))
        put(name, d)
    d, _ = gltf_doc(OCTA_V, octa_idx, byte_length=10 ** 12)
    put("gltf_huge_byte_length.gltf", d)
    d, _ = gltf_doc(OCTA_V, octa_idx)
    d["asset"]["extras"] = json.loads("[" * 200 + "]" * 200)
    put("gltf_deep_json.gltf", d)
    write("gltf_not_json.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [")

    doc, buf = gltf_doc(OCTA_V, octa_idx)
    del doc["buffers"][0]["uri"]
    good = glb(doc, buf)
    write("glb_truncated.glb", good[: len(good) // 2])
    bad = bytearray(good)
    struct.pack_into("<I", bad, 12, 0x7FFFFFF0)  # JSON chunk length far beyond the file
    write("glb_wrong_json_chunk_length.glb", bytes(bad))
    js_len = struct.unpack_from("<I", good, 12)[0]
    bad = bytearray(good)
    struct.pack_into("<I", bad, 20 + js_len, 0x7FFFFFF0)  # BIN chunk length beyond the file
    write("glb_wrong_bin_chunk_length.glb", bytes(bad))
    bad = bytearray(good)
    struct.pack_into("<I", bad, 4, 1)
    write("glb_version_1.glb", bytes(bad))
    d2, _ = gltf_doc(OCTA_V, octa_idx, count=100000)
    del d2["buffers"][0]["uri"]
    write("glb_accessor_beyond_buffer.glb", glb(d2, buf))


# ---- Draco -----------------------------------------------------------------------------------
def draco_files():
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "octa.obj")
        with open(src, "w") as f:
            f.write(obj(OCTA_V, OCTA_F))

        def enc(extra, name):
            out = os.path.join(tmp, name)
            subprocess.run(["draco_encoder", "-i", src, "-o", out] + extra, check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            with open(out, "rb") as f:
                return f.read()

        edgebreaker = enc(["-cl", "10"], "e.drc")
        sequential = enc(["-cl", "0"], "s.drc")
        cloud = enc(["-point_cloud"], "p.drc")
    draco_gltf_files(edgebreaker)
    write("drc_point_cloud.drc", cloud)
    write("drc_truncated.drc", edgebreaker[: len(edgebreaker) * 2 // 3])
    write("drc_garbage_after_header.drc", edgebreaker[:11] + bytes((i * 73 + 41) % 256 for i in range(64)))
    bad = bytearray(edgebreaker)
    bad[5] = 9  # major version 9
    write("drc_future_version.drc", bytes(bad))
    write("drc_not_draco.drc", b"DRACX" + edgebreaker[5:])
    # Decompression bomb: a sequential stream whose face and point counts (varints right after
    # the 11-byte header) claim 2^28 of each, over 40 bytes.
    assert sequential[:5] == b"DRACO"
    bomb = sequential[:11] + b"\x80\x80\x80\x80\x01" + b"\x80\x80\x80\x80\x01" + sequential[13:53]
    write("drc_bomb_counts.drc", bomb)


def draco_gltf_files(stream):
    """KHR_draco_mesh_compression primitives whose indices, ranges and ids tinygltf 2.7 follows
    without checks (formats/gltf/gltf_guard.h item 3): each must be a clear refusal."""
    def doc(view=1, view_length=None, attr_id=0, pos_accessor=0, component_type=5126, index_type=5123):
        buf = stream
        while len(buf) % 4:
            buf += b"\0"
        d = {
            "asset": {"version": "2.0"},
            "extensionsUsed": ["KHR_draco_mesh_compression"],
            "extensionsRequired": ["KHR_draco_mesh_compression"],
            "meshes": [{"primitives": [{
                "attributes": {"POSITION": pos_accessor}, "indices": 1, "mode": 4,
                "extensions": {"KHR_draco_mesh_compression": {"bufferView": view,
                                                              "attributes": {"POSITION": attr_id}}}}]}],
            "buffers": [{"byteLength": len(buf),
                         "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
            "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 4},
                            {"buffer": 0, "byteOffset": 0,
                             "byteLength": len(stream) if view_length is None else view_length}],
            "accessors": [{"componentType": component_type, "count": 6, "type": "VEC3",
                           "min": [-1, -1, -1], "max": [1, 1, 1]},
                          {"componentType": index_type, "count": 24, "type": "SCALAR"}],
        }
        return json.dumps(d, indent=1)
    write("gltf_draco_view_missing.gltf", doc(view=7))
    write("gltf_draco_view_beyond_buffer.gltf", doc(view_length=100000))
    write("gltf_draco_attribute_id_missing.gltf", doc(attr_id=9))
    write("gltf_draco_accessor_missing.gltf", doc(pos_accessor=42))
    write("gltf_draco_component_type_unknown.gltf", doc(component_type=1234))
    write("gltf_draco_index_type_float.gltf", doc(index_type=5126))


# ---- USDA ------------------------------------------------------------------------------------
def usda_mesh(counts, indices, points, extra=""):
    return ("#usda 1.0\n\ndef Mesh \"Octa\"\n{\n"
            "    int[] faceVertexCounts = [%s]\n    int[] faceVertexIndices = [%s]\n"
            "    point3f[] points = [%s]\n%s}\n" %
            (", ".join(map(str, counts)), ", ".join(map(str, indices)),
             ", ".join("(%s, %s, %s)" % p for p in points), extra))


def usda_files():
    idx = [i for f in OCTA_F for i in f]
    pts = [tuple(str(float(c)) for c in v) for v in OCTA_V]
    bad = list(idx)
    bad[3] = 17
    write("usda_index_out_of_range.usda", usda_mesh([3] * 8, bad, pts))
    write("usda_counts_mismatch.usda", usda_mesh([3] * 7 + [4], idx, pts))
    nan_pts = [("nan", "0", "0")] + pts[1:]
    write("usda_nan_points.usda", usda_mesh([3] * 8, idx, nan_pts))
    write("usda_truncated.usda", usda_mesh([3] * 8, idx, pts)[:150])
    write("usda_only_referenced_mesh.usda",
          "#usda 1.0\n\ndef Mesh \"Octa\" (\n    prepend references = @./elsewhere.usda@</Octa>\n)\n{\n}\n")
    write("usda_point_cloud.usda",
          "#usda 1.0\n\ndef Points \"Cloud\"\n{\n    point3f[] points = [%s]\n}\n" %
          ", ".join("(%s, %s, %s)" % p for p in pts))


# ---- USD crate layers and USDZ packages --------------------------------------------------------
# A minimal crate writer (the layout of formats/usd/crate_file.h): LZ4 blocks of literals only
# (a valid LZ4 stream that never matches), USD's integer coding with every delta 32 bits wide.
def lz4_literals(raw):
    n = len(raw)
    token = min(n, 15) << 4
    extra = b""
    if n >= 15:
        rest = n - 15
        while rest >= 255:
            extra += b"\xff"
            rest -= 255
        extra += bytes([rest])
    return b"\x00" + bytes([token]) + extra + raw  # USD framing: chunk count 0, one block


def usd_ints(values):
    if not values:
        return struct.pack("<Q", 0)
    codes = bytearray((len(values) * 2 + 7) // 8)
    deltas, prev = b"", 0
    for i, v in enumerate(values):
        codes[i // 4] |= 3 << (2 * (i % 4))
        deltas += struct.pack("<I", (v - prev) & 0xFFFFFFFF)
        prev = v
    z = lz4_literals(struct.pack("<i", 0) + bytes(codes) + deltas)
    return struct.pack("<Q", len(z)) + z


def crate_cube(minor=8, token_count=None, points_count=None, jumps=None):
    """An 8-point, 6-quad Catmull-Clark cube as a crate layer; the keyword arguments lie."""
    tokens = ["", "Cube", "points", "faceVertexCounts", "faceVertexIndices", "specifier",
              "typeName", "Mesh", "default"]
    data = bytearray(88)

    def align():
        while len(data) % 8:
            data.append(0)
        return len(data)

    def rep(t, payload, array=False, inlined=False, compressed=False):
        return ((1 << 63) if array else 0) | ((1 << 62) if inlined else 0) | \
               ((1 << 61) if compressed else 0) | (t << 48) | payload

    pts = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]
    at_p = align()
    data += struct.pack("<Q", len(pts) if points_count is None else points_count)
    data += b"".join(struct.pack("<3f", *v) for v in pts)
    at_c = align()
    data += struct.pack("<Q", 6) + struct.pack("<6i", *([4] * 6))
    idx = [0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4, 3, 7, 6, 2, 0, 4, 7, 3, 1, 2, 6, 5]
    at_i = align()
    data += struct.pack("<Q", len(idx)) + usd_ints(idx)
    fields = [(5, rep(42, 0, inlined=True)), (6, rep(11, 7, inlined=True)),   # specifier def, Mesh
              (8, rep(24, at_p, array=True)), (8, rep(3, at_c, array=True)),
              (8, rep(3, at_i, array=True, compressed=True))]
    fieldsets = [0, 1, 0xFFFFFFFF, 2, 0xFFFFFFFF, 3, 0xFFFFFFFF, 4, 0xFFFFFFFF, 0xFFFFFFFF]
    # Paths: / (0), /Cube (1), /Cube.points (2), .faceVertexCounts (3), .faceVertexIndices (4).
    path_index, elements = [0, 1, 2, 3, 4], [0, 1, -2, -3, -4]
    jumps = jumps or [-1, -1, 0, 0, -2]
    specs = [(1, 0, 6), (2, 3, 1), (3, 5, 1), (4, 7, 1), (0, 9, 7)]  # path, field set, spec type
    sections = []

    def section(name, body):
        sections.append((name, len(data), len(body)))
        data.extend(body)

    raw = b"".join(t.encode() + b"\0" for t in tokens)
    z = lz4_literals(raw)
    section("TOKENS", struct.pack("<QQQ", len(tokens) if token_count is None else token_count, len(raw), len(z)) + z)
    section("STRINGS", struct.pack("<Q", 0))
    reps = lz4_literals(b"".join(struct.pack("<Q", r) for _, r in fields))
    section("FIELDS", struct.pack("<Q", len(fields)) + usd_ints([t for t, _ in fields]) +
            struct.pack("<Q", len(reps)) + reps)
    section("FIELDSETS", struct.pack("<Q", len(fieldsets)) + usd_ints(fieldsets))
    section("PATHS", struct.pack("<QQ", 5, 5) + usd_ints(path_index) +
            usd_ints([e & 0xFFFFFFFF for e in elements]) + usd_ints([j & 0xFFFFFFFF for j in jumps]))
    section("SPECS", struct.pack("<Q", len(specs)) + usd_ints([s[0] for s in specs]) +
            usd_ints([s[1] for s in specs]) + usd_ints([s[2] for s in specs]))
    toc = len(data)
    data += struct.pack("<Q", len(sections))
    for name, start, size in sections:
        data += name.encode().ljust(16, b"\0") + struct.pack("<QQ", start, size)
    data[0:8] = b"PXR-USDC"
    data[8:11] = bytes([0, minor, 0])
    data[16:24] = struct.pack("<Q", toc)
    return bytes(data), toc, sections


def stored_zip(members, align=64):
    """A stored zip (members: (name, bytes)), data aligned like USDZ."""
    import zlib
    out, central = b"", b""
    for name, body in members:
        n = name.encode()
        pad = (-(len(out) + 30 + len(n))) % align
        if 0 < pad < 4:
            pad += align
        extra = struct.pack("<HH", 0x1986, pad - 4) + b"\0" * (pad - 4) if pad else b""
        crc = zlib.crc32(body) & 0xFFFFFFFF
        head = struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 0, 0, 0, crc, len(body), len(body), len(n), len(extra))
        central += struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 0, 0, 0, crc, len(body), len(body),
                               len(n), 0, 0, 0, 0, 0, len(out)) + n
        out += head + n + extra + body
    return out + central + struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(members), len(members), len(central), len(out), 0)


def usd_files():
    good, toc, sections = crate_cube()
    starts = {name: start for name, start, _ in sections}
    write("usdc_truncated_toc.usdc", good[: toc + 40])
    write("usdc_section_past_end.usdc",
          good[: toc + 8 + 16] + struct.pack("<Q", len(good) + 4096) + good[toc + 8 + 24:])
    t = starts["TOKENS"]
    write("usdc_compressed_size_lies.usdc", good[: t + 16] + struct.pack("<Q", 1 << 20) + good[t + 24:])
    write("usdc_tokens_2e31.usdc", crate_cube(token_count=2 ** 31)[0])
    write("usdc_points_2e40.usdc", crate_cube(points_count=2 ** 40)[0])
    write("usdc_version_0_6.usdc", crate_cube(minor=6)[0])
    write("usdc_path_tree_loop.usdc", crate_cube(jumps=[2, 0, 0, 0, -2])[0])
    pkg = stored_zip([("cube.usdc", good)])
    write("usdz_truncated.usdz", pkg[: len(pkg) - 30])
    write("usdz_deflated.usdz", pkg[:8] + struct.pack("<H", 8) + pkg[10:])
    bad_crc = bytearray(pkg)
    bad_crc[200] ^= 0x01
    write("usdz_crc_mismatch.usdz", bytes(bad_crc))
    write("usdz_first_member_not_usd.usdz", stored_zip([("texture.png", b"\x89PNG"), ("cube.usdc", good)]))


# ---- records (need cagemark) -------------------------------------------------------------------
def record_files(cagemark):
    with tempfile.TemporaryDirectory() as tmp:
        key = os.path.join(tmp, "key")
        with open(key, "wb") as f:
            f.write(KEY + b"\n")
        os.chmod(key, 0o600)
        out = os.path.join(tmp, "marked.obj")
        subprocess.run([cagemark, "embed", os.path.join(ROOT, "samples", "blob.obj"), out, "-m",
                        "hex:c0ffee42", "--key-file", key, "--no-distortion"], check=True,
                       stdout=subprocess.DEVNULL)
        with open(out + ".cagemark.json") as f:
            text = f.read()
    rec = json.loads(text)
    # The relative paths of the record are not used by verify; keep them out of the corpus.
    rec["asset"]["input"] = "blob.obj"
    rec["asset"]["output"] = "marked.obj"

    def put(name, r):
        write(name, json.dumps(r, indent=1) + "\n")

    t = json.loads(json.dumps(rec))
    t["cages"][0]["cage"]["positions"][0] += 1e-6
    put("record_tampered_coordinate.json", t)
    t = json.loads(json.dumps(rec))
    t["cages"][0]["message_hex"] = "c0ffee43"
    put("record_tampered_message.json", t)
    t = json.loads(json.dumps(rec))
    t["format_version"] = 99
    put("record_newer_version.json", t)
    t = json.loads(json.dumps(rec))
    del t["mac"]
    put("record_no_mac.json", t)
    t = json.loads(json.dumps(rec))
    t["key_id"] = "0123456789abcdef"
    put("record_other_key.json", t)
    write("record_not_json.json", text[: len(text) // 3])
    write("record_deep.json", "{\"format\": \"cagemark-record\", \"x\": " + "[" * 500 + "]" * 500 + "}")
    write("record_not_a_record.json", json.dumps({"asset": {"version": "2.0"}}))
    write("record_number_overflow.json", '{"format": "cagemark-record", "format_version": 1, "x": 1e999}')


# ---- hostile files, beyond the readers' own test inputs --------------------------------------
def varint(n):
    out = b""
    while True:
        b, n = n & 0x7F, n >> 7
        if not n:
            return out + bytes([b])
        out += bytes([b | 0x80])


def hostile_files():
    octa_idx = [i for f in OCTA_F for i in f]
    doc, buf = gltf_doc(OCTA_V, octa_idx)

    def put(name, d):
        write(name, json.dumps(d, indent=1))

    # URIs: file scheme to /etc/passwd, parent escapes to a .bin (plain, percent-encoded with
    # an encoded '/'), a NUL smuggled in percent-encoding, and a symbolic link to /etc/passwd.
    for name, uri in [("gltf_uri_file_passwd.gltf", "file:///etc/passwd"),
                      ("gltf_uri_parent_bin.gltf", "../../x.bin"),
                      ("gltf_uri_parent_bin_encoded.gltf", "%2e%2e/x.bin"),
                      ("gltf_uri_parent_encoded_slash.gltf", "%2E%2E%2Fx.bin"),
                      ("gltf_uri_nul_byte.gltf", "x.bin%00.png"),
                      ("gltf_uri_symlink.gltf", "gltf_uri_symlink.bin")]:
        d, _ = gltf_doc(OCTA_V, octa_idx, uri=uri, byte_length=len(buf))
        put(name, d)
    link = os.path.join(HERE, "gltf_uri_symlink.bin")
    if os.path.lexists(link):
        os.remove(link)
    os.symlink("/etc/passwd", link)

    # Decompression bombs in glTF: accessors without a buffer view are zeros of any count
    # (10^9 positions = 12 GB from 600 bytes), also as a sparse accessor, and an index
    # accessor of 10^9 zeros.
    d, _ = gltf_doc(OCTA_V, octa_idx)
    del d["accessors"][0]["bufferView"]
    d["accessors"][0]["count"] = 10 ** 9
    put("gltf_bomb_accessor_without_view.gltf", d)
    d, _ = gltf_doc(OCTA_V, octa_idx)
    del d["accessors"][0]["bufferView"]
    d["accessors"][0]["count"] = 178956970
    d["accessors"][0]["sparse"] = {"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
                                   "values": {"bufferView": 0}}
    put("gltf_bomb_sparse_accessor.gltf", d)
    d, _ = gltf_doc(OCTA_V, octa_idx)
    del d["accessors"][1]["bufferView"]
    d["accessors"][1]["count"] = 10 ** 9
    put("gltf_bomb_index_accessor_without_view.gltf", d)
    # Nesting far beyond the limit (100 000 levels): refused before any recursive code.
    write("gltf_deep_json_100k.gltf", '{"asset": {"version": "2.0"}, "x": ' + "[" * 100000 +
          "]" * 100000 + "}")

    # GLB: a JSON chunk length of 2^32 - 1 (wraps 32-bit offset arithmetic) and one 4 bytes
    # past the end of the file.
    del doc["buffers"][0]["uri"]
    good = glb(doc, buf)
    for name, length in [("glb_json_chunk_length_4gb.glb", 0xFFFFFFFF),
                         ("glb_json_chunk_length_past_end.glb", len(good) - 20 + 4)]:
        bad = bytearray(good)
        struct.pack_into("<I", bad, 12, length)
        write(name, bytes(bad))

    # USDA: one face declaring 10^8 points, an index of 10^8.
    pts = [tuple(str(float(c)) for c in v) for v in OCTA_V]
    write("usda_face_of_1e8_points.usda", usda_mesh([10 ** 8], octa_idx, pts))
    write("usda_index_1e8.usda", usda_mesh([3] * 8, [10 ** 8] + octa_idx[1:], pts))

    # Records nested 100 000 levels deep (arrays and objects).
    write("record_deep_100k.json", '{"format": "cagemark-record", "x": ' + "[" * 100000 +
          "]" * 100000 + "}")
    write("record_deep_objects_100k.json", '{"format": "cagemark-record", "x": ' +
          '{"a":' * 100000 + "1" + "}" * 100000 + "}")
    # Duplicate keys: what a person reads could differ from what was verified (parsers disagree
    # on which value wins). In keys' order and out of it, at the root and nested.
    write("record_duplicate_key.json",
          '{"format": "cagemark-record", "format_version": 1, "format_version": 2}')
    write("record_duplicate_key_nested.json",
          '{"format": "cagemark-record", "cages": [{"label": "a", "index": 0, "label": "b"}]}')
    write("gltf_duplicate_key.gltf", '{"asset": {"version": "2.0"}, "meshes": [], "asset": {"version": "2.0"}}')


def draco_hostile_files(tmp):
    """Draco streams declaring 2^31 points (sequential and edgebreaker), and a real
    decompression bomb: a 100 x 100 vertex grid (10 000 vertices, 19 602 triangles) whose
    edgebreaker stream is a few KB; the manifest gives it --max-vertices 1000 so it must be
    refused from its header, before Draco decodes (and allocates) anything."""
    n = 100
    src = os.path.join(tmp, "grid.obj")
    with open(src, "w") as f:
        for j in range(n):
            for i in range(n):
                f.write("v %d %d 0\n" % (i, j))
        for j in range(n - 1):
            for i in range(n - 1):
                a = j * n + i + 1
                f.write("f %d %d %d\nf %d %d %d\n" % (a, a + 1, a + n + 1, a, a + n + 1, a + n))

    def enc(inp, extra, name):
        out = os.path.join(tmp, name)
        subprocess.run(["draco_encoder", "-i", inp, "-o", out] + extra, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        with open(out, "rb") as f:
            return f.read()

    write("drc_bomb_grid_10k_vertices.drc", enc(src, ["-cl", "10", "-qp", "11"], "g.drc"))
    octa = os.path.join(tmp, "octa.obj")
    with open(octa, "w") as f:
        f.write(obj(OCTA_V, OCTA_F))
    seq = enc(octa, ["-cl", "0"], "s.drc")
    eb = enc(octa, ["-cl", "10"], "e.drc")
    assert seq[:5] == b"DRACO" and seq[8] == 0 and eb[8] == 1
    # Sequential 2.2: header (11 bytes), faces, points (varints; the octahedron's are 1 byte each).
    write("drc_sequential_2e31_points.drc", seq[:11] + varint(2 ** 31) + varint(2 ** 31) + seq[13:])
    # Edgebreaker 2.2: header, traversal byte, vertices, faces.
    write("drc_edgebreaker_2e31_points.drc", eb[:12] + varint(2 ** 31) + varint(2 ** 31) + eb[14:])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cagemark", default="")
    a = ap.parse_args()
    cage_files()
    gltf_files()
    draco_files()
    usda_files()
    usd_files()
    hostile_files()
    with tempfile.TemporaryDirectory() as tmp:
        draco_hostile_files(tmp)
    if a.cagemark:
        record_files(a.cagemark)


if __name__ == "__main__":
    main()
