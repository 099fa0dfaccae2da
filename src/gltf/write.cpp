// Writing: the model is copied, all buffers are merged into buffer 0 (one BIN chunk for .glb, one
// <stem>.bin for .gltf), images that came from a URI are embedded into bufferViews of that buffer
// (so the output is self-contained wherever it is written, .glb or .gltf), and the bytes are
// produced in memory and written with write_file_atomic. Images are never re-encoded.
#include <algorithm>
#include <cctype>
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

}  // namespace

// Serialises a model (buffers merged, images embedded) to `path`: .glb with one BIN chunk, or
// .gltf with a <stem>.bin beside it. Both written atomically (the .bin first).
void write_model(Model model, const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".glb" && ext != ".gltf")
    throw Error(ExitCode::usage, path, "", "unknown output format '" + ext + "': the output must end in .glb or .gltf");
  merge_buffers(model);
  embed_images(model);
  drop_unwritable_bounds(model);
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(keep_image_uri, nullptr);
  if (ext == ".glb") {  // streamed into the file: no copy of the output in memory
    write_file_atomic(path, [&](std::ostream& out) {
      if (!writer.WriteGltfSceneToStream(&model, out, false, true))
        throw Error(ExitCode::output, path, "", "cannot serialise the glTF model");
    });
    return;
  }
  std::ostringstream out;
  // .gltf: serialise without the buffer bytes, then point buffer 0 at the .bin file.
  std::vector<unsigned char> bin;
  bin.swap(model.buffers[0].data);
  if (!writer.WriteGltfSceneToStream(&model, out, true, false))
    throw Error(ExitCode::output, path, "", "cannot serialise the glTF model");
  json doc = json::parse(out.str());
  const std::string file = path.substr(path.find_last_of('/') + 1);
  const std::string bin_name = file.substr(0, file.size() - ext.size()) + ".bin";
  doc["buffers"][0]["byteLength"] = bin.size();
  doc["buffers"][0]["uri"] = bin_name;
  write_file_atomic(directory_of(path) + bin_name, [&](std::ostream& o) {
    o.write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
  });
  write_file_atomic(path, doc.dump(2) + "\n");
}

}  // namespace gltf

using namespace gltf;

void write_unchanged(const FaceScene& face, const std::string& path) { write_model(face.document->model, path); }

}  // namespace maskle
