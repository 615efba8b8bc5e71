// Reading the text files a user hands the library (robot, scenario and trajectory files):
// one bounded reader, so that no file can make a process read forever (a FIFO, /dev/zero,
// a directory) or exhaust its memory (a huge file).
#pragma once

#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace cablerobot {

/// Largest robot or scenario file read [bytes]: the built-in robots are about 5 kB, a robot
/// with the most bodies and cables a file may describe (robot_file.hpp) about 200 kB.
constexpr std::size_t kMaxConfigFileBytes = std::size_t{1} << 20;  // 1 MiB

/// Largest trajectory CSV read [bytes]: 200 000 rows of 13 numbers at 17 digits is ~50 MB.
constexpr std::size_t kMaxCsvFileBytes = std::size_t{64} << 20;  // 64 MiB

/// The whole text of the regular file `path`, at most `max_bytes` long. `what` names the
/// file's role in messages ("robot file", "scenario file").
/// @throws std::invalid_argument "<path>: cannot read the <what> (<reason>)" if the file is
///         missing, not a regular file (directory, FIFO, device), unreadable or too large
///         (the message gives the size and the bound).
std::string read_text_file(const std::string& path, const std::string& what, std::size_t max_bytes);

/// An output file that cannot be written (no such directory, a path under a regular file,
/// a full disk, not a regular file, permissions). Python: cablerobot.OutputError, a
/// subclass of OSError. what(): "<function> fails: cannot write '<path>' (<reason>)".
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Checks that `path` can be an output file before long work starts: its directory exists
/// and is a directory, and the path is absent or a regular file (never a device such as
/// /dev/full, which a rename would replace). @throws OutputError naming `function`.
void check_output_path(const std::string& path, const std::string& function);

/// Writes a file atomically: everything goes to a temporary file in the same directory,
/// which commit() flushes, closes and renames onto `path`; if commit() is not reached (an
/// exception), the destructor removes the temporary file and `path` is left untouched.
class AtomicFile {
 public:
  /// @throws OutputError (see check_output_path) naming `function`.
  AtomicFile(std::string path, std::string function);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::FILE* stream() { return file_; }
  /// @throws OutputError if a write failed (e.g. ENOSPC) or the rename fails.
  void commit();

 private:
  [[noreturn]] void fail(const std::string& reason);
  std::string path_, function_, temporary_;
  std::FILE* file_ = nullptr;
};

}  // namespace cablerobot
