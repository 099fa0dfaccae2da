// Re-parents one joint of a Maskle: reads IN.glb, makes CHILD a child of PARENT in the joint tree
// and writes OUT.glb. Only the joint hierarchy changes (node children, translations relative to
// the new parent, inverse bind matrices); the mask, its weights, landmarks, tongue, faces and
// anchors stay as they are, so fits with it give the same weights and joint positions.
//
//   build/maskle-reparent maskles/default.glb maskles/default.glb lower_lip jaw
//
// The bundled Maskles hang the lower lip under the jaw as the MakeHuman and Second Life rigs do:
// rotating the jaw then carries the lower lip with it (docs/maskle-format.md, maskles/README.md).
#include <cstdio>
#include <exception>
#include <string>

#include "maskle/error.h"
#include "maskle/gltf_io.h"
#include "maskle/maskle_asset.h"

namespace {

int joint_index(const maskle::Maskle& m, const std::string& name, const std::string& file) {
  for (size_t j = 0; j < m.joint_names.size(); ++j)
    if (m.joint_names[j] == name) return int(j);
  throw maskle::Error(maskle::ExitCode::usage, file, "joint_names", "has no joint named '" + name + "'");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s IN.glb OUT.glb CHILD PARENT\n  makes joint CHILD a child of joint PARENT\n",
                 argv[0]);
    return 1;
  }
  try {
    const std::string in = argv[1], out = argv[2];
    maskle::Maskle m = maskle::load_maskle(in);
    const int child = joint_index(m, argv[3], in), parent = joint_index(m, argv[4], in);
    m.joint_parents[size_t(child)] = parent;
    maskle::validate_maskle(m, in);  // rejects the root as CHILD and a cycle
    maskle::write_maskle(m, out);
    std::printf("%s: joint '%s' under '%s'\n", out.c_str(), argv[3], argv[4]);
  } catch (const maskle::Error& e) {
    std::fprintf(stderr, "maskle-reparent: %s\n", e.message().c_str());
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maskle-reparent: %s\n", e.what());
    return 1;
  }
  return 0;
}
