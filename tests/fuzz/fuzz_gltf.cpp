// libFuzzer target: the glTF loader path. The input is taken as a .glb or .gltf file held in
// memory and goes through everything `maskle fit` does with a face before fitting (parse,
// structure checks, accessors, node transforms, skinned rest pose), then through the writer with
// a one-joint rig (baked transforms, mirrored winding, merged buffers), and through the Maskle
// loader (skins, JOINTS/WEIGHTS sets, extras). The contract under test: any input either loads
// or throws maskle::Error; nothing else escapes, nothing crashes, ASan/UBSan stay silent.
#include <cstdint>
#include <cstdlib>
#include <string>

#include <unistd.h>

#include "maskle/error.h"
#include "maskle/gltf_io.h"

namespace {

// A private directory for the written files (tmpfs when available).
const std::string& out_dir() {
  static const std::string dir = [] {
    const char* base = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    std::string tmpl = std::string(base) + "/maskle-fuzz-XXXXXX";
    if (!mkdtemp(tmpl.data())) std::abort();
    return tmpl;
  }();
  return dir;
}

void write_with_one_joint(const maskle::FaceScene& face) {
  maskle::FaceRig rig;
  rig.joint_names = {"fuzz_root"};
  rig.joint_parents = {-1};
  rig.joint_positions = {face.mesh.positions.empty() ? glm::vec3(0.0f) : face.mesh.positions[0]};
  rig.joints.assign(face.mesh.positions.size(), glm::u16vec4(0));
  rig.weights.assign(face.mesh.positions.size(), glm::vec4(1, 0, 0, 0));
  maskle::write_rigged_face(face, rig, out_dir() + "/out.glb");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const maskle::FaceScene face = maskle::load_face_from_memory(bytes, "fuzz.glb");
    if (face.mesh.positions.size() < 200000) write_with_one_joint(face);
  } catch (const maskle::Error&) {
  }
  try {
    (void)maskle::load_maskle_from_memory(bytes, "fuzz.glb");
  } catch (const maskle::Error&) {
  }
  return 0;
}
