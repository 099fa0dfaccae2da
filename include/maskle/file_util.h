// Whole-file reads and atomic writes (temporary file in the same directory, then rename).
#pragma once
#include <functional>
#include <iosfwd>
#include <string>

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

// True when both paths name the same existing file (or the same path).
bool same_file(const std::string& a, const std::string& b);

}  // namespace maskle
