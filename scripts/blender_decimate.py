# Blender's Decimate modifier (Collapse) on every mesh of a glTF asset, run headless by
# scripts/lod_tools.sh:
#   blender -b --factory-startup --python scripts/blender_decimate.py -- IN OUT RATIO
# IN .gltf/.glb (Blender's glTF importer), OUT .glb (glTF exporter, modifiers applied). Prints
# "decimate: N objects". Exit 1 on failure.
import sys

import bpy
import numpy

# Debian 12's Blender 3.4.1 glTF importer still calls numpy.bool, which numpy 1.24 removed:
# the alias is restored for this process only.
if "bool" not in numpy.__dict__:
    numpy.bool = bool


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 3:
        print("usage: blender -b --python blender_decimate.py -- IN OUT RATIO")
        return 1
    src, dst, ratio = argv[0], argv[1], float(argv[2])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=src)
    meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    if not meshes:
        print("decimate: the import made no mesh object")
        return 1
    for o in meshes:
        m = o.modifiers.new(name="Decimate", type="DECIMATE")
        m.decimate_type = "COLLAPSE"
        m.ratio = ratio
    bpy.ops.export_scene.gltf(filepath=dst, export_format="GLB", export_apply=True)
    print("decimate: %d objects" % len(meshes))
    return 0


try:
    code = main()
except Exception as e:  # Blender keeps running after a failed script: report and exit 1
    print("decimate: failed: %s" % e)
    code = 1
sys.exit(code)
