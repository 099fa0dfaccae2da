#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz targets (tests/fuzz/corpus/{gltf,markers}/): small glTF
files covering the loader's branches (GLB, data URIs, every index type, strips, sparse and
bufferView-less accessors, quantized attributes, nested TRS/matrix transforms with a mirror,
a skinned face with inverse bind matrices, morph targets) and a few markers files. The paper
Maskle (maskles/paper.glb, 12 KB) is copied in as the Maskle seed. The compressed-input seeds
draco_grid.glb and meshopt_grid.glb are not written here (no encoder in Python): they are the inputs
of GltfIo.DracoMeshIsDecoded / MeshoptIsDecoded, copied from build/tests/tmp/. Run from anywhere:
python3 tests/fuzz/make_corpus.py"""
import base64, json, os, shutil, struct

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))
out = os.path.join(here, "corpus")
FLOAT, UBYTE, USHORT, UINT, SHORT, BYTE = 5126, 5121, 5123, 5125, 5122, 5120


class Gltf:
    def __init__(self):
        self.doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": []}],
                    "nodes": [], "meshes": [], "accessors": [], "bufferViews": []}
        self.bin = b""

    def view(self, data, stride=None):
        self.bin += b"\0" * (-len(self.bin) % 4)
        v = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if stride:
            v["byteStride"] = stride
        self.bin += data
        self.doc["bufferViews"].append(v)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, fmt, values, ctype, atype, count, **extra):
        a = {"bufferView": self.view(struct.pack("<" + fmt * len(values), *values)),
             "componentType": ctype, "type": atype, "count": count}
        a.update(extra)
        self.doc["accessors"].append(a)
        return len(self.doc["accessors"]) - 1

    def node(self, mesh_prims, name="face", **node):
        self.doc["meshes"].append({"name": name, "primitives": mesh_prims})
        node.update({"mesh": len(self.doc["meshes"]) - 1, "name": name})
        self.doc["nodes"].append(node)
        self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)
        return len(self.doc["nodes"]) - 1

    def glb(self):
        d = dict(self.doc, buffers=[{"byteLength": len(self.bin)}])
        j = json.dumps(d, separators=(",", ":")).encode()
        j += b" " * (-len(j) % 4)
        b = self.bin + b"\0" * (-len(self.bin) % 4)
        return (b"glTF" + struct.pack("<II", 2, 28 + len(j) + len(b)) + struct.pack("<I", len(j)) + b"JSON" + j +
                struct.pack("<I", len(b)) + b"BIN\0" + b)

    def gltf(self):
        uri = "data:application/octet-stream;base64," + base64.b64encode(self.bin).decode()
        return json.dumps(dict(self.doc, buffers=[{"byteLength": len(self.bin), "uri": uri}]), indent=1).encode()


QUAD = [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0]


def quad(g, index_type=USHORT, normals=True):
    p = {"attributes": {"POSITION": g.accessor("f", QUAD, FLOAT, "VEC3", 4, min=[0, 0, 0], max=[1, 1, 0])},
         "indices": g.accessor({UBYTE: "B", USHORT: "H", UINT: "I"}[index_type], [0, 1, 2, 0, 2, 3], index_type, "SCALAR", 6)}
    if normals:
        p["attributes"]["NORMAL"] = g.accessor("f", [0, 0, 1] * 4, FLOAT, "VEC3", 4)
    return p


def write(name, data):
    with open(os.path.join(out, name), "wb") as f:
        f.write(data)


os.makedirs(os.path.join(out, "gltf"), exist_ok=True)
os.makedirs(os.path.join(out, "markers"), exist_ok=True)

g = Gltf(); g.node([quad(g)]); write("gltf/quad.glb", g.glb())
g = Gltf(); g.node([quad(g, UBYTE, False), quad(g, UINT)]); write("gltf/two_prims_datauri.gltf", g.gltf())

# Strip + fan, non-indexed, sparse POSITION over an accessor without a bufferView.
g = Gltf()
strip = {"attributes": {"POSITION": g.accessor("f", QUAD, FLOAT, "VEC3", 4)}, "mode": 5}
fan = {"attributes": {"POSITION": g.accessor("f", QUAD, FLOAT, "VEC3", 4)}, "mode": 6,
       "indices": g.accessor("B", [0, 1, 2, 3], UBYTE, "SCALAR", 4)}
sp = {"count": 2, "indices": {"bufferView": g.view(struct.pack("<HH", 1, 2)), "componentType": USHORT},
      "values": {"bufferView": g.view(struct.pack("<6f", 1, 0, 0, 1, 1, 0))}}
g.doc["accessors"].append({"componentType": FLOAT, "type": "VEC3", "count": 3, "sparse": sp})
sparse = {"attributes": {"POSITION": len(g.doc["accessors"]) - 1}}
g.node([strip, fan, sparse]); write("gltf/strip_fan_sparse.gltf", g.gltf())

# KHR_mesh_quantization: normalized SHORT positions, BYTE normals, interleaved with a stride.
g = Gltf()
g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["KHR_mesh_quantization"]
pos = g.accessor("h", [0, 0, 0, 32767, 0, 0, 32767, 32767, 0, 0, 32767, 0], SHORT, "VEC3", 4, normalized=True)
nor = g.accessor("b", [0, 0, 127, 0] * 4, BYTE, "VEC3", 4, normalized=True)
g.doc["bufferViews"][g.doc["accessors"][nor]["bufferView"]]["byteStride"] = 4
g.node([{"attributes": {"POSITION": pos, "NORMAL": nor}}], scale=[0.01, 0.01, 0.01]); write("gltf/quantized.glb", g.glb())

# Nested transforms: a parent with TRS, a mirrored child with a matrix, morph targets.
g = Gltf()
prim = quad(g)
prim["targets"] = [{"POSITION": g.accessor("f", [0, 0, 0.1] * 4, FLOAT, "VEC3", 4)}]
child = g.node([prim], matrix=[-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.5, 0, 0, 1])
g.doc["scenes"][0]["nodes"].remove(child)
g.doc["nodes"].append({"name": "parent", "children": [child], "translation": [0, 1.6, 0],
                       "rotation": [0, 0.7071068, 0, 0.7071068], "scale": [100, 100, 100]})
g.doc["scenes"][0]["nodes"].append(len(g.doc["nodes"]) - 1)
g.doc["meshes"][0]["weights"] = [0.0]
write("gltf/nested_mirrored_morph.glb", g.glb())

# A skinned face (two joints, inverse bind matrices) and a second mesh (an eye).
g = Gltf()
prim = quad(g)
prim["attributes"]["JOINTS_0"] = g.accessor("B", [0, 1, 0, 0] * 4, UBYTE, "VEC4", 4)
prim["attributes"]["WEIGHTS_0"] = g.accessor("f", [0.5, 0.5, 0, 0] * 4, FLOAT, "VEC4", 4)
face = g.node([prim], skin=0)
eye = g.node([quad(g)], name="eye", translation=[0.3, 0.6, 0.05], scale=[0.1, 0.1, 0.1])
g.doc["nodes"].append({"name": "spine", "children": [len(g.doc["nodes"]) + 1]})
g.doc["nodes"].append({"name": "head", "translation": [0, 0.5, 0]})
ibm = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -0.5, 0, 1]
g.doc["skins"] = [{"joints": [len(g.doc["nodes"]) - 2, len(g.doc["nodes"]) - 1],
                   "inverseBindMatrices": g.accessor("f", ibm, FLOAT, "MAT4", 2)}]
g.doc["scenes"][0]["nodes"].append(len(g.doc["nodes"]) - 2)
write("gltf/skinned_with_eye.glb", g.glb())

shutil.copy(os.path.join(root, "maskles", "paper.glb"), os.path.join(out, "gltf", "paper_maskle.glb"))

names = ["mouth_corner_left", "mouth_corner_right", "upper_lip_top", "upper_lip_bottom", "lower_lip_top",
         "lower_lip_bottom", "eye_left_inner", "eye_left_outer", "eye_right_inner", "eye_right_outer"]
write("markers/good.json", json.dumps({"markers": {n: i + 1 for i, n in enumerate(names)}}).encode())
write("markers/example.json", open(os.path.join(root, "examples", "mh_neutral", "markers.json"), "rb").read())
write("markers/duplicate_key.json", b'{"markers": {"mouth_corner_left": 1, "mouth_corner_left": 2}}')
# 33 floats: ten plausible marker positions and a forward direction, then JSON.
pts = [0.02, 0, 0, -0.02, 0, 0, 0, 0.01, 0, 0, 0.002, 0, 0, -0.002, 0, 0, -0.01, 0,
       0.015, 0.07, 0, 0.045, 0.07, 0, -0.015, 0.07, 0, -0.045, 0.07, 0, 0, 0, 1]
write("markers/points.bin", struct.pack("<33f", *pts) + b'{"markers": {}}')

# Regression seeds (docs/robustness.md, fuzzing record): an empty skin on the face, an accessor
# without a bufferView of 2e9 elements, a count of 2^62 over a bufferView.
base = json.loads(open(os.path.join(out, "gltf", "two_prims_datauri.gltf")).read())
d = json.loads(json.dumps(base)); d["skins"] = [{"joints": []}]; d["nodes"][0]["skin"] = 0
write("gltf/regress_empty_skin.gltf", json.dumps(d).encode())
d = json.loads(json.dumps(base)); d["accessors"].append({"componentType": FLOAT, "type": "VEC3", "count": 2000000000})
d["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = len(d["accessors"]) - 1
write("gltf/regress_huge_zeros.gltf", json.dumps(d).encode())
d = json.loads(json.dumps(base)); d["accessors"][0]["count"] = 2 ** 62
write("gltf/regress_count_overflow.gltf", json.dumps(d).encode())
write("markers/regress_number_overflow.json", b'{"markers": {"mouth_corner_left": 45e531}}')
