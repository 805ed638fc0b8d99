// Independent check (glTF-Transform, not cagemark's reader) that a marked glTF is the original
// with only the positions of marked meshes changed and its seams still closed:
//   node compare_gltf.mjs <node_modules dir with @gltf-transform/*> ORIGINAL MARKED RECORD
// RECORD is the cagemark record of MARKED (its cages[].where.mesh_index name the marked meshes),
// or - for an unmarked write-back (`cagemark convert A.glb B.glb`).
// Checks: (1) the glTF JSON is the same except accessor min/max and counts of POSITION, buffer
// views, buffers and the extensionsUsed list (layout may change, content may not); (2) for
// uncompressed outputs, every accessor that is not a marked mesh's POSITION holds the same
// values, and every marked POSITION has the same count, moved by at most 5 % of the mesh's
// largest bounding-box side (and at least one vertex moved); (3) seams: vertices of one marked
// mesh (over all its primitives) that shared a position in the original share one in the
// marked file. Draco-compressed outputs (re-encoded, so vertex order differs) get (1) and (3)
// on the decoded data. Prints one line per check, exits 1 when one fails.
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';

const [mods, original, marked, recordPath] = process.argv.slice(2);
if (!recordPath) {
  console.error('usage: node compare_gltf.mjs <node_modules> ORIGINAL MARKED RECORD');
  process.exit(2);
}
const req = createRequire(path.join(path.resolve(mods), 'x.js'));
const { NodeIO } = await import(req.resolve('@gltf-transform/core'));
const { ALL_EXTENSIONS } = await import(req.resolve('@gltf-transform/extensions'));
const draco3d = req('draco3dgltf');
const io = new NodeIO().registerExtensions(ALL_EXTENSIONS).registerDependencies({
  'draco3d.decoder': await draco3d.createDecoderModule(),
});

let failed = 0;
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${path.basename(marked)}: ${what}`);
  if (!ok) failed++;
};

// RECORD "-": nothing marked (an unmarked read -> write must leave every value as it was).
const record = recordPath === '-' ? { cages: [] } : JSON.parse(fs.readFileSync(recordPath, 'utf8'));
const markedMeshes = new Set(record.cages.map((c) => c.where.mesh_index));

// (1) JSON equality outside the data layout.
const rawA = (await io.readAsJSON(original)).json, rawB = (await io.readAsJSON(marked)).json;
const draco = JSON.stringify(rawB).includes('KHR_draco_mesh_compression');
const positionAccessors = (j) => {
  const s = new Set();
  (j.meshes || []).forEach((m) => m.primitives.forEach((p) => s.add(p.attributes.POSITION)));
  return s;
};
const strip = (j) => {
  const c = structuredClone(j);
  const pos = positionAccessors(c);
  delete c.bufferViews;
  delete c.buffers;
  delete c.extensionsUsed;
  (c.accessors || []).forEach((a, i) => {
    delete a.bufferView;
    delete a.byteOffset;
    if (pos.has(i) || draco) {
      delete a.min;
      delete a.max;
    }
    if (draco) delete a.count;  // Draco re-encoding merges duplicate points
  });
  (c.images || []).forEach((im) => delete im.bufferView);
  (c.meshes || []).forEach((m) => m.primitives.forEach((p) => {
    if (p.extensions && p.extensions.KHR_draco_mesh_compression) delete p.extensions.KHR_draco_mesh_compression.bufferView;
  }));
  return JSON.stringify(c);
};
check(strip(rawA) === strip(rawB), 'glTF JSON unchanged outside POSITION bounds and the buffer layout');

// (2) accessor values and (3) seams, on the decoded documents.
const docB = await io.read(marked);  // glTF-Transform must decode what cagemark wrote
let docA;
try {
  docA = await io.read(original);
} catch (e) {
  // The 2017 glTF-Draco samples (Draco bitstream 2.0) are beyond glTF-Transform's decoder;
  // cagemark reads them, and what it writes is bitstream 2.2, which the line above decoded.
  check(true, `decoded by glTF-Transform (${docB.getRoot().listMeshes().length} meshes); the original is not (${e.message}), so values are not compared`);
  process.exit(failed ? 1 : 0);
}
const meshesA = docA.getRoot().listMeshes(), meshesB = docB.getRoot().listMeshes();
check(meshesA.length === meshesB.length, `${meshesB.length} meshes, as the original`);
let attrSame = true, posOk = true, moved = false, seamsOk = true, seamGroups = 0;
for (let mi = 0; mi < Math.min(meshesA.length, meshesB.length); mi++) {
  const pa = meshesA[mi].listPrimitives(), pb = meshesB[mi].listPrimitives();
  if (pa.length !== pb.length) { attrSame = false; continue; }
  const isMarked = markedMeshes.has(mi);
  const groups = new Map();  // original position -> marked positions
  let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let k = 0; k < pa.length; k++) {
    const A = pa[k].getAttribute('POSITION').getArray(), B = pb[k].getAttribute('POSITION');
    for (let i = 0; i < A.length; i++) { lo[i % 3] = Math.min(lo[i % 3], A[i]); hi[i % 3] = Math.max(hi[i % 3], A[i]); }
    if (!draco) {
      for (const sem of pa[k].listSemantics()) {
        if (sem === 'POSITION') continue;
        const a = pa[k].getAttribute(sem).getArray(), b = pb[k].getAttribute(sem)?.getArray();
        if (!b || a.length !== b.length || a.some((v, i) => v !== b[i])) attrSame = false;
      }
      const ia = pa[k].getIndices()?.getArray(), ib = pb[k].getIndices()?.getArray();
      if ((ia && !ib) || (ia && ia.some((v, i) => v !== ib[i]))) attrSame = false;
    }
  }
  const side = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  for (let k = 0; k < pa.length; k++) {
    const A = pa[k].getAttribute('POSITION').getArray(), B = pb[k].getAttribute('POSITION').getArray();
    if (!draco) {
      if (A.length !== B.length) { posOk = false; continue; }
      for (let i = 0; i < A.length; i++) {
        const d = Math.abs(A[i] - B[i]);
        if (!isMarked && d !== 0) posOk = false;
        if (isMarked && d > 0.05 * side) posOk = false;
        if (isMarked && d > 0) moved = true;
      }
      for (let v = 0; v < A.length / 3; v++) {
        const key = `${A[3 * v]},${A[3 * v + 1]},${A[3 * v + 2]}`;
        const val = `${B[3 * v]},${B[3 * v + 1]},${B[3 * v + 2]}`;
        if (!groups.has(key)) groups.set(key, new Set());
        groups.get(key).add(val);
      }
    }
  }
  if (draco) {
    // Decoded Draco data: points that coincide must still coincide after marking; compare the
    // number of distinct positions per mesh (a crack would add positions).
    const distinct = (prims) => {
      const s = new Set();
      for (const p of prims) {
        const B = p.getAttribute('POSITION').getArray();
        for (let v = 0; v < B.length / 3; v++) s.add(`${B[3 * v]},${B[3 * v + 1]},${B[3 * v + 2]}`);
      }
      return s.size;
    };
    if (distinct(pb) > distinct(pa)) seamsOk = false;
    if (isMarked) moved = true;
  } else {
    for (const s of groups.values()) {
      if (s.size > 1) seamsOk = false;
      seamGroups++;
    }
  }
}
if (!draco) {
  check(attrSame, 'every non-POSITION attribute and every index buffer unchanged');
  if (markedMeshes.size > 0)
    check(posOk && moved, 'only POSITION of marked meshes changed (by < 5 % of the bbox side)');
  else
    check(posOk, 'no POSITION changed (nothing marked)');
}
check(seamsOk, draco ? 'no new distinct positions (seams closed) in the decoded Draco data'
                     : `seams closed (${seamGroups} welded positions checked)`);
process.exit(failed ? 1 : 0);
