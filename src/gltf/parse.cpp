// Parsing and validation: the bytes of a .glb or .gltf become a tinygltf model whose structure is
// checked. tinygltf parses the JSON/GLB and loads the buffers; images are NOT decoded (a custom
// image loader keeps the encoded bytes). Before tinygltf runs, the GLB container and the nesting
// depth of the JSON are checked (with messages that say what is wrong) and compressed files are
// patched where tinygltf cannot load them; right after it, compressed data is decoded
// (decompress.cpp) and the references tinygltf leaves to the application are checked, so the
// rest of the adapter reads a plain, consistent model.
#include <algorithm>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "maskle/error.h"
#include "maskle/file_util.h"
#include "model.h"

namespace maskle {
namespace gltf {

namespace {

std::string first_line(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  return line.empty() ? "cannot parse" : line;
}

// Image loader: keeps the encoded bytes of URI images (external file or data URI) in image.image
// and leaves bufferView images in their bufferView; nothing is decoded, so images are written back
// byte-identical.
bool keep_encoded_image(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                        const unsigned char* bytes, int size, void*) {
  if (image->bufferView < 0) image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

// Structural checks tinygltf leaves to the application: references in range, buffer views inside
// their buffers (3.6.1), and a node hierarchy that is a forest (3.5.2).
void check_structure(const Model& m, const std::string& file) {
  for (size_t i = 0; i < m.bufferViews.size(); ++i) {
    const tinygltf::BufferView& bv = m.bufferViews[i];
    if (bv.buffer < 0 || size_t(bv.buffer) >= m.buffers.size())
      throw input_error(file, indexed("bufferViews", i), "buffer " + std::to_string(bv.buffer) + " does not exist");
    const size_t buffer_size = m.buffers[size_t(bv.buffer)].data.size();
    if (bv.byteOffset > buffer_size || bv.byteLength > buffer_size - bv.byteOffset)
      throw input_error(file, indexed("bufferViews", i), "extends past the end of buffer " + std::to_string(bv.buffer));
  }
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const tinygltf::Node& n = m.nodes[i];
    if (n.mesh >= int(m.meshes.size()))
      throw input_error(file, indexed("nodes", i) + ".mesh", "mesh " + std::to_string(n.mesh) + " does not exist");
    if (n.skin >= int(m.skins.size()))
      throw input_error(file, indexed("nodes", i) + ".skin", "skin " + std::to_string(n.skin) + " does not exist");
    for (int c : n.children) {
      if (c < 0 || size_t(c) >= m.nodes.size())
        throw input_error(file, indexed("nodes", i) + ".children", "node " + std::to_string(c) + " does not exist");
      if (parent[size_t(c)] != -1 || size_t(c) == i)
        throw input_error(file, indexed("nodes", size_t(c)), "has more than one parent");
      parent[size_t(c)] = int(i);
    }
  }
  // Every node must be reachable from a parentless node, otherwise it sits on a cycle.
  std::vector<bool> reached(m.nodes.size(), false);
  visit_from_roots(m, parent, [&](int n) { reached[size_t(n)] = true; });
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (!reached[i]) throw input_error(file, indexed("nodes", i), "is part of a cycle in the node hierarchy");
  if (m.defaultScene >= int(m.scenes.size()))
    throw input_error(file, "scene", "scene " + std::to_string(m.defaultScene) + " does not exist");
  for (size_t i = 0; i < m.meshes.size(); ++i)
    for (size_t p = 0; p < m.meshes[i].primitives.size(); ++p) {
      const tinygltf::Primitive& prim = m.meshes[i].primitives[p];
      const std::string where = primitive_field(int(i), int(p));
      auto check_accessor = [&](int a, const std::string& field) {
        if (a < 0 || size_t(a) >= m.accessors.size())
          throw input_error(file, where + "." + field, "accessor " + std::to_string(a) + " does not exist");
      };
      for (const auto& [name, a] : prim.attributes) check_accessor(a, "attributes." + name);
      if (prim.indices != -1) check_accessor(prim.indices, "indices");
      for (size_t t = 0; t < prim.targets.size(); ++t)
        for (const auto& [name, a] : prim.targets[t]) check_accessor(a, indexed("targets", t) + "." + name);
    }
  for (size_t s = 0; s < m.scenes.size(); ++s)
    for (int n : m.scenes[s].nodes)
      if (n < 0 || size_t(n) >= m.nodes.size())
        throw input_error(file, indexed("scenes", s) + ".nodes", "node " + std::to_string(n) + " does not exist");
  for (size_t s = 0; s < m.skins.size(); ++s) {
    if (m.skins[s].joints.empty()) throw input_error(file, indexed("skins", s) + ".joints", "is empty");
    for (int j : m.skins[s].joints)
      if (j < 0 || size_t(j) >= m.nodes.size())
        throw input_error(file, indexed("skins", s) + ".joints", "node " + std::to_string(j) + " does not exist");
  }
}

// Deepest nesting of arrays and objects in a JSON text (strings skipped). tinygltf converts
// JSON values recursively, so a deeply nested `extras` would overflow the stack: refused first.
size_t json_depth(const char* p, size_t n) {
  size_t depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < n; ++i) {
    const char c = p[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}
constexpr size_t kMaxJsonDepth = 256;

// glTF 1.0 is a different format (objects keyed by id instead of arrays, shaders and techniques):
// tinygltf reads it as an empty or broken 2.0 file. Its signs: asset.version "1.x" or the number
// 1, or no usable asset but top-level objects where 2.0 has arrays.
const char* const kVersion1 =
    "glTF 1.0 is not supported: convert the file to glTF 2.0 first (e.g. npx gltf-pipeline -i IN -o OUT.gltf)";

bool is_version_1(const std::string& version) { return version == "1" || version.rfind("1.", 0) == 0; }
bool json_version_1(const json& version) {
  if (version.is_number()) return version.get<double>() < 2.0;
  return version.is_string() && is_version_1(version.get<std::string>());
}

bool looks_like_gltf_1(const std::string& text) {
  const json doc = json::parse(text, nullptr, false);
  if (!doc.is_object()) return false;
  const auto asset = doc.find("asset");
  if (asset != doc.end() && asset->is_object() && asset->contains("version"))
    return json_version_1((*asset)["version"]);
  for (const char* key : {"meshes", "nodes", "accessors", "buffers", "bufferViews", "scenes"}) {
    const auto it = doc.find(key);
    if (it != doc.end() && it->is_object()) return true;
  }
  return false;
}

// GLB container checks (chapter 4) with messages that say what is wrong: header, declared length
// against the file size, chunk lengths, the JSON chunk first. Returns the JSON chunk's extent.
std::pair<size_t, size_t> check_glb(const std::string& b, const std::string& file) {
  if (b.size() < 20)
    throw input_error(file, "glb",
                      "truncated: " + std::to_string(b.size()) + " bytes, shorter than a GLB header and one chunk");
  const uint32_t version = read_u32(b, 4), length = read_u32(b, 8);
  if (version == 1) throw input_error(file, "glb.version", std::string("is 1 (binary glTF 1.0); ") + kVersion1);
  if (version != 2) throw input_error(file, "glb.version", "is " + std::to_string(version) + ", expected 2");
  if (length > b.size())
    throw input_error(file, "glb.length",
                      "truncated: the header declares " + std::to_string(length) + " bytes, the file has " +
                          std::to_string(b.size()));
  const uint32_t json_length = read_u32(b, 12);
  if (read_u32(b, 16) != 0x4E4F534Au) throw input_error(file, "glb.chunks[0]", "the first chunk is not JSON");
  if (uint64_t(json_length) + 20 > length)
    throw input_error(file, "glb.chunks[0].chunkLength", "the JSON chunk extends past the end of the file");
  size_t at = 20 + size_t(json_length);
  at = (at + 3) / 4 * 4;
  if (at + 8 <= length) {
    const uint32_t bin_length = read_u32(b, at);
    if (uint64_t(bin_length) + at + 8 > length)
      throw input_error(file, "glb.chunks[1].chunkLength",
                        "the BIN chunk extends past the end of the file (truncated?)");
  }
  return {20, size_t(json_length)};
}

}  // namespace

// Parses a .glb (chapter 4, recognised by its magic) or a .gltf (JSON) text held in `bytes`.
// External buffers and images are resolved relative to `base_dir`; with `allow_files` false
// (loading from memory) a URI that is not a data URI is an error.
// `decoded` (optional) receives the names of the compression extensions decoded.
Model parse_model(const std::string& bytes, const std::string& path, const std::string& base_dir, bool allow_files,
                  std::vector<std::string>* decoded, std::vector<std::string>* files_read) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(keep_encoded_image, nullptr);
  if (allow_files && files_read) {
    // tinygltf's own file system, each external file it reads recorded.
    tinygltf::FsCallbacks fs{&tinygltf::FileExists, &tinygltf::ExpandFilePath, nullptr, &tinygltf::WriteWholeFile,
                             files_read};
    fs.ReadWholeFile = [](std::vector<unsigned char>* out, std::string* err, const std::string& p, void* user) {
      static_cast<std::vector<std::string>*>(user)->push_back(p);
      return tinygltf::ReadWholeFile(out, err, p, nullptr);
    };
    loader.SetFsCallbacks(fs);
  }
  if (!allow_files) {
    tinygltf::FsCallbacks fs{};
    fs.FileExists = [](const std::string&, void*) { return false; };
    fs.ExpandFilePath = [](const std::string& p, void*) { return p; };
    fs.ReadWholeFile = [](std::vector<unsigned char>*, std::string* err, const std::string& p, void*) {
      if (err) *err += "external file '" + p + "' cannot be read when loading from memory\n";
      return false;
    };
    fs.WriteWholeFile = [](std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
      return false;
    };
    loader.SetFsCallbacks(fs);
  }
  Model model;
  std::string err, warn, patched;
  std::vector<size_t> placeholders;
  bool ok = false;
  try {
    if (bytes.size() >= 4 && bytes.compare(0, 4, "glTF") == 0) {
      const std::pair<size_t, size_t> json = check_glb(bytes, path);
      if (json_depth(bytes.data() + json.first, json.second) > kMaxJsonDepth)
        throw input_error(path, "", "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      if (bytes.size() > std::numeric_limits<unsigned>::max()) throw input_error(path, "", "larger than 4 GiB");
      placeholders = patch_for_tinygltf(bytes, true, patched);
      const std::string& in = patched.empty() ? bytes : patched;
      ok = loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(in.data()),
                                       unsigned(in.size()), base_dir);
    } else {
      std::string::size_type first = bytes.find_first_not_of(" \t\r\n");
      if (first == std::string::npos || bytes[first] != '{')
        throw input_error(path, "", "not a glTF file (neither GLB nor glTF JSON)");
      if (json_depth(bytes.data(), bytes.size()) > kMaxJsonDepth)
        throw input_error(path, "", "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      if (bytes.size() > std::numeric_limits<unsigned>::max()) throw input_error(path, "", "larger than 4 GiB");
      placeholders = patch_for_tinygltf(bytes, false, patched);
      const std::string& in = patched.empty() ? bytes : patched;
      ok = loader.LoadASCIIFromString(&model, &err, &warn, in.data(), unsigned(in.size()), base_dir);
    }
  } catch (const nlohmann::json::exception& e) {  // defensive: tinygltf catches its parser's own
    throw input_error(path, "", std::string("invalid glTF JSON: ") + e.what());
  }
  if (!ok) {
    const bool glb = bytes.size() >= 4 && bytes.compare(0, 4, "glTF") == 0;
    if (!glb && looks_like_gltf_1(bytes)) throw input_error(path, "asset.version", kVersion1);
    throw input_error(path, "", "invalid glTF: " + first_line(err));
  }
  if (is_version_1(model.asset.version)) throw input_error(path, "asset.version", kVersion1);
  std::vector<std::string> names = decode_compressed(model, path, placeholders);  // before anything reads an accessor
  if (decoded) *decoded = std::move(names);
  check_structure(model, path);
  return model;
}

Model read_model(const std::string& path, std::vector<std::string>* files_read) {
  return parse_model(read_file(path), path, directory_of(path), true, nullptr, files_read);
}

}  // namespace gltf
}  // namespace maskle
