cmake_minimum_required(VERSION 3.18)
project(maskle VERSION 0.1.0 LANGUAGES CXX)

set(MASKLE_TOP_LEVEL OFF)
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(MASKLE_TOP_LEVEL ON)
endif()
option(MASKLE_BUILD_TESTS "Build the tests" ${MASKLE_TOP_LEVEL})
option(MASKLE_BUILD_BENCH "Build the Google Benchmark stage benchmarks" ${MASKLE_TOP_LEVEL})
option(MASKLE_BUILD_FUZZ "Build the libFuzzer targets (clang only; tests/fuzz)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(TinyGLTF REQUIRED)
find_package(glm REQUIRED)
find_package(embree 3 REQUIRED)
find_package(CGAL 5.5 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(Threads REQUIRED)
# Debian libdraco-dev 1.5.5: compressed input (src/gltf/draco_decode.cpp). Its libdraco.so also exports
# the symbols of an older tinygltf it embeds, with another Model layout; the dynamic linker binds
# every tinygltf call of the process to the library that comes first, so TinyGLTF::TinyGLTF must
# precede draco::draco in every link line (maskle_core below, tests/CMakeLists.txt); otherwise
# loading any glTF crashes.
find_package(draco CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)  # Debian libmeshoptimizer-dev 0.18 (src/gltf/meshopt_decode.cpp)

# ---- the core library -------------------------------------------------------------------------
add_library(maskle_core STATIC
  src/error.cpp
  src/file_util.cpp
  src/mesh.cpp
  src/rig.cpp
  src/markers.cpp
  src/maskle_asset.cpp
  src/gltf/parse.cpp
  src/gltf/decompress.cpp
  src/gltf/draco_decode.cpp
  src/gltf/meshopt_decode.cpp
  src/gltf/node.cpp
  src/gltf/accessor.cpp
  src/gltf/geometry.cpp
  src/gltf/skin.cpp
  src/gltf/read_face.cpp
  src/gltf/existing_joints.cpp
  src/gltf/write.cpp
  src/gltf/rig_merge.cpp
  src/gltf/maskle_format.cpp
  src/raycast.cpp
  src/spatial.cpp
  src/placement.cpp
  src/shrink.cpp
  src/register.cpp
  src/bones.cpp
  src/transfer.cpp
  src/smooth.cpp
  src/envelope.cpp
  src/skin_weights.cpp
  src/fit.cpp
  src/find_markers.cpp
  src/poses.cpp
  src/compare.cpp
  src/bake.cpp
)
add_library(maskle::core ALIAS maskle_core)
target_compile_features(maskle_core PUBLIC cxx_std_17)
target_include_directories(maskle_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(maskle_core
  PUBLIC glm::glm
  PRIVATE TinyGLTF::TinyGLTF embree CGAL::CGAL nlohmann_json::nlohmann_json Eigen3::Eigen TBB::tbb Threads::Threads
          draco::draco meshoptimizer::meshoptimizer)  # draco after TinyGLTF (see find_package(draco) above)
target_compile_definitions(maskle_core PUBLIC GLM_FORCE_XYZW_ONLY PRIVATE MASKLE_VERSION="${PROJECT_VERSION}")
set_target_properties(maskle_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(maskle_core PRIVATE -Wall -Wextra -Wno-deprecated-copy -Wno-unused-parameter)
endif()

# ---- the tools' libraries ---------------------------------------------------------------------
# Batch mode and the preview renderer are tools over the pipeline, not stages of it: each is its own
# static library beside the CLI (as draco keeps tools/*_lib), so maskle_core holds only the pipeline
# and its adapters. Two libraries rather than one maskle_tools: they share no code and need different
# dependencies (batch: nlohmann-json; preview: TBB and stb, Embree through the core's RayCaster), so
# a test or tool links only the one it uses. Public headers: include/maskle/batch.h, preview.h.
add_library(maskle_batch STATIC
  src/batch/manifest.cpp
  src/batch/run.cpp
  src/batch/summary.cpp
)
add_library(maskle::batch ALIAS maskle_batch)
target_link_libraries(maskle_batch PUBLIC maskle::core PRIVATE maskle_report nlohmann_json::nlohmann_json)
target_compile_definitions(maskle_batch PRIVATE MASKLE_VERSION="${PROJECT_VERSION}")

add_library(maskle_preview STATIC
  src/preview/raster.cpp
  src/preview/render.cpp
  src/preview/pose.cpp
  src/preview/sheet.cpp
  src/preview/markers.cpp
)
add_library(maskle::preview ALIAS maskle_preview)
target_link_libraries(maskle_preview PUBLIC maskle::core PRIVATE TBB::tbb)

# The JSON documents of the fit report, the marker search and compare (src/cli/report.h): shared by
# the CLI and the Python module, so that both write the same keys in the same order.
add_library(maskle_report STATIC src/cli/report.cpp)
target_link_libraries(maskle_report PUBLIC maskle::core nlohmann_json::nlohmann_json)
target_compile_definitions(maskle_report PRIVATE MASKLE_VERSION="${PROJECT_VERSION}")

foreach(tool_lib maskle_batch maskle_preview maskle_report)
  set_target_properties(${tool_lib} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${tool_lib} PRIVATE -Wall -Wextra -Wno-deprecated-copy -Wno-unused-parameter)
  endif()
endforeach()

# ---- the command-line tool --------------------------------------------------------------------
add_executable(maskle
  src/cli/main.cpp
  src/cli/cmd_fit.cpp
  src/cli/cmd_compare.cpp
  src/cli/cmd_bake.cpp
  src/cli/cmd_batch.cpp
  src/cli/cmd_preview.cpp
  src/cli/cmd_markers.cpp
  src/cli/huge_pages.cpp
)
target_link_libraries(maskle PRIVATE maskle::batch maskle::preview maskle_report maskle::core CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_compile_definitions(maskle PRIVATE MASKLE_VERSION="${PROJECT_VERSION}"
  MASKLE_SOURCE_MASKLES="${CMAKE_CURRENT_SOURCE_DIR}/maskles")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(maskle PRIVATE -Wall -Wextra)
endif()
# The default Maskle is found next to the binary: copy the bundled assets there.
add_custom_command(TARGET maskle POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/maskles $<TARGET_FILE_DIR:maskle>/maskles)

# The generator of the paper-style 90-vertex Maskle (maskles/paper.glb).
add_executable(maskle-make-paper maskles/generator/make_paper_maskle.cpp)
target_link_libraries(maskle-make-paper PRIVATE maskle::core)
# Re-parents a joint of a Maskle (the bundled Maskles hang lower_lip under jaw).
add_executable(maskle-reparent maskles/generator/reparent_maskle.cpp)
target_link_libraries(maskle-reparent PRIVATE maskle::core)

include(GNUInstallDirs)
install(TARGETS maskle RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY maskles/ DESTINATION ${CMAKE_INSTALL_DATADIR}/maskle/maskles FILES_MATCHING PATTERN "*.glb" PATTERN "*.md")

# ---- the Python module ------------------------------------------------------------------------
# `import maskle` (src/python/module.cpp, docs/python.md): built when Python 3's headers and pybind11
# are present (Debian python3-dev, pybind11-dev). Debian's /usr/bin/python3 is preferred over another
# python3 first on PATH: the module is built for that interpreter and imports only in it.
option(MASKLE_BUILD_PYTHON "Build the Python module when Python 3 headers and pybind11 are found" ON)
if(MASKLE_BUILD_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python 3 the module is built for")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    pybind11_add_module(maskle_python MODULE NO_EXTRAS src/python/module.cpp)
    set_target_properties(maskle_python PROPERTIES OUTPUT_NAME maskle
                          LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/python)
    target_link_libraries(maskle_python PRIVATE maskle_report maskle::core nlohmann_json::nlohmann_json)
    target_compile_definitions(maskle_python PRIVATE MASKLE_VERSION="${PROJECT_VERSION}"
      MASKLE_SOURCE_MASKLES="${CMAKE_CURRENT_SOURCE_DIR}/maskles"
      MASKLE_INSTALLED_MASKLES="${CMAKE_INSTALL_FULL_DATADIR}/maskle/maskles")
    if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
      target_compile_options(maskle_python PRIVATE -Wall -Wextra -Wno-unused-parameter)
    endif()
    # The stubs beside the module, so that editors see them from the build tree too.
    add_custom_command(TARGET maskle_python POST_BUILD
      COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/src/python/maskle.pyi
              $<TARGET_FILE_DIR:maskle_python>/maskle.pyi)
    # Python3_SITEARCH is where that python3 looks for packages (Debian: /usr/local/lib/python3.X/dist-packages).
    set(MASKLE_PYTHON_INSTALL_DIR "${Python3_SITEARCH}" CACHE PATH "Where cmake --install puts the Python module")
    install(TARGETS maskle_python LIBRARY DESTINATION ${MASKLE_PYTHON_INSTALL_DIR})
    install(FILES src/python/maskle.pyi DESTINATION ${MASKLE_PYTHON_INSTALL_DIR})
    set(MASKLE_PYTHON_MODULE_DIR ${CMAKE_CURRENT_BINARY_DIR}/python)
    message(STATUS "maskle: Python module for ${Python3_EXECUTABLE} in ${MASKLE_PYTHON_MODULE_DIR}")
  else()
    message(STATUS "maskle: Python module not built (needs Python 3 headers and pybind11: python3-dev pybind11-dev)")
  endif()
endif()

# ---- the Blender add-on ------------------------------------------------------------------------
# src/blender/maskle_blender (docs/blender.md), zipped for Blender's "Install..." into
# build/blender/maskle_blender.zip. It imports the Python module above.
file(GLOB MASKLE_BLENDER_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/blender/maskle_blender/*.py)
set(MASKLE_BLENDER_ZIP ${CMAKE_CURRENT_BINARY_DIR}/blender/maskle_blender.zip)
set(MASKLE_BLENDER_ZIP_FILES)
foreach(f ${MASKLE_BLENDER_FILES})
  get_filename_component(n ${f} NAME)
  list(APPEND MASKLE_BLENDER_ZIP_FILES maskle_blender/${n})
endforeach()
add_custom_command(OUTPUT ${MASKLE_BLENDER_ZIP}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/blender
  COMMAND ${CMAKE_COMMAND} -E tar cf ${MASKLE_BLENDER_ZIP} --format=zip ${MASKLE_BLENDER_ZIP_FILES}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/src/blender
  DEPENDS ${MASKLE_BLENDER_FILES}
  COMMENT "Zipping the Blender add-on into ${MASKLE_BLENDER_ZIP}")
add_custom_target(maskle_blender_zip ALL DEPENDS ${MASKLE_BLENDER_ZIP})

if(MASKLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  # The Python module's tests (tests/python), with the build's maskle binary to compare against.
  if(MASKLE_PYTHON_MODULE_DIR)
    add_test(NAME python_module
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests/python)
    set_tests_properties(python_module PROPERTIES
      ENVIRONMENT "PYTHONPATH=${MASKLE_PYTHON_MODULE_DIR};MASKLE_BIN=$<TARGET_FILE:maskle>;MASKLE_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR};MASKLE_BENCH_DIR=${MASKLE_BENCH_DIR}")
  else()
    add_test(NAME python_module COMMAND sh -c
             "echo 'python_module skipped: the Python module was not built (install python3-dev pybind11-dev)'; exit 77")
    set_tests_properties(python_module PROPERTIES SKIP_RETURN_CODE 77)
  endif()
  # The Blender add-on in Debian's Blender (tests/e2e/blender_addon_e2e.sh): needs the module; a
  # missing Blender fails.
  if(MASKLE_PYTHON_MODULE_DIR)
    add_test(NAME e2e_blender_addon
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/e2e/blender_addon_e2e.sh $<TARGET_FILE:maskle>
                     ${CMAKE_CURRENT_SOURCE_DIR} $<TARGET_FILE_DIR:maskle_python> ${MASKLE_BLENDER_ZIP})
    set_tests_properties(e2e_blender_addon PROPERTIES TIMEOUT 600)
  else()
    add_test(NAME e2e_blender_addon COMMAND sh -c
             "echo 'e2e_blender_addon skipped: the Python module was not built (install python3-dev pybind11-dev)'; exit 77")
    set_tests_properties(e2e_blender_addon PROPERTIES SKIP_RETURN_CODE 77)
  endif()
endif()
if(MASKLE_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
if(MASKLE_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
