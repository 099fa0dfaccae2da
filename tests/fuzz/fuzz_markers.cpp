// libFuzzer target: the markers file parser and the marker geometry checks. The whole input is
// parsed as a markers JSON text for a face of 1000 vertices; its first 132 bytes are also read
// as 33 floats (ten marker positions and a forward direction) for check_marker_geometry and
// face_frame. The contract under test: a markers file either parses or throws maskle::Error
// (input); the geometry checks accept or throw maskle::Error; nothing else escapes or crashes.
#include <cstdint>
#include <cstring>
#include <string>

#include "maskle/error.h"
#include "maskle/markers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const maskle::MarkerIndices m = maskle::parse_markers(text, 1000, "fuzz.json");
    if (maskle::parse_markers(maskle::markers_to_json(m), 1000, "round-trip") != m) __builtin_trap();
  } catch (const maskle::Error&) {
  }
  if (size >= 33 * sizeof(float)) {
    float f[33];
    std::memcpy(f, data, sizeof f);
    maskle::MarkerPoints points;
    for (int k = 0; k < maskle::marker_count; ++k) points[size_t(k)] = glm::vec3(f[3 * k], f[3 * k + 1], f[3 * k + 2]);
    try {
      maskle::check_marker_geometry(points, glm::vec3(f[30], f[31], f[32]), "fuzz.json");
      const maskle::FaceFrame frame = maskle::face_frame(points);
      if (!(frame.size > 0.0f)) __builtin_trap();  // accepted markers have a positive face size
    } catch (const maskle::Error&) {
    }
  }
  return 0;
}
