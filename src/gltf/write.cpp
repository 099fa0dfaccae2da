// Writing: the model is copied, all buffers are merged into buffer 0 (one BIN chunk for .glb, one
// <stem>.bin for .gltf), images that came from a URI are embedded into bufferViews of that buffer
// (so the output is self-contained wherever it is written, .glb or .gltf), and the file is
// streamed with write_file_atomic: tinygltf serialises the JSON, buffer 0's bytes go to the file
// from the model itself. Images are never re-encoded.
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <limits>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "maskle/error.h"
#include "maskle/file_util.h"
#include "model.h"

namespace maskle {
namespace gltf {

namespace {

std::string lower_extension(const std::string& path) {
  std::string::size_type slash = path.find_last_of('/');
  std::string::size_type dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return {};
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

// Image writer: never re-encodes; an image still carrying a URI keeps it.
bool keep_image_uri(const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) {
  return false;
}

// All buffers concatenated into buffer 0 (each start 4-byte aligned so accessor alignment is
// kept); the merged buffer has no URI: it becomes the GLB BIN chunk or the <stem>.bin file.
// Names and extras of buffers other than buffer 0 are dropped.
void merge_buffers(Model& m) {
  if (m.buffers.empty()) {
    m.buffers.emplace_back();
    return;
  }
  std::vector<size_t> base(m.buffers.size(), 0);
  std::vector<unsigned char>& out = m.buffers[0].data;
  for (size_t b = 1; b < m.buffers.size(); ++b) {
    out.resize((out.size() + 3) / 4 * 4, 0);
    base[b] = out.size();
    out.insert(out.end(), m.buffers[b].data.begin(), m.buffers[b].data.end());
  }
  for (tinygltf::BufferView& bv : m.bufferViews) {
    bv.byteOffset += base[size_t(bv.buffer)];
    bv.buffer = 0;
  }
  m.buffers.resize(1);
  m.buffers[0].uri.clear();
}

// MIME type from the image's magic bytes (3.8.2 image formats; WebP and KTX2 for their extensions).
std::string sniff_mime_type(const std::vector<unsigned char>& b) {
  auto starts = [&](const char* magic, size_t n, size_t at = 0) {
    return b.size() >= at + n && std::memcmp(b.data() + at, magic, n) == 0;
  };
  if (starts("\x89PNG\r\n\x1a\n", 8)) return "image/png";
  if (starts("\xff\xd8\xff", 3)) return "image/jpeg";
  if (starts("RIFF", 4) && starts("WEBP", 4, 8)) return "image/webp";
  if (starts("\xabKTX 20\xbb", 8)) return "image/ktx2";
  return {};
}

// Images loaded from a URI (external file or data URI) are moved into bufferViews of buffer 0,
// byte-identical, so the output never refers to files beside the input. An external image of an
// unrecognised format, or one that could not be read, keeps its URI.
void embed_images(Model& m) {
  Appender add{m};
  for (tinygltf::Image& img : m.images) {
    if (img.bufferView >= 0 || img.image.empty()) continue;
    std::string mime = img.mimeType.empty() ? sniff_mime_type(img.image) : img.mimeType;
    if (mime.empty()) continue;
    img.bufferView = add.view(img.image.data(), img.image.size(), 0, 0);
    img.mimeType = mime;
    img.uri.clear();
    img.image.clear();
  }
}

// tinygltf writes an integer accessor's min/max as int: a bound outside int's range (UNSIGNED_INT
// data above 2^31 - 1) would be converted with undefined behaviour. Such bounds are dropped (only
// POSITION, a float accessor, must have them).
void drop_unwritable_bounds(Model& m) {
  auto fits = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) {
      return x >= double(std::numeric_limits<int>::min()) && x <= double(std::numeric_limits<int>::max());
    });
  };
  for (tinygltf::Accessor& a : m.accessors)
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && !(fits(a.minValues) && fits(a.maxValues))) {
      a.minValues.clear();
      a.maxValues.clear();
    }
}

// The GLB's JSON chunk content (4.4.3.2) as tinygltf's GLB writer makes it for `model` when
// buffer 0 holds `bin_size` bytes, serialised with buffer 0 empty (its bytes are not copied).
// tinygltf writes buffer 0's byteLength from its data: the JSON is made with 0 and with 1 byte,
// and the one character where they differ is that byteLength.
std::string glb_json(tinygltf::TinyGLTF& writer, Model& model, size_t bin_size, const std::string& path) {
  auto serialised = [&] {
    std::ostringstream glb;
    if (!writer.WriteGltfSceneToStream(&model, glb, false, true))
      throw Error(ExitCode::output, path, "", "cannot serialise the glTF model");
    const std::string s = glb.str();
    uint32_t length = 0;
    if (s.size() >= 20) std::memcpy(&length, s.data() + 12, 4);
    if (s.size() < 20 + size_t(length)) throw Error(ExitCode::output, path, "", "cannot serialise the glTF model");
    std::string json = s.substr(20, length);
    json.erase(json.find_last_not_of(' ') + 1);  // the chunk's padding
    return json;
  };
  std::vector<unsigned char> bytes;
  bytes.swap(model.buffers[0].data);
  std::string empty = serialised();
  model.buffers[0].data.assign(1, 0);
  const std::string one = serialised();
  model.buffers[0].data.swap(bytes);
  size_t at = 0;
  while (at < empty.size() && at < one.size() && empty[at] == one[at]) ++at;
  if (empty.size() != one.size() || at == empty.size() || empty[at] != '0' || one[at] != '1' ||
      empty.compare(at + 1, std::string::npos, one, at + 1, std::string::npos) != 0)
    throw Error(ExitCode::output, path, "", "cannot serialise the glTF model (buffer 0's byteLength not found)");
  return empty.replace(at, 1, std::to_string(bin_size));
}

void put_u32(std::ostream& out, uint64_t v) {
  const unsigned char b[4] = {uint8_t(v), uint8_t(v >> 8), uint8_t(v >> 16), uint8_t(v >> 24)};
  out.write(reinterpret_cast<const char*>(b), 4);
}

// A .glb (4.4) with the JSON chunk and, when buffer 0 has bytes, the BIN chunk: buffer 0's bytes,
// then the tail's pieces where their offsets put them; the layout of tinygltf's GLB writer (JSON
// padded with spaces, BIN with zeros).
void write_glb(tinygltf::TinyGLTF& writer, Model& model, const BufferTail& tail, const std::string& path) {
  const std::vector<unsigned char>& buf = model.buffers[0].data;
  const size_t bin = tail.end(buf.size());
  const std::string json = glb_json(writer, model, bin, path);
  const size_t json_pad = (4 - json.size() % 4) % 4, bin_pad = (4 - bin % 4) % 4;
  const uint64_t length = 12 + 8 + json.size() + json_pad + (bin == 0 ? 0 : 8 + bin + bin_pad);
  if (length > std::numeric_limits<uint32_t>::max())
    throw Error(ExitCode::output, path, "", "the model is too large for a .glb (over 4 GiB); write a .gltf");
  write_file_atomic(path, [&](std::ostream& out) {
    out.write("glTF", 4);
    put_u32(out, 2);
    put_u32(out, length);
    put_u32(out, json.size() + json_pad);
    out.write("JSON", 4);
    out.write(json.data(), std::streamsize(json.size()));
    out.write("    ", std::streamsize(json_pad));
    if (bin == 0) return;
    put_u32(out, bin + bin_pad);
    out.write("BIN\0", 4);
    out.write(reinterpret_cast<const char*>(buf.data()), std::streamsize(buf.size()));
    size_t at = buf.size();
    for (const BufferTail::Piece& p : tail.pieces) {
      out.write("\0\0\0", std::streamsize(p.offset - at));  // alignment: at most 3 bytes
      out.write(reinterpret_cast<const char*>(p.data), std::streamsize(p.size));
      at = p.offset + p.size;
    }
    out.write("\0\0\0", std::streamsize(bin_pad));
  });
}

// The tail's pieces appended to buffer 0 where their offsets put them (what Appender without a
// tail would have made).
void append_tail(Model& model, const BufferTail& tail) {
  std::vector<unsigned char>& buf = model.buffers[0].data;
  buf.reserve(tail.end(buf.size()));
  for (const BufferTail::Piece& p : tail.pieces) {
    buf.resize(p.offset, 0);
    buf.insert(buf.end(), p.data, p.data + p.size);
  }
}

}  // namespace

Model copy_with_room(const Model& m, size_t room) {
  Model c;
  c.accessors = m.accessors;
  c.animations = m.animations;
  c.bufferViews = m.bufferViews;
  c.materials = m.materials;
  c.meshes = m.meshes;
  c.nodes = m.nodes;
  c.textures = m.textures;
  c.images = m.images;
  c.skins = m.skins;
  c.samplers = m.samplers;
  c.cameras = m.cameras;
  c.scenes = m.scenes;
  c.lights = m.lights;
  c.defaultScene = m.defaultScene;
  c.extensionsUsed = m.extensionsUsed;
  c.extensionsRequired = m.extensionsRequired;
  c.asset = m.asset;
  c.extras = m.extras;
  c.extensions = m.extensions;
  c.extras_json_string = m.extras_json_string;
  c.extensions_json_string = m.extensions_json_string;
  c.buffers.resize(m.buffers.size());
  for (size_t b = 0; b < m.buffers.size(); ++b) {
    const tinygltf::Buffer& from = m.buffers[b];
    tinygltf::Buffer& to = c.buffers[b];
    to.name = from.name;
    if (b == 0) to.data.reserve(from.data.size() + room);
    to.data.assign(from.data.begin(), from.data.end());
    to.uri = from.uri;
    to.extras = from.extras;
    to.extensions = from.extensions;
    to.extras_json_string = from.extras_json_string;
    to.extensions_json_string = from.extensions_json_string;
  }
  return c;
}

// Serialises a model (buffers merged, images embedded) to `path`: .glb with one BIN chunk, or
// .gltf with a <stem>.bin beside it. Both written atomically, as one step (write_files_atomic).
void write_model(Model model, const std::string& path, const BufferTail& tail) {
  const std::vector<std::string> files = output_files(path);  // checks the extension
  const std::string ext = lower_extension(path);
  // The tail is streamed into a .glb when nothing goes into buffer 0 after it (other buffers,
  // images to embed); otherwise it is appended first.
  const bool stream_tail = ext == ".glb" && model.buffers.size() == 1 &&
                           std::none_of(model.images.begin(), model.images.end(), [](const tinygltf::Image& img) {
                             return img.bufferView < 0 && !img.image.empty();
                           });
  if (!tail.pieces.empty() && !stream_tail) append_tail(model, tail);
  merge_buffers(model);
  embed_images(model);
  drop_unwritable_bounds(model);
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(keep_image_uri, nullptr);
  if (ext == ".glb") {
    const BufferTail none;
    write_glb(writer, model, stream_tail ? tail : none, path);
    return;
  }
  std::ostringstream out;
  // .gltf: serialise without the buffer bytes, then point buffer 0 at the .bin file.
  std::vector<unsigned char> bin;
  bin.swap(model.buffers[0].data);
  if (!writer.WriteGltfSceneToStream(&model, out, true, false))
    throw Error(ExitCode::output, path, "", "cannot serialise the glTF model");
  json doc = json::parse(out.str());
  doc["buffers"][0]["byteLength"] = bin.size();
  doc["buffers"][0]["uri"] = files[1].substr(files[1].find_last_of('/') + 1);
  const std::string text = doc.dump(2) + "\n";
  write_files_atomic({{files[1],
                       [&](std::ostream& o) {
                         o.write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
                       }},
                      {path, [&](std::ostream& o) { o.write(text.data(), std::streamsize(text.size())); }}});
}

}  // namespace gltf

using namespace gltf;

std::vector<std::string> output_files(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".glb" && ext != ".gltf")
    throw Error(ExitCode::usage, path, "", "unknown output format '" + ext + "': the output must end in .glb or .gltf");
  if (ext == ".glb") return {path};
  const std::string file = path.substr(path.find_last_of('/') + 1);
  return {path, directory_of(path) + file.substr(0, file.size() - ext.size()) + ".bin"};
}

void refuse_output_over_inputs(const std::string& path, bool gltf, const std::vector<std::string>& inputs,
                               const std::string& field) {
  auto refuse = [&](const std::string& file, const std::string& what) {
    for (const std::string& in : inputs)
      if (!in.empty() && same_file(in, file))
        throw Error(ExitCode::usage, path, field, what + " is one of the inputs; choose another file");
  };
  refuse(path, "the output path");  // first: the plainest reason, before the format
  if (!gltf) return;
  const std::vector<std::string> files = output_files(path);
  for (size_t i = 1; i < files.size(); ++i) refuse(files[i], "'" + files[i] + "' (the .gltf's buffer)");
}

void write_unchanged(const FaceScene& face, const std::string& path) { write_model(face.document->model, path); }

}  // namespace maskle
