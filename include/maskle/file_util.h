// Whole-file reads and atomic writes (temporary file in the same directory, then rename).
#pragma once
#include <functional>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

namespace maskle {

// Reads a whole file. Throws Error(input, path, "") when it is missing or unreadable.
std::string read_file(const std::string& path);

// Writes `data` to `path` atomically: a temporary file beside it, flushed, then renamed over the
// target. On failure the temporary is removed, any previous file stays intact, and
// Error(output, path, ...) is thrown (unwritable directory, disk full, ...).
void write_file_atomic(const std::string& path, const std::string& data);

// The same, with the bytes streamed by `fill` into the temporary file (no copy in memory of a
// large output). An exception from `fill` removes the temporary and propagates.
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& fill);

// Several files written as one step (a .gltf and its .bin): every file goes to a temporary beside
// it first, and only when all are written are they renamed over their targets, in order. A
// failure while writing (disk full, a file size limit) removes every temporary and leaves each
// previous file as it was; a target that is a directory is refused before anything is written.
void write_files_atomic(const std::vector<std::pair<std::string, std::function<void(std::ostream&)>>>& files);

// True when both paths name the same existing file, or neither exists and they name the same path
// however spelled ("./x", "d/../x", absolute).
bool same_file(const std::string& a, const std::string& b);

// The absolute path with "." and ".." resolved and symbolic links of its existing part followed
// (std::filesystem::weakly_canonical); empty when that fails.
std::string normalised_path(const std::string& path);

}  // namespace maskle
