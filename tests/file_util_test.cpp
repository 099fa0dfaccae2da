// Whole-file reads and atomic writes (include/maskle/file_util.h).
#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "maskle/error.h"
#include "maskle/file_util.h"

namespace {

std::string fresh_dir(const std::string& name) {
  const std::filesystem::path d = std::filesystem::path(MASKLE_TEST_TMP) / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

size_t entries(const std::string& dir) {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++n;
  return n;
}

}  // namespace

TEST(FileUtil, StreamedWriteEqualsTheBytesWritten) {
  const std::string dir = fresh_dir("file_util_stream");
  // Larger than the stream's buffer, written as single characters, small pieces and one block.
  std::string expect;
  for (int i = 0; i < 3'000'000; ++i) expect.push_back(char('a' + i % 23));
  maskle::write_file_atomic(dir + "/out.bin", [&](std::ostream& out) {
    for (size_t i = 0; i < 1000; ++i) out.put(expect[i]);
    out.write(expect.data() + 1000, 99'000);
    out.write(expect.data() + 100'000, std::streamsize(expect.size() - 100'000));
  });
  EXPECT_EQ(maskle::read_file(dir + "/out.bin"), expect) << "the streamed file holds every byte, in order";
  EXPECT_EQ(entries(dir), 1u) << "no temporary file is left beside the output";
}

TEST(FileUtil, FailedStreamLeavesThePreviousFile) {
  const std::string dir = fresh_dir("file_util_fail");
  maskle::write_file_atomic(dir + "/out.bin", std::string("previous"));
  EXPECT_THROW(maskle::write_file_atomic(
                   dir + "/out.bin",
                   [](std::ostream& out) {
    out << std::string(2'000'000, 'x');
    throw std::runtime_error("serialiser failed");
                   }),
               std::runtime_error);
  EXPECT_EQ(maskle::read_file(dir + "/out.bin"), "previous") << "a failed write leaves the old file intact";
  EXPECT_EQ(entries(dir), 1u) << "the temporary of the failed write is removed";
}

// A .gltf and its .bin: a failure in the second file leaves both previous files, and no
// temporary; a target that is a directory is refused before anything is written.
TEST(FileUtil, FilesWrittenAsOneStep) {
  const std::string dir = fresh_dir("file_util_pair");
  auto text = [](const std::string& s) { return [s](std::ostream& out) { out << s; }; };
  maskle::write_files_atomic({{dir + "/a.bin", text("old bin")}, {dir + "/a.gltf", text("old gltf")}});
  EXPECT_EQ(maskle::read_file(dir + "/a.bin"), "old bin");
  EXPECT_THROW(maskle::write_files_atomic({{dir + "/a.bin", text("new bin")},
                                           {dir + "/a.gltf",
                                            [](std::ostream& out) {
                                              out << "half";
                                              throw std::runtime_error("serialiser failed");
                                            }}}),
               std::runtime_error);
  EXPECT_EQ(maskle::read_file(dir + "/a.bin"), "old bin") << "the first file is not replaced when the second fails";
  EXPECT_EQ(maskle::read_file(dir + "/a.gltf"), "old gltf");
  EXPECT_EQ(entries(dir), 2u) << "both temporaries are removed";
  std::filesystem::create_directory(dir + "/d.gltf");
  EXPECT_THROW(maskle::write_files_atomic({{dir + "/d.bin", text("bin")}, {dir + "/d.gltf", text("gltf")}}),
               maskle::Error);
  EXPECT_FALSE(std::filesystem::exists(dir + "/d.bin")) << "nothing is written when a target is a directory";
  maskle::write_files_atomic({{dir + "/a.bin", text("new bin")}, {dir + "/a.gltf", text("new gltf")}});
  EXPECT_EQ(maskle::read_file(dir + "/a.bin") + maskle::read_file(dir + "/a.gltf"), "new binnew gltf");
}

// Two outputs that do not exist yet are the same file however spelled; an existing file and one
// that does not exist are not.
TEST(FileUtil, SameFileHoweverSpelled) {
  const std::string dir = fresh_dir("file_util_same");
  EXPECT_TRUE(maskle::same_file(dir + "/x.glb", dir + "/./sub/../x.glb")) << "neither exists";
  EXPECT_FALSE(maskle::same_file(dir + "/x.glb", dir + "/y.glb"));
  maskle::write_file_atomic(dir + "/x.glb", std::string("x"));
  EXPECT_TRUE(maskle::same_file(dir + "/x.glb", dir + "/./x.glb")) << "both spell the existing file";
  EXPECT_FALSE(maskle::same_file(dir + "/x.glb", dir + "/z.glb")) << "one exists, the other does not";
}

TEST(FileUtil, WriteIntoAMissingDirectoryIsAnOutputError) {
  const std::string dir = fresh_dir("file_util_missing");
  try {
    maskle::write_file_atomic(dir + "/no/such/out.bin", std::string("x"));
    FAIL() << "writing into a missing directory must throw";
  } catch (const maskle::Error& e) {
    EXPECT_EQ(e.code(), maskle::ExitCode::output) << "the output error's exit code";
  }
}

TEST(FileUtil, ReadsEmptyAndLargeFiles) {
  const std::string dir = fresh_dir("file_util_read");
  maskle::write_file_atomic(dir + "/empty", std::string());
  EXPECT_EQ(maskle::read_file(dir + "/empty"), "") << "an empty file reads as no bytes";
  const std::string big(5'000'001, 'q');
  maskle::write_file_atomic(dir + "/big", big);
  EXPECT_EQ(maskle::read_file(dir + "/big"), big) << "a large file reads whole";
  EXPECT_THROW(maskle::read_file(dir + "/absent"), maskle::Error) << "a missing file is an input error";
  EXPECT_THROW(maskle::read_file(dir), maskle::Error) << "a directory is not a file";
}
