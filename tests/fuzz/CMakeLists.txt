# libFuzzer targets (tests/fuzz): configure a separate build directory with clang,
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DMASKLE_BUILD_FUZZ=ON
# and see tests/sanitize.sh and docs/robustness.md. In such a build the core library itself is
# instrumented (coverage for the fuzzer, ASan/UBSan), so every target linking maskle::core there
# links the sanitizer runtimes.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MASKLE_BUILD_FUZZ needs clang with libFuzzer (Debian: clang, libclang-rt-14-dev); "
                      "configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(MASKLE_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_compile_options(maskle_core PRIVATE ${MASKLE_SANITIZE} -fsanitize=fuzzer-no-link)
target_link_options(maskle_core INTERFACE -fsanitize=address,undefined)

foreach(name fuzz_gltf fuzz_markers)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE maskle::core)
  target_compile_options(${name} PRIVATE ${MASKLE_SANITIZE} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()

# tinygltf instrumented too (see tinygltf_impl.cpp); Debian's header needs nlohmann/json.hpp.
target_sources(fuzz_gltf PRIVATE tinygltf_impl.cpp)
target_link_libraries(fuzz_gltf PRIVATE nlohmann_json::nlohmann_json)
