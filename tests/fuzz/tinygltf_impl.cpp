// The fuzz build compiles tinygltf's implementation from Debian's own header into the fuzz
// targets, so that its parser is instrumented (coverage for libFuzzer, ASan/UBSan checks) instead
// of running uninstrumented inside libtinygltf.so. The definitions here take precedence over the
// shared library's at link time; both come from the same header version (2.7.0). Images are
// never decoded by maskle (src/gltf/ installs its own image loader and writer), so stb is off.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#include <tiny_gltf.h>
