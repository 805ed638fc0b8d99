# Blender import -> export of one asset, run headless by scripts/independent_tools.sh:
#   blender -b --factory-startup --python scripts/blender_roundtrip.py -- IN OUT [OPTION...]
# IN: .gltf/.glb (Blender's glTF importer) or .obj (Blender's OBJ importer); OUT: .glb (glTF
# exporter, binary) or .obj (OBJ exporter, no materials). Options (glTF export only):
#   draco     export_draco_mesh_compression_enable (Blender's defaults: 14 position bits)
#   apply     export_apply ("Apply Modifiers"), with a Triangulate modifier added to every mesh
#             first so that there is a modifier to apply
# Prints "roundtrip: N objects" and, when Draco was asked for but Blender wrote none,
# "roundtrip: no Draco: <Blender's message>" (exit 0: the caller decides). Exit 1 on failure.
import sys

import bpy
import numpy

# Debian 12's Blender 3.4.1 glTF importer still calls numpy.bool, which numpy 1.24 removed
# ("module 'numpy' has no attribute 'bool'"): the alias is restored for this process only.
if "bool" not in numpy.__dict__:
    numpy.bool = bool


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) < 2:
        print("usage: blender -b --python blender_roundtrip.py -- IN OUT [draco] [apply]")
        return 1
    src, dst, opts = argv[0], argv[1], set(argv[2:])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if src.lower().endswith(".obj"):
        bpy.ops.wm.obj_import(filepath=src)
    else:
        bpy.ops.import_scene.gltf(filepath=src)
    meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    if not meshes:
        print("roundtrip: the import made no mesh object")
        return 1
    if "apply" in opts:
        for o in meshes:
            o.modifiers.new(name="Triangulate", type="TRIANGULATE")
    if dst.lower().endswith(".obj"):
        bpy.ops.wm.obj_export(filepath=dst, export_materials=False)
    else:
        draco = "draco" in opts
        bpy.ops.export_scene.gltf(filepath=dst, export_format="GLB",
                                  export_draco_mesh_compression_enable=draco,
                                  export_apply="apply" in opts)
        if draco:
            with open(dst, "rb") as f:
                if b"KHR_draco_mesh_compression" not in f.read():
                    from io_scene_gltf2.io.com import gltf2_io_draco_compression_extension as d
                    print("roundtrip: no Draco: Draco mesh compression is not available because "
                          "library could not be found at %s" % d.dll_path())
    print("roundtrip: %d objects" % len(meshes))
    return 0


try:
    code = main()
except Exception as e:  # Blender keeps running after a failed script: report and exit 1
    print("roundtrip: failed: %s" % e)
    code = 1
sys.exit(code)
