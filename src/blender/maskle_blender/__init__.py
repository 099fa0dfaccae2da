bl_info = {
    "name": "Maskle face rig",
    "author": "maskle",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Maskle",
    "description": "Rigs the active face mesh with the Maskle method (the maskle Python module)",
    "category": "Rigging",
}

# The Blender add-on of maskle (docs/blender.md): the operator maskle.rig_face fits the Maskle to
# the active mesh with maskle.fit_arrays and builds what Blender's glTF importer builds from the
# CLI's output: an armature with the Maskle's bones, one vertex group per bone with the skin
# weights, and an Armature modifier. The maskle module is imported from sys.path when the operator
# runs, so the add-on registers without it and says what is missing.

import bpy
import numpy
from bpy.props import BoolProperty, PointerProperty, StringProperty
from mathutils import Vector

# The ten markers (docs/formats.md); "left" is the character's left.
MARKER_NAMES = (
    "mouth_corner_left",
    "mouth_corner_right",
    "upper_lip_top",
    "upper_lip_bottom",
    "lower_lip_top",
    "lower_lip_bottom",
    "eye_left_inner",
    "eye_left_outer",
    "eye_right_inner",
    "eye_right_outer",
)
MODIFIER_NAME = "Maskle"


class MarkersError(ValueError):
    """The markers asked for cannot be had: a marker vertex group missing or not of one vertex, or
    a markers file and the search asked for at once."""


# The fit works in glTF's frame (+Y up, the face looking along +Z), the one a first guess of the
# face's orientation assumes. Blender is +Z up; its glTF importer maps glTF (x, y, z) to Blender
# (x, -z, y). The add-on applies the inverse before the fit and the same map to the joints after.
def blender_to_gltf(p):
    return numpy.stack([p[:, 0], p[:, 2], -p[:, 1]], axis=1)


def gltf_to_blender(p):
    return numpy.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)


def face_arrays(obj):
    """The mesh's vertices in world space (glTF axes) and its triangles (Blender's loop triangles,
    counter-clockwise seen from the front; reversed when the object's transform mirrors)."""
    mesh = obj.data
    co = numpy.empty(len(mesh.vertices) * 3, dtype=numpy.float32)
    mesh.vertices.foreach_get("co", co)
    world = numpy.array(obj.matrix_world, dtype=numpy.float64)
    positions = co.reshape(-1, 3).astype(numpy.float64) @ world[:3, :3].T + world[:3, 3]
    mesh.calc_loop_triangles()
    triangles = numpy.empty(len(mesh.loop_triangles) * 3, dtype=numpy.int64)
    mesh.loop_triangles.foreach_get("vertices", triangles)
    triangles = triangles.reshape(-1, 3)
    if numpy.linalg.det(world[:3, :3]) < 0:
        triangles = triangles[:, ::-1].copy()
    return blender_to_gltf(positions), triangles


def group_markers(obj):
    """The ten markers from the vertex groups named like them, each holding exactly one vertex."""
    index = {g.name: g.index for g in obj.vertex_groups}
    missing = [n for n in MARKER_NAMES if n not in index]
    if missing:
        raise MarkersError(
            f"the mesh '{obj.name}' has no vertex group {', '.join(missing)}: assign one vertex to each of the "
            "ten marker groups, or give a markers file, or find the markers automatically"
        )
    members = {index[n]: [] for n in MARKER_NAMES}
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group in members:
                members[g.group].append(v.index)
    markers = {}
    for name in MARKER_NAMES:
        vertices = members[index[name]]
        if len(vertices) != 1:
            raise MarkersError(
                f"the mesh '{obj.name}': the vertex group {name} holds {len(vertices)} vertices; a marker group "
                "holds exactly one"
            )
        markers[name] = vertices[0]
    return markers


def face_frame(positions, markers):
    """The face's left, up and forward unit vectors (world, glTF axes) from the markers."""
    p = {n: positions[i] for n, i in markers.items()}
    left = p["mouth_corner_left"] - p["mouth_corner_right"]
    width = float(numpy.linalg.norm(left))
    left = left / width
    up = (p["eye_left_inner"] + p["eye_right_inner"]) / 2 - (p["mouth_corner_left"] + p["mouth_corner_right"]) / 2
    up = up - left * up.dot(left)
    up = up / numpy.linalg.norm(up)
    return left, up, numpy.cross(left, up), width


def build_rig(context, obj, rig, positions):
    """The armature (at the object's transform, bones in the object's space), the vertex groups
    with the weights, and the Armature modifier. Returns the armature object."""
    names = list(rig.joint_names)
    parents = list(rig.joint_parents)
    world = obj.matrix_world.copy()
    to_local = world.inverted()
    heads = gltf_to_blender(numpy.asarray(rig.joint_positions, dtype=numpy.float64))
    # Each bone points forward out of the face, its Z axis up, its length half the mouth's width.
    left, up, forward, width = face_frame(positions, rig.markers)
    up_b, forward_b = (Vector(gltf_to_blender(d[None, :])[0]) for d in (up, forward))

    data = bpy.data.armatures.new(f"{obj.name}_maskle")
    arm = bpy.data.objects.new(data.name, data)
    for collection in obj.users_collection:
        collection.objects.link(arm)
    arm.matrix_world = world
    arm.show_in_front = True
    arm["maskle_markers"] = {n: int(i) for n, i in rig.markers.items()}  # the markers the fit used

    for o in context.view_layer.objects:
        o.select_set(False)
    context.view_layer.objects.active = arm
    arm.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    bones = []
    for name, head in zip(names, heads):
        head = Vector(head)
        b = data.edit_bones.new(name)
        b.head = to_local @ head
        b.tail = to_local @ (head + 0.5 * width * forward_b)
        b.align_roll(to_local.to_3x3() @ up_b)
        bones.append(b)
    for b, parent in zip(bones, parents):
        if parent >= 0:
            b.parent = bones[parent]
            b.use_connect = False
    bpy.ops.object.mode_set(mode="OBJECT")

    # One vertex group per bone with its weights (groups of the same names are replaced).
    weights = numpy.asarray(rig.weights)
    for j, name in enumerate(names):
        old = obj.vertex_groups.get(name)
        if old is not None:
            obj.vertex_groups.remove(old)
        group = obj.vertex_groups.new(name=name)
        column = weights[:, j]
        for i in numpy.nonzero(column > 0)[0].tolist():
            group.add([i], float(column[i]), "REPLACE")

    old = obj.modifiers.get(MODIFIER_NAME)
    if old is not None:
        obj.modifiers.remove(old)
    modifier = obj.modifiers.new(MODIFIER_NAME, "ARMATURE")
    modifier.object = arm
    modifier.use_vertex_groups = True

    arm.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj
    return arm


class MASKLE_OT_rig_face(bpy.types.Operator):
    """Rig the active face mesh with the Maskle: an armature, weighted vertex groups and an Armature
    modifier. Markers from the ten marker vertex groups, a markers file, or found automatically"""

    bl_idname = "maskle.rig_face"
    bl_label = "Rig Face"
    bl_options = {"REGISTER", "UNDO"}

    markers_path: StringProperty(
        name="Markers File",
        description="A markers JSON file ({\"markers\": {name: vertex index}}, indices of this mesh's vertices); "
        "empty: the ten marker vertex groups",
        subtype="FILE_PATH",
        default="",
    )
    auto_markers: BoolProperty(
        name="Find Markers Automatically",
        description="Find the ten markers with maskle's automatic marker search (no vertex groups, no file)",
        default=False,
    )
    maskle_path: StringProperty(
        name="Maskle",
        description="The Maskle (.glb) to fit; empty: the default Maskle",
        subtype="FILE_PATH",
        default="",
    )

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"

    def execute(self, context):
        try:
            import maskle
        except ImportError as e:
            self.report({"ERROR"}, f"maskle: the Python module maskle is not on Blender's sys.path ({e}); "
                        "start Blender with PYTHONPATH=<build>/python or run cmake --install (docs/blender.md)")
            return {"CANCELLED"}
        obj = context.active_object
        if obj.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        try:
            if self.auto_markers and self.markers_path:
                raise MarkersError("give a markers file or find the markers automatically, not both")
            if self.auto_markers:
                markers, source = None, "found automatically"
            elif self.markers_path:
                markers = bpy.path.abspath(self.markers_path)
                source = f"from {markers}"
            else:
                markers, source = group_markers(obj), "from the vertex groups"
            positions, triangles = face_arrays(obj)
            maskle_path = bpy.path.abspath(self.maskle_path) if self.maskle_path else None
            rig = maskle.fit_arrays(positions, triangles, markers=markers, maskle=maskle_path)
        except (MarkersError, maskle.InputError, maskle.FitError, maskle.OutputError) as e:
            self.report({"ERROR"}, f"maskle: {e}")
            return {"CANCELLED"}
        arm = build_rig(context, obj, rig, positions)
        for w in rig.warnings:
            self.report({"WARNING"}, f"maskle: warning: {w}")
        self.report({"INFO"}, f"maskle: rigged '{obj.name}' with the armature '{arm.name}' "
                    f"({len(rig.joint_names)} bones), markers {source}")
        return {"FINISHED"}


class MaskleSettings(bpy.types.PropertyGroup):
    """The panel's choices, handed to maskle.rig_face."""

    markers_path: StringProperty(
        name="Markers File",
        description="A markers JSON file of this mesh's vertex indices; empty: the ten marker vertex groups",
        subtype="FILE_PATH",
    )
    auto_markers: BoolProperty(
        name="Find Markers Automatically",
        description="Find the ten markers with maskle's automatic marker search",
    )
    maskle_path: StringProperty(
        name="Maskle",
        description="The Maskle (.glb) to fit; empty: the default Maskle",
        subtype="FILE_PATH",
    )


class MASKLE_PT_rig_face(bpy.types.Panel):
    """The Maskle tab of the 3D view's sidebar (N)."""

    bl_label = "Maskle Face Rig"
    bl_idname = "MASKLE_PT_rig_face"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Maskle"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.maskle
        obj = context.active_object
        layout.prop(settings, "auto_markers")
        row = layout.row()
        row.enabled = not settings.auto_markers
        row.prop(settings, "markers_path")
        layout.prop(settings, "maskle_path")
        if obj is None or obj.type != "MESH":
            layout.label(text="Select the face mesh", icon="INFO")
        elif not settings.auto_markers and not settings.markers_path:
            missing = [n for n in MARKER_NAMES if n not in obj.vertex_groups]
            if missing:
                layout.label(text=f"Marker groups missing: {len(missing)} of 10", icon="ERROR")
                col = layout.column(align=True)
                for n in missing:
                    col.label(text=n)
            else:
                layout.label(text="Markers from the ten vertex groups", icon="CHECKMARK")
        op = layout.operator(MASKLE_OT_rig_face.bl_idname, icon="ARMATURE_DATA")
        op.markers_path = "" if settings.auto_markers else settings.markers_path
        op.auto_markers = settings.auto_markers
        op.maskle_path = settings.maskle_path


classes = (MaskleSettings, MASKLE_OT_rig_face, MASKLE_PT_rig_face)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.maskle = PointerProperty(type=MaskleSettings)


def unregister():
    del bpy.types.Scene.maskle
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
