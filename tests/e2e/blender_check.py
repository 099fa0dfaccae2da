# Proof in a real client: Blender's glTF importer loads a rigged face written by `maskle fit` and
# shows what a user sees: an armature with the seven facial bones, the face mesh bound to it (an
# Armature modifier) with one non-empty vertex group per facial bone, the rest pose equal to the
# input face (1e-5 m), the jaw rotated 20 degrees opens the mouth (the lower lip and the chin move
# down, the upper lip and the brows stay) and the brows raised move the brows only. The regions come
# from the markers of the face (markers.json, vertex indices of the input): the lips near the outer
# lip markers, the chin below the lower lip, the brows the vertices the brow groups weight, which
# must lie above the eye markers.
# Usage: blender --background --factory-startup --python-exit-code 1 --python blender_check.py -- \
#          RIGGED.glb FACE.glb MARKERS.json
import json
import math
import struct
import sys

# Debian 12's Blender 3.4 glTF importer uses numpy.bool, which Debian's numpy 1.24 removed
# (AttributeError: module 'numpy' has no attribute 'bool'), so it imports no glTF at all. The
# alias it meant is the Python bool; set it before the importer runs (a no-op where numpy has it).
import warnings

import numpy

with warnings.catch_warnings():  # numpy 1.24 warns on the lookup of the removed name
    warnings.simplefilter("ignore")
    if not hasattr(numpy, "bool"):
        numpy.bool = bool

import bpy  # noqa: E402
from mathutils import Matrix, Quaternion, Vector  # noqa: E402

FACIAL = ["upper_lip", "lower_lip", "mouth_corner_L", "mouth_corner_R", "brow_L", "brow_R", "jaw"]
REST_TOLERANCE = 1e-5  # metres
path = "?"


def fail(msg):
    raise SystemExit(f"blender_check: FAIL: {path}: {msg}")


def gltf_to_blender(p):
    # Blender's importer turns glTF's +Y up into +Z up: (x, y, z) -> (x, -z, y).
    return numpy.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)


def node_matrix(n):
    if "matrix" in n:
        return Matrix([n["matrix"][c::4] for c in range(4)])
    t = Matrix.Translation(Vector(n.get("translation", [0, 0, 0])))
    x, y, z, w = n.get("rotation", [0, 0, 0, 1])
    r = Quaternion((w, x, y, z)).to_matrix().to_4x4()
    s = Matrix.Diagonal(Vector(n.get("scale", [1, 1, 1]) + [1]))
    return t @ r @ s


def input_positions(face_path):
    """World positions (glTF frame) of the input face: the first node with a mesh, its primitives'
    POSITION in order (the vertex order the markers index). Plain float accessors only."""
    data = open(face_path, "rb").read()
    if data[:4] != b"glTF":
        fail(f"{face_path}: not a .glb")
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + length])
    binary = data[20 + length + 8:]
    nodes = doc["nodes"]
    index = next((i for i, n in enumerate(nodes) if "mesh" in n), None)
    if index is None:
        fail(f"{face_path}: no node with a mesh")
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    world = Matrix.Identity(4)
    k = index
    while k is not None:
        world = node_matrix(nodes[k]) @ world
        k = parent.get(k)
    out = []
    for prim in doc["meshes"][nodes[index]["mesh"]]["primitives"]:
        acc = doc["accessors"][prim["attributes"]["POSITION"]]
        if acc.get("componentType") != 5126 or acc.get("type") != "VEC3" or "sparse" in acc or "bufferView" not in acc:
            fail(f"{face_path}: POSITION is not a plain float VEC3 accessor")
        view = doc["bufferViews"][acc["bufferView"]]
        stride = view.get("byteStride", 12)
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        raw = numpy.frombuffer(binary, dtype=numpy.uint8, count=stride * (acc["count"] - 1) + 12, offset=start)
        rows = numpy.lib.stride_tricks.as_strided(raw, shape=(acc["count"], 12), strides=(stride, 1))
        out.append(numpy.ascontiguousarray(rows).view("<f4").reshape(-1, 3).astype(numpy.float64))
    p = numpy.concatenate(out)
    m = numpy.array(world)
    return p @ m[:3, :3].T + m[:3, 3]


def evaluated(face):
    """World positions of the face mesh as Blender deforms it with the current pose."""
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    obj = face.evaluated_get(depsgraph)
    mesh = obj.to_mesh()
    co = numpy.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    obj.to_mesh_clear()
    m = numpy.array(face.matrix_world)
    return co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]


def main():
    global path
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 3:
        fail("usage: blender -b --python blender_check.py -- RIGGED.glb FACE.glb MARKERS.json")
    path, face_path, markers_path = argv
    markers = json.load(open(markers_path))["markers"]
    source = gltf_to_blender(input_positions(face_path))

    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.import_scene.gltf(filepath=path)
    if "FINISHED" not in result:
        fail(f"the glTF importer returned {result}")

    armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    if not armatures:
        fail("no armature after import")
    arm = next((a for a in armatures if all(b in a.data.bones for b in FACIAL)), None)
    if arm is None:
        names = sorted(b.name for a in armatures for b in a.data.bones)
        fail(f"no armature has all of {FACIAL} (bones: {names})")
    meshes = [o for o in bpy.data.objects if o.type == "MESH"
              and any(m.type == "ARMATURE" and m.object == arm for m in o.modifiers)]
    if not meshes:
        fail(f"no mesh is bound to the armature '{arm.name}' by an Armature modifier")
    face = max(meshes, key=lambda o: len(o.data.vertices))
    V = len(face.data.vertices)
    if V != len(source):
        fail(f"the mesh '{face.name}' has {V} vertices, the input face {len(source)}")

    summary = check_pose(arm, face, source, markers)
    print(f"blender_check: Blender {bpy.app.version_string}: {summary}")
    print("blender_check: ok")


def check_pose(arm, face, source, markers):
    """What a user sees of the rig: the facial bones' vertex groups, the rest pose equal to `source`
    (world positions in the mesh's vertex order), the jaw and the brows posed. `markers` index the
    mesh's vertices. Returns a one-line summary; fails with a message."""
    V = len(face.data.vertices)
    groups = {g.name: g.index for g in face.vertex_groups}
    missing = [b for b in FACIAL if b not in groups]
    if missing:
        fail(f"the mesh '{face.name}' lacks the vertex groups {missing} (has {sorted(groups)})")
    weight = {b: numpy.zeros(V) for b in FACIAL}
    by_index = {i: n for n, i in groups.items() if n in weight}
    for v in face.data.vertices:
        for g in v.groups:
            if g.group in by_index:
                weight[by_index[g.group]][v.index] = g.weight
    counts = {b: int((weight[b] > 0.01).sum()) for b in FACIAL}
    empty = [b for b, n in counts.items() if n == 0]
    if empty:
        fail(f"the vertex groups {empty} weight no vertex")

    # The rest pose: Blender's deformed mesh equals the input face, vertex for vertex.
    rest = evaluated(face)
    rest_error = float(numpy.abs(rest - source).max())
    if not rest_error <= REST_TOLERANCE:
        fail(f"the rest pose differs from the input face by {rest_error:.3g} m (tolerance {REST_TOLERANCE})")

    for name, i in markers.items():
        if not 0 <= i < V:
            fail(f"marker {name} = {i} is not a vertex of the {V}")
    mk = {n: rest[i] for n, i in markers.items()}
    mouth_width = float(numpy.linalg.norm(mk["mouth_corner_left"] - mk["mouth_corner_right"]))
    left = (mk["mouth_corner_left"] - mk["mouth_corner_right"]) / mouth_width
    up = (mk["eye_left_inner"] + mk["eye_right_inner"]) / 2 - (mk["mouth_corner_left"] + mk["mouth_corner_right"]) / 2
    up -= left * up.dot(left)
    up /= numpy.linalg.norm(up)
    height = rest @ up

    def near(centre, side, radius=0.15):
        return numpy.nonzero((numpy.linalg.norm(rest - centre, axis=1) < radius * mouth_width) & side)[0]

    lower = near(mk["lower_lip_bottom"], height < height[markers["lower_lip_top"]])
    upper = near(mk["upper_lip_top"], height > height[markers["upper_lip_bottom"]])
    # The chin: around the vertex nearest to 0.6 mouth widths below the lower lip marker.
    chin_vertex = int(numpy.argmin(numpy.linalg.norm(rest - (mk["lower_lip_bottom"] - 0.6 * mouth_width * up), axis=1)))
    chin = near(rest[chin_vertex], height < height[markers["lower_lip_bottom"]], 0.25)
    eyes_top = max(height[markers[n]] for n in ("eye_left_inner", "eye_left_outer", "eye_right_inner", "eye_right_outer"))
    brows = {b: numpy.nonzero(weight[b] >= 0.5)[0] for b in ("brow_L", "brow_R")}
    for b, ids in brows.items():
        if len(ids) == 0:
            fail(f"no vertex has a {b} weight of 0.5 or more")
        if not (height[ids] > eyes_top).all():
            fail(f"{b} weights {int((height[ids] <= eyes_top).sum())} vertices at or below the eye markers")
    brow = numpy.concatenate(list(brows.values()))
    if len(lower) < 3 or len(upper) < 3 or len(chin) < 3:
        fail(f"too few vertices near the markers (lower lip {len(lower)}, upper lip {len(upper)}, chin {len(chin)})")

    world_to_arm = arm.matrix_world.to_3x3().inverted()

    def bone_local(name, v):
        return arm.data.bones[name].matrix_local.to_3x3().inverted() @ (world_to_arm @ Vector(v))

    def reset():
        for pb in arm.pose.bones:
            pb.rotation_mode = "QUATERNION"
            pb.rotation_quaternion = (1, 0, 0, 0)
            pb.location = (0, 0, 0)

    # Open the jaw: 20 degrees about the character's left axis (a positive angle lowers the chin).
    reset()
    arm.pose.bones["jaw"].rotation_quaternion = Quaternion(bone_local("jaw", left).normalized(), math.radians(20.0))
    jaw_posed = evaluated(face)
    # Raise the brows by 0.1 mouth widths.
    reset()
    for b in ("brow_L", "brow_R"):
        arm.pose.bones[b].location = bone_local(b, 0.1 * mouth_width * up)
    brow_posed = evaluated(face)
    reset()

    def down(posed, ids):
        return -((posed[ids] - rest[ids]) @ up)

    def moved(posed, ids):
        return float(numpy.linalg.norm(posed[ids] - rest[ids], axis=1).max())

    def mm(x):
        return f"{1000 * x:.2f}"

    lower_down = down(jaw_posed, lower)
    lower_mean = float(lower_down.mean())
    lower_movers = int((lower_down > 1e-3 * mouth_width).sum())
    marker_down = float(down(jaw_posed, [markers["lower_lip_bottom"]])[0])
    chin_mean = float(down(jaw_posed, chin).mean())
    jaw_upper = moved(jaw_posed, upper)
    jaw_brows = moved(jaw_posed, brow)
    brow_up = float(-down(brow_posed, brow).mean())
    brow_lips = moved(brow_posed, numpy.concatenate([lower, upper, chin]))
    parents = ", ".join(f"{b.name}<{b.parent.name}" for b in arm.data.bones if b.parent and b.parent.parent)
    summary = (f"armature '{arm.name}' with {len(arm.data.bones)} bones" + (f" ({parents})" if parents else "")
               + f", mesh '{face.name}' with {V} vertices and groups " + ", ".join(f"{b}={counts[b]}" for b in FACIAL)
               + f"; rest pose error {rest_error:.2g} m; jaw +20 deg: lower lip ({len(lower)} vertices) down"
               f" {mm(lower_mean)} mm mean, {lower_movers} move, its marker down {mm(marker_down)} mm, chin ({len(chin)})"
               f" down {mm(chin_mean)} mm, upper lip ({len(upper)}) {mm(jaw_upper)} mm and brows ({len(brow)})"
               f" {mm(jaw_brows)} mm at most; brows up {mm(0.1 * mouth_width)} mm: brows up {mm(brow_up)} mm mean,"
               f" lips and chin {mm(brow_lips)} mm at most")
    if not lower_mean > 0.02 * mouth_width:
        fail(f"opening the jaw moves the lower lip down only {mm(lower_mean)} mm on average")
    if not lower_movers * 2 >= len(lower):
        fail(f"opening the jaw moves only {lower_movers} of {len(lower)} lower-lip vertices")
    if not marker_down > 0.02 * mouth_width:
        fail(f"opening the jaw moves the lower_lip_bottom marker down only {mm(marker_down)} mm")
    if not chin_mean > 0.02 * mouth_width:
        fail(f"opening the jaw moves the chin down only {mm(chin_mean)} mm on average")
    if not jaw_upper < 0.1 * lower_mean:
        fail(f"the upper lip moves {mm(jaw_upper)} mm with the jaw")
    if not jaw_brows < 0.1 * lower_mean:
        fail(f"the brows move {mm(jaw_brows)} mm with the jaw")
    if not brow_up > 0.05 * mouth_width:
        fail(f"raising the brow bones moves the brows up only {mm(brow_up)} mm on average")
    if not brow_lips < 0.1 * brow_up:
        fail(f"the lips or the chin move {mm(brow_lips)} mm with the brows")
    return summary


if __name__ == "__main__":
    main()
