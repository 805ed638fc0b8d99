#!/usr/bin/env python3
"""Makes the seed corpora of the libFuzzer targets (fuzz/) in OUT/<target>/.

Seeds are copied from tests/data (public test files), samples/, the
bad-input corpus tests/corpus/bad/ and the fuzz regressions tests/corpus/fuzz/<target>/, by
extension; files over --max-bytes are left out (large seeds slow every mutation down). The
Viterbi target gets seeds generated here (valid codes with clean and noisy words, and invalid
codes); the record target gets records written by `cagemark embed` when --cagemark is given
(with the fuzz key of fuzz/fuzz_record.cpp, so that their MACs verify), and so does the registry
target (a registry of those records); the walker target gets tree-building programs
(fuzz/fuzz_walker.h) using every operation.

Usage: scripts/fuzz_corpus.py OUT [--data DIR] [--cagemark PATH] [--max-bytes N]
Deterministic: the same inputs give the same seeds.
"""
import argparse
import base64
import hashlib
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, ".."))

# Target -> file extensions (lower case) whose files are its seeds.
TARGETS = {
    "fuzz_obj": [".obj"],
    "fuzz_off": [".off"],
    "fuzz_ply": [".ply"],
    "fuzz_gltf": [".gltf"],
    "fuzz_glb": [".glb"],
    "fuzz_drc": [".drc"],
    "fuzz_usda": [".usda", ".usd"],
    "fuzz_usdc": [".usdc", ".usd"],
    "fuzz_usdz": [".usdz"],
    "fuzz_record": [".json"],
    "fuzz_viterbi": [".viterbi"],
    "fuzz_registry": [".db"],
    "fuzz_walker": [".walker"],
}

# Must match fuzz/fuzz_record.cpp.
FUZZ_KEY = b"cagemark-fuzz-key-0123456789abcdef"


def files_under(folder):
    for base, dirs, names in os.walk(folder):
        dirs.sort()
        for n in sorted(names):
            yield os.path.join(base, n)


def add_seed(out_dir, path=None, data=None):
    """Stores a seed under its SHA-1 name (libFuzzer's convention, no duplicates)."""
    if data is None:
        with open(path, "rb") as f:
            data = f.read()
    name = hashlib.sha1(data).hexdigest()
    with open(os.path.join(out_dir, name), "wb") as f:
        f.write(data)


def inline_gltf(path):
    """A .gltf with its external buffers turned into data: URIs (the fuzz target reads from a
    folder that does not exist, so external files would never load); None when not possible."""
    try:
        with open(path, "rb") as f:
            doc = json.loads(f.read().decode("utf-8"))
        for b in doc.get("buffers", []):
            uri = b.get("uri", "")
            if uri and not uri.startswith("data:"):
                # The bad corpus holds escaping URIs and symbolic links: inline only regular
                # files inside the .gltf's own folder (as cagemark itself reads them).
                folder = os.path.realpath(os.path.dirname(path))
                target = os.path.realpath(os.path.join(folder, uri))
                if os.path.dirname(target) != folder and not target.startswith(folder + os.sep):
                    return None
                if os.path.islink(os.path.join(folder, uri)) or not os.path.isfile(target):
                    return None
                with open(target, "rb") as f:
                    raw = f.read()
                b["uri"] = "data:application/octet-stream;base64," + base64.b64encode(raw).decode()
        return json.dumps(doc).encode()
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return None


def crate_members(out_dir, sources, max_bytes):
    """The crate layers inside the USDZ packages of the sources (stored zip members)."""
    import zipfile
    for src in sources:
        if not os.path.isdir(src):
            continue
        for p in files_under(src):
            if not p.lower().endswith(".usdz"):
                continue
            try:
                with zipfile.ZipFile(p) as z:
                    for info in z.infolist():
                        if info.filename.lower().endswith((".usdc", ".usd")) and info.file_size <= max_bytes:
                            add_seed(out_dir, data=z.read(info))
            except (zipfile.BadZipFile, OSError, NotImplementedError, ValueError):
                continue  # the bad corpus holds broken packages


def viterbi_seeds(out_dir):
    """Layout of fuzz/fuzz_viterbi.cpp: K, #generators, generators (2 bytes each, big endian),
    terminate flag, k, then doubles."""
    def seed(K, gens, term, k, values):
        b = bytes([K, len(gens)])
        for g in gens:
            b += struct.pack(">H", g)
        b += bytes([1 if term else 0, k])
        b += b"".join(struct.pack("<d", v) for v in values)
        add_seed(out_dir, data=b)

    def encode(K, gens, msg, term):
        state, out = 0, []
        bits = list(msg) + ([0] * (K - 1) if term else [])
        for u in bits:
            reg = (u << (K - 1)) | state
            for g in gens:
                out.append(bin(reg & g).count("1") & 1)
            state = reg >> 1
        return out

    for K, gens in [(3, [0o7, 0o5]), (3, [0o5, 0o7, 0o7]), (7, [0o171, 0o133]), (9, [0o561, 0o753])]:
        for term in (True, False):
            for k in (1, 8, 32, 64):
                msg = [(i * 7 + k) % 3 == 0 and 1 or 0 for i in range(k)]
                word = encode(K, gens, msg, term)
                seed(K, gens, term, k, [1.0 if c else -1.0 for c in word])
                seed(K, gens, term, k, [(0.3 if c else -0.3) + 0.8 * ((i * 37) % 11 - 5) / 5
                                        for i, c in enumerate(word)])
    seed(3, [0o7, 0o5], True, 4, [float("nan")] * 12)
    seed(3, [0o7, 0o5], True, 4, [float("inf"), -float("inf")] * 6)
    seed(3, [0o6, 0o3], True, 4, [1.0] * 12)       # catastrophic (common factor 1+D)
    seed(10, [0o1777, 0o1555], True, 4, [1.0] * 30)  # K outside 2..9
    seed(3, [0o7], True, 4, [1.0] * 6)             # one generator


def record_seeds(out_dir, cagemark):
    """Records written by `cagemark embed` with the fuzz key, from small sample cages."""
    inputs = [os.path.join(ROOT, "samples", "blob.obj"), os.path.join(ROOT, "samples", "vase.obj")]
    with tempfile.TemporaryDirectory() as tmp:
        key = os.path.join(tmp, "key")
        with open(key, "wb") as f:
            f.write(FUZZ_KEY)
        os.chmod(key, 0o600)
        for i, src in enumerate(inputs):
            if not os.path.exists(src):
                continue
            out = os.path.join(tmp, "m%d.obj" % i)
            args = [cagemark, "embed", src, out, "-m", "hex:c0ffee42" if i == 0 else "hex:beef",
                    "--key-file", key, "--no-distortion", "--no-self-check"]
            if i == 1:
                args += ["--bits", "16", "--rate", "1/2"]
            r = subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            if r.returncode != 0:
                sys.stderr.write("fuzz_corpus: embed failed for %s: %s\n" % (src, r.stderr.decode()))
                continue
            add_seed(out_dir, path=out + ".cagemark.json")


def registry_seeds(out_dir, cagemark):
    """A registry holding one record, written by `cagemark embed --registry` with the fuzz key."""
    src = os.path.join(ROOT, "samples", "blob.obj")
    with tempfile.TemporaryDirectory() as tmp:
        key = os.path.join(tmp, "key")
        with open(key, "wb") as f:
            f.write(FUZZ_KEY)
        os.chmod(key, 0o600)
        reg = os.path.join(tmp, "reg.db")
        r = subprocess.run([cagemark, "embed", src, os.path.join(tmp, "m.obj"), "-m", "hex:c0ffee42",
                            "--registry", reg, "--key-file", key, "--no-distortion", "--no-self-check"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        if r.returncode != 0:
            sys.stderr.write("fuzz_corpus: registry embed failed: %s\n" % r.stderr.decode())
            return
        add_seed(out_dir, path=reg)


def walker_seeds(out_dir):
    """Programs of 3-byte operations (fuzz/fuzz_walker.h): each operation alone on a few names,
    then mixes; the first byte selects --copy-links (bit 0) and a key inside the tree (bit 1)."""
    for flags in range(4):
        for op in range(11):
            add_seed(out_dir, data=bytes([flags, 0, 0, 0, 0, 1, 0, op, 2, 1, op, 7, 0, 0, 5, 9]))
    mix = [0, 0, 1, 0, 6, 0, 2, 7, 0, 3, 8, 0, 4, 9, 1, 5, 10, 1, 6, 11, 0, 7, 12, 0,
           8, 13, 1, 9, 14, 0, 10, 0, 0, 2, 15, 6]
    for flags in range(4):
        add_seed(out_dir, data=bytes([flags] + mix))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--data", default=os.path.join(ROOT, "tests", "data"))
    ap.add_argument("--cagemark", default="")
    ap.add_argument("--max-bytes", type=int, default=64 * 1024)
    a = ap.parse_args()

    sources = [os.path.join(ROOT, "samples"), os.path.join(ROOT, "tests", "corpus", "bad")]
    if not os.path.isdir(a.data):
        sys.exit("fuzz_corpus: test data folder %s not found" % a.data)
    sources.append(a.data)

    counts = {}
    for target, exts in TARGETS.items():
        d = os.path.join(a.out, target)
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        for src in sources:
            if not os.path.isdir(src):
                continue
            for p in files_under(src):
                if os.path.splitext(p)[1].lower() not in exts:
                    continue
                if target == "fuzz_gltf":
                    data = inline_gltf(p)
                    if data is not None and len(data) <= a.max_bytes:
                        add_seed(d, data=data)
                if os.path.getsize(p) <= a.max_bytes:
                    add_seed(d, path=p)
        # Earlier findings, minimised: always seeds.
        reg = os.path.join(ROOT, "tests", "corpus", "fuzz", target)
        if os.path.isdir(reg):
            for p in files_under(reg):
                add_seed(d, path=p)
        if target == "fuzz_usdc":
            crate_members(d, sources, a.max_bytes)
        if target == "fuzz_viterbi":
            viterbi_seeds(d)
        if target == "fuzz_record" and a.cagemark:
            record_seeds(d, a.cagemark)
        if target == "fuzz_registry" and a.cagemark:
            registry_seeds(d, a.cagemark)
        if target == "fuzz_walker":
            walker_seeds(d)
        counts[target] = len(os.listdir(d))
    for t, n in counts.items():
        print("%-13s %4d seeds" % (t, n))


if __name__ == "__main__":
    main()
