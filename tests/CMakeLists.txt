find_package(GTest REQUIRED)
include(GoogleTest)

# The benchmark cases (faces + gold rigs; not in this repository), by default beside the checkout.
# Every test target below gets it as the macro MASKLE_BENCH_DIR (tests/helpers.h bench_dir(): the
# environment variable of the same name overrides it), the e2e scripts as the environment variable
# (set on their tests below). Tests and scripts that need the cases skip with a message when absent.
set(MASKLE_BENCH_DIR "${PROJECT_SOURCE_DIR}/../shared/bench" CACHE PATH
    "Benchmark cases (faces + gold rigs); what needs them is skipped when absent")
add_compile_definitions(MASKLE_BENCH_DIR="${MASKLE_BENCH_DIR}")

add_executable(maskle_tests
  mesh_test.cpp
  markers_test.cpp
  maskle_asset_test.cpp
  file_util_test.cpp
  gltf_parse_test.cpp
  gltf_read_face_test.cpp
  gltf_compressed_test.cpp
  gltf_write_test.cpp
  gltf_rig_merge_test.cpp
  gltf_maskle_format_test.cpp
  gltf_bench_test.cpp
  raycast_test.cpp
  spatial_test.cpp
  placement_test.cpp
  shrink_test.cpp
  register_test.cpp
  transfer_test.cpp
  smooth_test.cpp
  skin_weights_test.cpp
  envelope_test.cpp
  bones_test.cpp
  bake_test.cpp
  fit_test.cpp
  compare_test.cpp
  batch_test.cpp
  preview_test.cpp
  find_markers_test.cpp
)
# Draco's and meshoptimizer's encoders make the compressed inputs of gltf_compressed_test.cpp. TinyGLTF
# before draco: Debian's libdraco.so also exports tinygltf symbols (its own, older copy), and the
# library first in the link line provides them to the whole process (see CMakeLists.txt).
target_link_libraries(maskle_tests PRIVATE maskle::batch maskle::preview maskle::core GTest::gtest
                      GTest::gtest_main TinyGLTF::TinyGLTF draco::draco meshoptimizer::meshoptimizer)
target_include_directories(maskle_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(maskle_tests PRIVATE
  MASKLE_TEST_DATA="${PROJECT_SOURCE_DIR}"
  MASKLE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
gtest_discover_tests(maskle_tests DISCOVERY_TIMEOUT 60)

# End-to-end tests: the real CLI on the bundled assets, checked by the Khronos validator.
add_test(NAME e2e_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_cli PROPERTIES TIMEOUT 900)
# Real clients: three.js (GLTFLoader in Node) poses the jaw; Blender imports the output where installed.
add_test(NAME e2e_clients COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/clients_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_clients PROPERTIES TIMEOUT 600)
# Batch mode: a manifest over the bundled examples with a broken entry, gates, shards, -j1 = -j2.
add_test(NAME e2e_batch COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/batch_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_batch PROPERTIES TIMEOUT 600)
# Real-world and bad input through the CLI: variety, bad files, skins, --bind, disk full, inputs kept.
add_test(NAME e2e_robust COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/robust_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_robust PROPERTIES TIMEOUT 600)
# Compressed input: the example face re-encoded by gltf-transform (Draco, meshopt), fitted, validated, compared.
add_test(NAME e2e_codec COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/codec_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_codec PROPERTIES TIMEOUT 600)
add_test(NAME e2e_markers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/markers_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_markers PROPERTIES TIMEOUT 600)
# A real single-node Slurm (munged, slurmctld, slurmd from a temporary folder) runs docs/slurm/*.sbatch:
# a job array and its merge, a cancelled shard resubmitted. Needs root and slurm-wlm, munge.
add_test(NAME e2e_slurm COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/slurm_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_slurm PROPERTIES TIMEOUT 600)
# Inputs from the wild: every glTF/GLB of Debian's assimp-testmodels through fit, fit --force and batch.
add_test(NAME e2e_wild COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/wild_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_wild PROPERTIES TIMEOUT 600)
# maskle bake with several faces: the one-face recipe of default.glb byte for byte, averaging, refusals.
add_test(NAME e2e_bake COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/bake_e2e.sh $<TARGET_FILE:maskle> ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_bake PROPERTIES TIMEOUT 300)
# The scripts find the benchmark cases through the environment (tests/e2e/lib.sh).
set_tests_properties(e2e_cli e2e_clients e2e_batch e2e_robust e2e_codec e2e_markers e2e_slurm e2e_wild e2e_bake
                     PROPERTIES
                     ENVIRONMENT "MASKLE_BENCH_DIR=${MASKLE_BENCH_DIR}")
