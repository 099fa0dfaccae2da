# Blender's Data Transfer operator (vertex groups, nearest face interpolated), the tool a Blender
# user has for copying a rig's weights onto a face, timed alone: no import, no export.
#
#   blender -b --factory-startup --python bench/blender_data_transfer.py -- SOURCE.glb TARGET.glb [REPEAT]
#
# SOURCE is a rigged face (its skin becomes vertex groups on import), TARGET the face to weight.
# Prints one JSON line: {"vertices": <target vertices>, "operator_s": <best of REPEAT runs>}.
import json
import sys
import time

import numpy

numpy.bool = bool  # Debian's Blender 3.4 glTF importer uses numpy.bool, removed in numpy 1.24

import bpy

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if len(args) < 2:
    sys.exit("usage: blender -b --python blender_data_transfer.py -- SOURCE.glb TARGET.glb [REPEAT]")
source_path, target_path = args[0], args[1]
repeat = int(args[2]) if len(args) > 2 else 3

bpy.ops.wm.read_factory_settings(use_empty=True)


def import_mesh(path):
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=path)
    meshes = [o for o in bpy.data.objects if o not in before and o.type == "MESH"]
    if len(meshes) != 1:
        sys.exit(f"{path}: expected one mesh, found {len(meshes)}")
    return meshes[0]


source = import_mesh(source_path)
target = import_mesh(target_path)
if not source.vertex_groups:
    sys.exit(f"{source_path}: the source has no vertex groups (is it rigged?)")

best = float("inf")
for _ in range(max(repeat, 1)):
    bpy.ops.object.select_all(action="DESELECT")
    target.select_set(True)
    source.select_set(True)
    bpy.context.view_layer.objects.active = source  # from the active object to the selected ones
    t0 = time.perf_counter()
    result = bpy.ops.object.data_transfer(data_type="VGROUP_WEIGHTS", use_object_transform=True,
                                          vert_mapping="POLYINTERP_NEAREST", layers_select_src="ALL",
                                          layers_select_dst="NAME")
    seconds = time.perf_counter() - t0
    if result != {"FINISHED"}:
        sys.exit(f"data_transfer: {result}")
    best = min(best, seconds)
if len(target.vertex_groups) != len(source.vertex_groups):
    sys.exit(f"data_transfer made {len(target.vertex_groups)} groups, the source has {len(source.vertex_groups)}")
print(json.dumps({"vertices": len(target.data.vertices), "operator_s": round(best, 6)}))
