#include "cablerobot/model/text_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <random>
#include <stdexcept>
#include <vector>

namespace cablerobot {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what,
                       const std::string& reason) {
  throw std::invalid_argument(path + ": cannot read the " + what + " (" + reason + ")");
}

// Closes the descriptor on every path out of read_text_file.
struct Descriptor {
  int fd;
  ~Descriptor() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

std::string read_text_file(const std::string& path, const std::string& what,
                           std::size_t max_bytes) {
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) {
    fail(path, what, errno == ENOENT ? "no such file" : std::strerror(errno));
  }
  if (S_ISDIR(info.st_mode)) fail(path, what, "it is a directory");
  // FIFOs block the reader forever and devices such as /dev/zero never end: only regular
  // files are read. stat() first so that opening a FIFO cannot block either.
  if (!S_ISREG(info.st_mode)) fail(path, what, "not a regular file");
  const auto limit_text = std::to_string(max_bytes) + " bytes";
  if (static_cast<unsigned long long>(info.st_size) > max_bytes) {
    fail(path, what,
         "it has " + std::to_string(info.st_size) + " bytes, more than the limit of " + limit_text);
  }
  // O_NONBLOCK: should the path have become a FIFO since stat(), open() does not wait.
  Descriptor file{::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC)};
  if (file.fd < 0) fail(path, what, std::strerror(errno));
  struct stat opened {};
  if (::fstat(file.fd, &opened) != 0 || !S_ISREG(opened.st_mode)) {
    fail(path, what, "not a regular file");
  }
  std::string text;
  char buffer[65536];
  for (;;) {
    const ssize_t got = ::read(file.fd, buffer, sizeof buffer);
    if (got < 0) {
      if (errno == EINTR) continue;
      fail(path, what, std::strerror(errno));
    }
    if (got == 0) break;
    // The file may grow while it is read: the bound holds for what is read, not only for
    // what stat() said.
    if (text.size() + static_cast<std::size_t>(got) > max_bytes) {
      fail(path, what, "it has more than the limit of " + limit_text);
    }
    text.append(buffer, static_cast<std::size_t>(got));
  }
  return text;
}

namespace {

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

[[noreturn]] void output_fail(const std::string& function, const std::string& path,
                              const std::string& reason) {
  throw OutputError(function + " fails: cannot write '" + path + "' (" + reason + ")");
}

}  // namespace

void check_output_path(const std::string& path, const std::string& function) {
  if (path.empty()) output_fail(function, path, "empty file name");
  if (path.back() == '/') output_fail(function, path, "it names a directory");
  struct stat info {};
  if (::stat(path.c_str(), &info) == 0) {
    if (S_ISDIR(info.st_mode)) output_fail(function, path, "it is a directory");
    if (!S_ISREG(info.st_mode)) output_fail(function, path, "it exists and is not a regular file");
    return;
  }
  if (errno == ENOTDIR) output_fail(function, path, "a component of the path is not a directory");
  if (errno != ENOENT) output_fail(function, path, std::strerror(errno));
  const std::string directory = directory_of(path);
  if (::stat(directory.c_str(), &info) != 0) {
    output_fail(function, path,
                errno == ENOTDIR ? std::string("a component of the path is not a directory")
                                 : "directory '" + directory + "': " + std::strerror(errno));
  }
  if (!S_ISDIR(info.st_mode)) {
    output_fail(function, path, "'" + directory + "' is not a directory");
  }
}

AtomicFile::AtomicFile(std::string path, std::string function)
    : path_(std::move(path)), function_(std::move(function)) {
  check_output_path(path_, function_);
  // A new name next to the path, created with mode 0666 less the umask, as open() creates
  // any file: mkstemp's fixed 0600 (or a chmod to a fixed mode) would ignore the umask.
  int fd = -1;
  std::random_device entropy;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, ".tmp-%08x", static_cast<unsigned>(entropy()));
    temporary_ = path_ + suffix;
    fd = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    const int error = errno;
    temporary_.clear();
    output_fail(function_, path_, std::strerror(error));
  }
  file_ = ::fdopen(fd, "w");
  if (file_ == nullptr) {
    const int error = errno;
    ::close(fd);
    ::unlink(temporary_.c_str());
    temporary_.clear();
    output_fail(function_, path_, std::strerror(error));
  }
}

AtomicFile::~AtomicFile() {
  if (file_ != nullptr) std::fclose(file_);
  if (!temporary_.empty()) ::unlink(temporary_.c_str());
}

void AtomicFile::fail(const std::string& reason) {
  if (file_ != nullptr) std::fclose(file_);
  file_ = nullptr;
  if (!temporary_.empty()) ::unlink(temporary_.c_str());
  temporary_.clear();
  output_fail(function_, path_, reason);
}

void AtomicFile::commit() {
  if (std::ferror(file_) != 0) fail(std::strerror(errno != 0 ? errno : EIO));
  if (std::fflush(file_) != 0) fail(std::strerror(errno));
  if (::fsync(::fileno(file_)) != 0 && errno != EINVAL) fail(std::strerror(errno));
  const int closed = std::fclose(file_);
  file_ = nullptr;
  if (closed != 0) fail(std::strerror(errno));
  if (::rename(temporary_.c_str(), path_.c_str()) != 0) fail(std::strerror(errno));
  temporary_.clear();
}

}  // namespace cablerobot
