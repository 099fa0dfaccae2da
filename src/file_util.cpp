#include "maskle/file_util.h"

#include <algorithm>
#include <filesystem>
#include <system_error>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ostream>
#include <streambuf>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#include "maskle/error.h"

namespace maskle {

std::string read_file(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) throw input_error(path, "", std::string("cannot open: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw input_error(path, "", "is a directory, not a file");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw input_error(path, "", std::string("cannot open: ") + std::strerror(errno));
  // One buffer of the file's size, grown only if the file is longer than stat said (a pipe, a
  // file being appended to): no second copy of a large face.
  std::string data(S_ISREG(st.st_mode) ? size_t(st.st_size) : size_t(0), '\0');
  size_t have = 0;
  for (;;) {
    if (have == data.size()) {
      // Full: one byte more tells the end of the file from a file longer than stat said, without
      // growing (and zero-filling) the buffer to twice the file for nothing.
      char probe;
      if (std::fread(&probe, 1, 1, f) != 1) break;
      data.resize(std::max<size_t>(data.size() * 2, 1 << 16));
      data[have++] = probe;
    }
    const size_t n = std::fread(&data[have], 1, data.size() - have, f);
    have += n;
    if (n == 0) break;
  }
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw input_error(path, "", "read error");
  data.resize(have);
  return data;
}

namespace {

// A stream buffer over a file descriptor: a fixed buffer, written out with ::write as it fills.
// The first write error is kept (errno) and later output is dropped.
class FdBuf : public std::streambuf {
 public:
  explicit FdBuf(int fd) : fd_(fd), buf_(size_t(1) << 20) { setp(buf_.data(), buf_.data() + buf_.size()); }
  int error() const { return error_; }
  bool flush_all() { return drain() && error_ == 0; }

 protected:
  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (n >= std::streamsize(buf_.size())) {  // large blocks (the BIN chunk) go straight out
      if (!drain() || !put(s, size_t(n))) return 0;
      return n;
    }
    return std::streambuf::xsputn(s, n);
  }
  int sync() override { return drain() ? 0 : -1; }

 private:
  bool put(const char* p, size_t left) {
    while (left > 0 && error_ == 0) {
      const ssize_t n = ::write(fd_, p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        error_ = errno;
        break;
      }
      p += n;
      left -= size_t(n);
    }
    return error_ == 0;
  }
  bool drain() {
    const bool ok = put(pbase(), size_t(pptr() - pbase()));
    setp(buf_.data(), buf_.data() + buf_.size());
    return ok;
  }
  int fd_;
  int error_ = 0;
  std::vector<char> buf_;
};

}  // namespace

namespace {

// Writes `fill`'s bytes to a new temporary file beside `path`, flushed to disk; returns its name.
// On failure the temporary is removed and Error(output, path, ...) is thrown.
std::string write_temporary(const std::string& path, const std::function<void(std::ostream&)>& fill) {
  std::string dir = ".";
  std::string::size_type slash = path.find_last_of('/');
  if (slash != std::string::npos) dir = slash == 0 ? "/" : path.substr(0, slash);
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string tmpl = dir + "/." + base + ".tmp-XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  int fd = mkstemp(name.data());
  if (fd < 0)
    throw Error(ExitCode::output, path, "",
                std::string("cannot create a file in ") + dir + ": " + std::strerror(errno));
  auto fail = [&](int e, const char* what) {
    ::close(fd);
    ::unlink(name.data());
    throw Error(ExitCode::output, path, "", std::string(what) + std::strerror(e));
  };
  {
    FdBuf buf(fd);
    std::ostream out(&buf);
    try {
      fill(out);
    } catch (...) {
      if (buf.error() != 0) fail(buf.error(), "write failed: ");  // the cause, not its symptom
      ::close(fd);
      ::unlink(name.data());
      throw;
    }
    if (!buf.flush_all() || !out) fail(buf.error() != 0 ? buf.error() : EIO, "write failed: ");
  }
  if (::fsync(fd) != 0 && errno != EINVAL) fail(errno, "write failed: ");
  ::fchmod(fd, 0644);
  if (::close(fd) != 0) {
    int e = errno;
    ::unlink(name.data());
    throw Error(ExitCode::output, path, "", std::string("write failed: ") + std::strerror(e));
  }
  return std::string(name.data());
}

void rename_temporary(const std::string& temporary, const std::string& path) {
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    int e = errno;
    ::unlink(temporary.c_str());
    throw Error(ExitCode::output, path, "", std::string("cannot rename the temporary file: ") + std::strerror(e));
  }
}

}  // namespace

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& fill) {
  rename_temporary(write_temporary(path, fill), path);
}

void write_files_atomic(const std::vector<std::pair<std::string, std::function<void(std::ostream&)>>>& files) {
  for (const auto& f : files) {
    struct stat st {};
    if (::stat(f.first.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
      throw Error(ExitCode::output, f.first, "", "is a directory");
  }
  std::vector<std::string> written;
  try {
    for (const auto& f : files) written.push_back(write_temporary(f.first, f.second));
  } catch (...) {
    for (const std::string& t : written) ::unlink(t.c_str());
    throw;
  }
  for (size_t i = 0; i < files.size(); ++i) {
    try {
      rename_temporary(written[i], files[i].first);
    } catch (...) {
      for (size_t k = i + 1; k < written.size(); ++k) ::unlink(written[k].c_str());
      throw;
    }
  }
}

void write_file_atomic(const std::string& path, const std::string& data) {
  write_file_atomic(path, [&](std::ostream& out) { out.write(data.data(), std::streamsize(data.size())); });
}

bool same_file(const std::string& a, const std::string& b) {
  if (a == b) return true;
  struct stat sa {
  }, sb{};
  const bool ea = stat(a.c_str(), &sa) == 0, eb = stat(b.c_str(), &sb) == 0;
  if (ea && eb) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  if (ea || eb) return false;  // one exists, the other does not
  // Neither exists yet (two outputs): the same path however it is spelled (./x, dir/../x, absolute).
  const std::string na = normalised_path(a);
  return !na.empty() && na == normalised_path(b);
}

std::string normalised_path(const std::string& path) {
  std::error_code e;
  const std::filesystem::path p = std::filesystem::weakly_canonical(std::filesystem::absolute(path, e), e);
  return e ? std::string() : p.string();
}

}  // namespace maskle
