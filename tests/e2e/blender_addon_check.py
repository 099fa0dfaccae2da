# The Blender add-on (src/blender/maskle_blender, docs/blender.md) in Debian's Blender, headless:
# installs the add-on's zip, imports the example face with Blender's glTF importer, puts the ten
# markers into ten vertex groups and runs bpy.ops.maskle.rig_face(). Then checks what a user sees:
# the Maskle's bones with the CLI's tree (lower_lip under jaw) and joint positions, the vertex
# groups and the Armature modifier, the rest pose equal to the input, the jaw opening the mouth and
# the brows raising the brows only (blender_check.check_pose), and the weights equal to those of
# `maskle fit` on the same face and markers. Also: a markers file, the automatic markers (the same
# as `maskle markers` finds), a moved, rotated and scaled object, and the errors reported in the UI.
# Usage: BLENDER_USER_SCRIPTS=EMPTY_DIR PYTHONPATH=MODULE_DIR blender --background --factory-startup \
#   --python-exit-code 1 --python blender_addon_check.py -- ADDON.zip FACE.glb MARKERS.json CLI.glb \
#   CLI_MARKERS.json TMP_DIR
import json
import math
import os
import struct
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_check  # noqa: E402  (sets the numpy.bool shim Blender's glTF importer needs)
from blender_check import FACIAL, evaluated, gltf_to_blender, input_positions, node_matrix  # noqa: E402

import addon_utils  # noqa: E402
import bpy  # noqa: E402
import numpy  # noqa: E402
from mathutils import Matrix, Vector  # noqa: E402
from mathutils.kdtree import KDTree  # noqa: E402

WEIGHT_TOLERANCE = 1e-4
JOINT_TOLERANCE = 1e-5  # metres


def fail(msg):
    raise SystemExit(f"blender_addon_check: FAIL: {msg}")


def say(msg):
    print(f"blender_addon_check: {msg}", flush=True)


def read_glb(p):
    data = open(p, "rb").read()
    if data[:4] != b"glTF":
        fail(f"{p}: not a .glb")
    length = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20:20 + length]), data[20 + length + 8:]


def accessor(doc, binary, i):
    """A plain (not sparse) accessor as a float64 array of (count, width), normalized integers scaled."""
    a = doc["accessors"][i]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}[a["type"]]
    dtype = {5121: "<u1", 5123: "<u2", 5125: "<u4", 5126: "<f4"}[a["componentType"]]
    view = doc["bufferViews"][a["bufferView"]]
    size = numpy.dtype(dtype).itemsize * width
    stride = view.get("byteStride", size)
    start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    raw = numpy.frombuffer(binary, dtype=numpy.uint8, count=stride * (a["count"] - 1) + size, offset=start)
    rows = numpy.lib.stride_tricks.as_strided(raw, shape=(a["count"], size), strides=(stride, 1))
    out = numpy.ascontiguousarray(rows).view(dtype).reshape(-1, width).astype(numpy.float64)
    if a.get("normalized"):
        out /= numpy.iinfo(dtype).max
    return out


def cli_rig(p):
    """The rig `maskle fit` wrote: joint names, parent names, world joint positions (glTF frame)
    and the dense weights (V, J) of the skinned mesh's vertices, in the input's vertex order."""
    doc, binary = read_glb(p)
    nodes = doc["nodes"]
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}

    def world(k):
        m = Matrix.Identity(4)
        while k is not None:
            m = node_matrix(nodes[k]) @ m
            k = parent.get(k)
        return m

    node = next(n for n in nodes if "skin" in n and "mesh" in n)
    joints = doc["skins"][node["skin"]]["joints"]
    names = [nodes[j].get("name", "") for j in joints]
    parents = [nodes[parent[j]].get("name") if parent.get(j) in joints else None for j in joints]
    positions = numpy.array([list(world(j).translation) for j in joints])
    blocks = []
    for prim in doc["meshes"][node["mesh"]]["primitives"]:
        ids = accessor(doc, binary, prim["attributes"]["JOINTS_0"]).astype(int)
        w = accessor(doc, binary, prim["attributes"]["WEIGHTS_0"])
        dense = numpy.zeros((len(ids), len(joints)))
        for k in range(4):
            numpy.add.at(dense, (numpy.arange(len(ids)), ids[:, k]), w[:, k])
        blocks.append(dense)
    return names, parents, positions, numpy.concatenate(blocks)


def clear_scene():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    for collection in (bpy.data.meshes, bpy.data.armatures, bpy.data.materials):
        for d in list(collection):
            collection.remove(d)


def import_face(face_path):
    clear_scene()
    result = bpy.ops.import_scene.gltf(filepath=face_path)
    if "FINISHED" not in result:
        fail(f"the glTF importer returned {result} for {face_path}")
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    if len(meshes) != 1:
        fail(f"{face_path}: {len(meshes)} meshes after import, want 1")
    face = meshes[0]
    for o in bpy.data.objects:
        o.select_set(o == face)
    bpy.context.view_layer.objects.active = face
    return face


def vertex_map(face, source):
    """For each of the mesh's vertices the input vertex at its position (world, Blender axes)."""
    co = evaluated(face)
    tree = KDTree(len(source))
    for i, p in enumerate(source):
        tree.insert(Vector(p), i)
    tree.balance()
    out = numpy.empty(len(co), dtype=int)
    for k, p in enumerate(co):
        _, i, d = tree.find(Vector(p))
        if d > 1e-6:
            fail(f"the imported vertex {k} is {d:.3g} m from every input vertex")
        out[k] = i
    return out


def set_marker_groups(face, markers):
    for name, k in markers.items():
        g = face.vertex_groups.get(name) or face.vertex_groups.new(name=name)
        g.add([int(k)], 1.0, "REPLACE")


def rig_face(label, **kwargs):
    """Runs the operator; a Python caller sees an ERROR report as a RuntimeError."""
    before = {o.name for o in bpy.data.objects}
    try:
        result = bpy.ops.maskle.rig_face(**kwargs)
    except RuntimeError as e:
        fail(f"{label}: rig_face reported an error: {e}")
    if result != {"FINISHED"}:
        fail(f"{label}: rig_face returned {result}")
    new = [o for o in bpy.data.objects if o.name not in before]
    if len(new) != 1 or new[0].type != "ARMATURE":
        fail(f"{label}: rig_face made {[o.name for o in new]}, want one armature")
    return new[0]


class Call:
    """Stands for the operator instance: its properties and what it reports."""

    def __init__(self, **kwargs):
        self.markers_path, self.auto_markers, self.maskle_path = "", False, ""
        self.__dict__.update(kwargs)
        self.reports = []

    def report(self, kind, message):
        self.reports.append((set(kind), message))


def rig_error(label, want, **kwargs):
    """Runs the operator where it must fail: its execute() returns CANCELLED with one ERROR report
    containing `want`; through bpy.ops (as the UI runs it) the same report, no armature and no
    modifier made."""
    call = Call(**kwargs)
    result = bpy.types.MASKLE_OT_rig_face.execute(call, bpy.context)
    if result != {"CANCELLED"} or [k for k, _ in call.reports] != [{"ERROR"}] or want not in call.reports[0][1]:
        fail(f"{label}: execute() returned {result} with the reports {call.reports}, want CANCELLED and an error"
             f" with {want!r}")
    before = {o.name for o in bpy.data.objects}
    face = bpy.context.active_object
    modifiers = len(face.modifiers)
    try:
        result = bpy.ops.maskle.rig_face(**kwargs)
    except RuntimeError as e:
        message = str(e)
        if not message.startswith("Error: ") or want not in message:
            fail(f"{label}: the report is {message!r}, want an error with {want!r}")
        if "Traceback" in message or "\n" in message.strip():
            fail(f"{label}: the report is not one line: {message!r}")
        if {o.name for o in bpy.data.objects} != before or len(face.modifiers) != modifiers:
            fail(f"{label}: rig_face reported an error but changed the scene")
        say(f"{label}: {message.strip()}")
        return
    fail(f"{label}: rig_face returned {result} without an error report")


def check_bound(label, face, arm, cli_names, cli_parents):
    bones = sorted(b.name for b in arm.data.bones)
    if bones != sorted(cli_names):
        fail(f"{label}: the armature's bones are {bones}, the CLI's joints {cli_names}")
    for name, p in zip(cli_names, cli_parents):
        b = arm.data.bones[name]
        if (b.parent.name if b.parent else None) != p:
            fail(f"{label}: the bone {b.name}'s parent is {b.parent.name if b.parent else None}, the CLI's {p}")
    if arm.data.bones["lower_lip"].parent is None or arm.data.bones["lower_lip"].parent.name != "jaw":
        fail(f"{label}: lower_lip does not hang under jaw")
    mods = [m for m in face.modifiers if m.type == "ARMATURE"]
    if len(mods) != 1 or mods[0].object != arm:
        fail(f"{label}: the mesh has the Armature modifiers {[(m.name, m.object) for m in mods]},"
             f" want one on '{arm.name}'")
    missing = [n for n in cli_names if n not in face.vertex_groups]
    if missing:
        fail(f"{label}: the mesh has no vertex groups {missing}")


def group_weights(face, names):
    """(V, J) weights of the vertex groups named `names`."""
    col = {face.vertex_groups[n].index: j for j, n in enumerate(names)}
    out = numpy.zeros((len(face.data.vertices), len(names)))
    for v in face.data.vertices:
        for g in v.groups:
            if g.group in col:
                out[v.index, col[g.group]] = g.weight
    return out


def bone_heads(arm, names):
    """World positions (Blender axes) of the heads at rest of the bones `names`."""
    return numpy.array([list(arm.matrix_world @ arm.data.bones[n].head_local) for n in names])


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 6:
        fail("usage: blender -b --python blender_addon_check.py -- ADDON.zip FACE.glb MARKERS.json CLI.glb "
             "CLI_MARKERS.json TMP_DIR")
    zip_path, face_path, markers_path, cli_path, cli_markers_path, tmp = argv
    blender_check.path = face_path
    markers = json.load(open(markers_path))["markers"]
    cli_auto = json.load(open(cli_markers_path))["markers"]
    source = gltf_to_blender(input_positions(face_path))
    cli_names, cli_parents, cli_joints, cli_weights = cli_rig(cli_path)
    if len(cli_weights) != len(source):
        fail(f"{cli_path}: {len(cli_weights)} skinned vertices, the input {len(source)}")

    # Install the zip into the user scripts folder (BLENDER_USER_SCRIPTS, an empty folder) and enable it.
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scripts = bpy.utils.script_path_user()
    if not scripts or not os.environ.get("BLENDER_USER_SCRIPTS") or \
            os.path.realpath(scripts) != os.path.realpath(os.environ["BLENDER_USER_SCRIPTS"]):
        fail(f"the user scripts folder is {scripts}, not BLENDER_USER_SCRIPTS")
    result = bpy.ops.preferences.addon_install(filepath=zip_path)
    if result != {"FINISHED"}:
        fail(f"addon_install({zip_path}) returned {result}")
    addon = addon_utils.enable("maskle_blender", default_set=True, handle_error=None)
    if addon is None or not hasattr(bpy.types, "MASKLE_PT_rig_face"):
        fail("the add-on maskle_blender did not enable (no panel registered)")
    if not os.path.realpath(addon.__file__).startswith(os.path.realpath(scripts)):
        fail(f"the add-on was loaded from {addon.__file__}, not from the installed zip")
    info = addon.bl_info
    panel = bpy.types.MASKLE_PT_rig_face
    say(f"Blender {bpy.app.version_string}: add-on '{info['name']}' {info['version']} installed from the zip into"
        f" the user scripts folder; panel '{panel.bl_label}' in the {panel.bl_space_type} {panel.bl_region_type}"
        f" region, category '{panel.bl_category}'")
    if (panel.bl_space_type, panel.bl_region_type, panel.bl_category) != ("VIEW_3D", "UI", "Maskle"):
        fail("the panel is not in the 3D view's sidebar under Maskle")

    # 1. Markers from ten vertex groups, on the face as Blender's glTF importer makes it.
    face = import_face(face_path)
    to_input = vertex_map(face, source)
    V = len(face.data.vertices)
    bijective = V == len(source) and len(set(to_input.tolist())) == V
    say(f"imported '{face.name}': {V} vertices ({len(source)} in the file), "
        + ("each at the position of one input vertex" if bijective else "not one to one with the input's")
        + (", in the file's order" if bijective and (to_input == numpy.arange(V)).all() else ""))
    # The imported vertex of each input vertex (the first one where the importer split a vertex).
    to_blender = {}
    for k, i in enumerate(to_input.tolist()):
        to_blender.setdefault(i, k)
    local_markers = {n: to_blender[i] for n, i in markers.items()}
    set_marker_groups(face, local_markers)
    arm = rig_face("vertex groups")
    check_bound("vertex groups", face, arm, cli_names, cli_parents)
    summary = check_pose(arm, face, source[to_input], local_markers)
    say(f"vertex groups: {summary}")
    heads = bone_heads(arm, cli_names)
    joint_error = float(numpy.abs(heads - gltf_to_blender(cli_joints)).max())
    # The weights against the CLI's, per vertex matched by position.
    weights = group_weights(face, cli_names)
    difference = numpy.abs(weights - cli_weights[to_input])
    worst = int(numpy.argmax(difference.max(axis=1)))
    say(f"vertex groups: joints {joint_error:.2g} m from the CLI's, weights of {V} vertices differ from the CLI's by"
        f" {difference.max():.2g} at most (imported vertex {worst}, input vertex {to_input[worst]})")
    if not joint_error <= JOINT_TOLERANCE:
        fail(f"the bone heads are {joint_error:.3g} m from the CLI's joints (tolerance {JOINT_TOLERANCE})")
    if not difference.max() <= WEIGHT_TOLERANCE:
        fail(f"the weights differ from the CLI's by {difference.max():.3g} (tolerance {WEIGHT_TOLERANCE}) at the"
             f" imported vertex {worst}: {weights[worst]} vs {cli_weights[to_input[worst]]}")
    if dict(arm["maskle_markers"]) != local_markers:
        fail(f"the armature records the markers {dict(arm['maskle_markers'])}, want {local_markers}")
    # The bones' axes as docs/blender.md gives them: -20 degrees about the jaw's X opens the mouth,
    # +Z moves the brows up.
    rest = evaluated(face)
    lip, brow_vertex = local_markers["lower_lip_bottom"], int(numpy.argmax(weights[:, cli_names.index("brow_L")]))
    up = Vector(rest[local_markers["eye_left_inner"]] - rest[local_markers["mouth_corner_left"]]).normalized()
    pose = arm.pose.bones["jaw"]
    pose.rotation_mode = "XYZ"
    pose.rotation_euler = (math.radians(-20), 0, 0)
    lip_down = -Vector(evaluated(face)[lip] - rest[lip]).dot(up)
    pose.rotation_euler = (0, 0, 0)
    arm.pose.bones["brow_L"].location = (0, 0, 0.005)
    brow_up = Vector(evaluated(face)[brow_vertex] - rest[brow_vertex]).dot(up)
    arm.pose.bones["brow_L"].location = (0, 0, 0)
    say(f"bone axes: jaw -20 deg about X moves the lower lip marker down {1000 * lip_down:.2f} mm, brow_L +5 mm"
        f" along Z moves its most weighted vertex up {1000 * brow_up:.2f} mm")
    if not lip_down > 0.005 or not brow_up > 0.002:
        fail("the bones' local axes are not those docs/blender.md gives")

    # 2. The errors, reported in the UI (a Python caller gets the ERROR report as a RuntimeError).
    face.vertex_groups.remove(face.vertex_groups["eye_right_outer"])
    rig_error("a missing marker group", "no vertex group eye_right_outer")
    face.vertex_groups.new(name="eye_right_outer").add([local_markers["eye_right_outer"], 0], 1.0, "REPLACE")
    rig_error("a marker group of two vertices", "eye_right_outer holds 2 vertices")
    missing_file = os.path.join(tmp, "no_such_markers.json")
    rig_error("a missing markers file", missing_file, markers_path=missing_file)
    bad = os.path.join(tmp, "bad_markers.json")
    json.dump({"markers": {**local_markers, "eye_left_inner": V + 7}}, open(bad, "w"))
    rig_error("a marker index outside the mesh", "eye_left_inner", markers_path=bad)
    rig_error("a file and the search at once", "not both", markers_path=bad, auto_markers=True)
    missing_maskle = os.path.join(tmp, "no_such_maskle.glb")
    rig_error("a missing Maskle", missing_maskle, auto_markers=True, maskle_path=missing_maskle)

    # 3. A markers file (the same markers, this mesh's indices): the same rig as from the groups.
    good = os.path.join(tmp, "markers.json")
    json.dump({"markers": local_markers}, open(good, "w"))
    for g in [g for g in face.vertex_groups if g.name in local_markers]:
        face.vertex_groups.remove(g)
    bpy.ops.object.mode_set(mode="EDIT")  # the operator leaves edit mode itself
    arm_file = rig_face("markers file", markers_path=good)
    if face.mode != "OBJECT":
        fail(f"the mesh is left in {face.mode} mode")
    check_bound("markers file", face, arm_file, cli_names, cli_parents)
    if face.modifiers[0].object != arm_file or len(face.modifiers) != 1:
        fail("rigging again does not replace the Armature modifier")
    if not (group_weights(face, cli_names) == weights).all() or not (bone_heads(arm_file, cli_names) == heads).all():
        fail("the markers file gives another rig than the same markers in vertex groups")
    say(f"markers file: the same bones and weights as the vertex groups; the modifier now deforms by '{arm_file.name}'")

    # 4. The automatic markers: those of `maskle markers`, and a rig that opens the mouth.
    face = import_face(face_path)
    arm_auto = rig_face("automatic markers", auto_markers=True)
    found = {n: int(to_input[k]) for n, k in dict(arm_auto["maskle_markers"]).items()}
    if found != cli_auto:
        fail(f"the automatic markers are {found}, `maskle markers` finds {cli_auto}")
    check_bound("automatic markers", face, arm_auto, cli_names, cli_parents)
    summary = check_pose(arm_auto, face, source[to_input], dict(arm_auto["maskle_markers"]))
    say(f"automatic markers: the ten of `maskle markers`; {summary}")

    # 5. An object moved, rotated and scaled: the fit sees the face in world space, the armature
    # takes the object's transform, the bones follow the face.
    face = import_face(face_path)
    transform = Matrix.Translation((0.3, -0.2, 1.0)) @ Matrix.Rotation(math.radians(30), 4, "Z") @ Matrix.Scale(2.0, 4)
    face.matrix_world = transform
    bpy.context.view_layer.update()
    set_marker_groups(face, local_markers)
    arm_moved = rig_face("moved object")
    if (numpy.abs(numpy.array(arm_moved.matrix_world) - numpy.array(transform)) > 1e-6).any():
        fail("the armature does not take the object's transform")
    check_bound("moved object", face, arm_moved, cli_names, cli_parents)
    moved_source = source[to_input] @ numpy.array(transform)[:3, :3].T + numpy.array(transform)[:3, 3]
    summary = check_pose(arm_moved, face, moved_source, local_markers)
    want = heads @ numpy.array(transform)[:3, :3].T + numpy.array(transform)[:3, 3]
    moved_error = float(numpy.abs(bone_heads(arm_moved, cli_names) - want).max())
    # The fit is not bitwise invariant under a rigid motion: rounding flips a discrete choice at a
    # few vertices (docs/blender.md), so the weights are compared vertex by vertex, not as a whole.
    moved_difference = numpy.abs(group_weights(face, cli_names) - weights).max(axis=1)
    changed = int((moved_difference > 1e-3).sum())
    say(f"moved object: bone heads {moved_error:.2g} m from the moved rig's; weights of {changed} of {V} vertices"
        f" differ from the unmoved rig's by more than 1e-3 ({moved_difference.max():.2g} at most, mean"
        f" {moved_difference.mean():.2g}); {summary}")
    if not moved_error <= 2 * JOINT_TOLERANCE:
        fail(f"the moved object's bone heads are {moved_error:.3g} m from the moved rig's")
    if not changed <= 0.01 * V:
        fail(f"the moved object's weights differ from the unmoved one's at {changed} of {V} vertices")

    # 6. A mesh without a face: the automatic search cannot find one (maskle.FitError).
    clear_scene()
    bpy.ops.mesh.primitive_torus_add(major_radius=0.1, minor_radius=0.03)
    rig_error("a torus searched for a face", "no face found", auto_markers=True)
    # 7. Blender without the module on its path: the report says what to do.
    module = sys.modules["maskle"]
    sys.modules["maskle"] = None  # makes `import maskle` raise ImportError
    try:
        rig_error("no maskle module", "PYTHONPATH", auto_markers=True)
    finally:
        sys.modules["maskle"] = module
    print("blender_addon_check: ok")


def check_pose(arm, face, source, markers):
    blender_check.path = f"rig_face on {face.name}"
    return blender_check.check_pose(arm, face, source, markers)


main()
