# Proof in a real client: Blender's glTF importer loads a rigged face written by `maskle fit` and
# finds the armature with the seven facial bones, the face mesh bound to it (an Armature modifier)
# and one vertex group per facial bone with weights on the vertices. Then it opens the jaw in pose
# mode and checks that the evaluated (deformed) mesh moves.
# Usage: blender --background --factory-startup --python-exit-code 1 --python blender_check.py -- RIGGED.glb
import math
import sys

import bpy

FACIAL = ["upper_lip", "lower_lip", "mouth_corner_L", "mouth_corner_R", "brow_L", "brow_R", "jaw"]


def fail(msg):
    raise SystemExit(f"blender_check: FAIL: {msg}")


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 1:
        fail("usage: blender -b --python blender_check.py -- RIGGED.glb")
    path = argv[0]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.import_scene.gltf(filepath=path)
    if "FINISHED" not in result:
        fail(f"{path}: the glTF importer returned {result}")

    armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    if not armatures:
        fail(f"{path}: no armature after import")
    arm = next((a for a in armatures if all(b in a.data.bones for b in FACIAL)), None)
    if arm is None:
        names = sorted(b.name for a in armatures for b in a.data.bones)
        fail(f"{path}: no armature has all of {FACIAL} (bones: {names})")

    meshes = [o for o in bpy.data.objects if o.type == "MESH"
              and any(m.type == "ARMATURE" and m.object == arm for m in o.modifiers)]
    if not meshes:
        fail(f"{path}: no mesh is bound to the armature '{arm.name}' by an Armature modifier")
    face = max(meshes, key=lambda o: len(o.data.vertices))
    groups = {g.name: g.index for g in face.vertex_groups}
    missing = [b for b in FACIAL if b not in groups]
    if missing:
        fail(f"{path}: the mesh '{face.name}' lacks the vertex groups {missing} (has {sorted(groups)})")
    weighted = {b: 0 for b in FACIAL}
    index_to_name = {i: n for n, i in groups.items()}
    for v in face.data.vertices:
        for g in v.groups:
            name = index_to_name.get(g.group)
            if name in weighted and g.weight > 0.01:
                weighted[name] += 1
    empty = [b for b, n in weighted.items() if n == 0]
    if empty:
        fail(f"{path}: the vertex groups {empty} weight no vertex")

    # Open the jaw: rotate the pose bone and compare the evaluated mesh with the rest one.
    depsgraph = bpy.context.evaluated_depsgraph_get()
    rest = [v.co.copy() for v in face.evaluated_get(depsgraph).to_mesh().vertices]
    face.evaluated_get(depsgraph).to_mesh_clear()
    jaw = arm.pose.bones["jaw"]
    jaw.rotation_mode = "XYZ"
    jaw.rotation_euler = (math.radians(20.0), 0.0, 0.0)
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    posed = [v.co.copy() for v in face.evaluated_get(depsgraph).to_mesh().vertices]
    moved = sum(1 for a, b in zip(rest, posed) if (a - b).length > 1e-5)
    if moved == 0:
        fail(f"{path}: rotating the jaw pose bone moves no vertex")
    jaw_only = weighted["jaw"]
    print(f"blender_check: Blender {bpy.app.version_string}: armature '{arm.name}' with {len(arm.data.bones)} bones, "
          f"mesh '{face.name}' with {len(face.data.vertices)} vertices and groups "
          + ", ".join(f"{b}={weighted[b]}" for b in FACIAL)
          + f"; jaw rotated 20 deg moves {moved} vertices (jaw group {jaw_only})")
    print("blender_check: ok")


main()
