// Whole-file reads and atomic writes (temporary file in the same directory, then rename).
#pragma once
#include <string>

namespace maskle {

// Reads a whole file. Throws Error(input, path, "") when it is missing or unreadable.
std::string read_file(const std::string& path);

// Writes `data` to `path` atomically: a temporary file beside it, flushed, then renamed over the
// target. On failure the temporary is removed, any previous file stays intact, and
// Error(output, path, ...) is thrown (unwritable directory, disk full, ...).
void write_file_atomic(const std::string& path, const std::string& data);

// True when both paths name the same existing file (or the same path).
bool same_file(const std::string& a, const std::string& b);

}  // namespace maskle
