#include "report/files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <vector>

namespace adaptune::report {
namespace {

namespace fs = std::filesystem;

std::string Reason() { return std::strerror(errno); }

// The path a write lands on: a symbolic link's final target (a dangling link's
// target path, so the file is created there), else the path itself.
std::string Destination(const std::string& path) {
  std::error_code ec;
  fs::path p = path;
  for (int depth = 0; depth < 40 && fs::is_symlink(p, ec); ++depth) {
    const fs::path target = fs::read_symlink(p, ec);
    if (ec) break;
    p = target.is_absolute() ? target : p.parent_path() / target;
  }
  return p.string();
}

void WriteAll(int fd, const std::string& text, const std::string& path) {
  for (size_t done = 0; done < text.size();) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error(path + ": write failed: " + Reason());
    done += static_cast<size_t>(n);
  }
}

}  // namespace

void WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string target = Destination(path);
  struct stat st {};
  const bool exists = ::stat(target.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode))
    throw std::runtime_error(path + ": is a directory");
  if (exists && !S_ISREG(st.st_mode)) {
    // A device, FIFO or socket: write into it, never replace it.
    const int fd = ::open(target.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd < 0) throw std::runtime_error(path + ": cannot open: " + Reason());
    try {
      WriteAll(fd, text, path);
    } catch (...) {
      ::close(fd);
      throw;
    }
    if (::close(fd) != 0)
      throw std::runtime_error(path + ": write failed: " + Reason());
    return;
  }
  fs::path dir = fs::path(target).parent_path();
  if (dir.empty()) dir = ".";
  std::string leaf = ".";  // appended, not "." + ...: GCC 12's -Wrestrict
  leaf.append(fs::path(target).filename().string()).append(".XXXXXX");
  std::string temp = (dir / leaf).string();
  std::vector<char> name(temp.begin(), temp.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0)
    throw std::runtime_error(path + ": cannot write beside it: " + Reason());
  temp = name.data();
  try {
    WriteAll(fd, text, path);
    // The replacement keeps the permissions of the file it replaces.
    ::fchmod(fd, exists ? (st.st_mode & 07777) : 0644);
    if (::fsync(fd) != 0)
      throw std::runtime_error(path + ": write failed: " + Reason());
  } catch (...) {
    ::close(fd);
    ::unlink(temp.c_str());
    throw;
  }
  if (::close(fd) != 0) {
    ::unlink(temp.c_str());
    throw std::runtime_error(path + ": write failed: " + Reason());
  }
  if (::rename(temp.c_str(), target.c_str()) != 0) {
    const std::string why = Reason();
    ::unlink(temp.c_str());
    throw std::runtime_error(path + ": cannot replace the file: " + why);
  }
}

void CheckWritable(const std::string& path, const std::string& option) {
  const std::string target = Destination(path);
  std::error_code ec;
  if (fs::is_directory(target, ec))
    throw std::invalid_argument(option + " " + path + ": is a directory");
  if (fs::exists(target, ec) && !fs::is_regular_file(target, ec)) {
    // Written in place: it must be writable itself.
    if (::access(target.c_str(), W_OK) != 0)
      throw std::invalid_argument(option + " " + path + ": is not writable");
    return;
  }
  fs::path dir = fs::path(target).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) {
    throw std::invalid_argument(option + " " + path + ": folder '" +
                                dir.string() + "' does not exist");
  }
  if (::access(dir.c_str(), W_OK) != 0) {
    throw std::invalid_argument(option + " " + path + ": folder '" +
                                dir.string() + "' is not writable");
  }
}

}  // namespace adaptune::report
