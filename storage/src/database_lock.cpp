#include "cdkf/storage/database_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <utility>

namespace cdkf::storage {

namespace {

// The holder's line, "host H, pid P, since T", as the holder wrote it (at most 512 bytes, one
// line, control characters dropped); "" when the file is empty.
std::string ReadHolder(int fd) {
  char buf[512];
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string line;
  for (ssize_t i = 0; i < n && buf[i] != '\n'; ++i) {
    if (static_cast<unsigned char>(buf[i]) >= 0x20) line += buf[i];
  }
  return line;
}

}  // namespace

Result<std::string> ResolveDatabaseFile(const std::string& database_path) {
  std::string resolved;
  if (char* real = ::realpath(database_path.c_str(), nullptr); real != nullptr) {
    resolved = real;
    std::free(real);
  } else if (errno != ENOENT) {
    return Status::IoError(database_path + ": cannot resolve the path: " + std::strerror(errno));
  } else {
    struct stat link {};
    if (::lstat(database_path.c_str(), &link) == 0) {  // a symlink whose target does not exist
      return Status::IoError(database_path +
                             ": is a symbolic link to a file that does not exist; name the "
                             "database file itself");
    }
    // A new database: its folder resolved, its name as given.
    const size_t slash = database_path.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : database_path.substr(0, slash + 1);
    const std::string name =
        slash == std::string::npos ? database_path : database_path.substr(slash + 1);
    char* real_dir = ::realpath(dir.c_str(), nullptr);
    if (real_dir == nullptr) {
      return Status::IoError(database_path +
                             ": cannot resolve its folder: " + std::strerror(errno));
    }
    resolved = std::string(real_dir) + "/" + name;
    std::free(real_dir);
  }
  struct stat st {};
  if (::stat(resolved.c_str(), &st) == 0 && S_ISREG(st.st_mode) && st.st_nlink > 1) {
    return Status::IoError(
        database_path + " has " + std::to_string(st.st_nlink) +
        " hard links: under another name a second cdkf-server or reader would keep a write-ahead "
        "log of its own and corrupt the database; remove the other links (find -samefile) or "
        "use a copy");
  }
  return resolved;
}

Result<DatabaseLock> DatabaseLock::Acquire(const std::string& database_path) {
  // One lock per file, whatever name it is reached by: the lock file sits beside the path the
  // database resolves to (symlinks followed), and a file with other hard links is refused.
  CDKF_ASSIGN_OR_RETURN(const std::string resolved, ResolveDatabaseFile(database_path));
  const std::string path = resolved + ".lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) {
    return Status::IoError("cannot open the lock file " + path + ": " + std::strerror(errno));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    std::string holder = err == EWOULDBLOCK ? ReadHolder(fd) : "";
    ::close(fd);
    if (err != EWOULDBLOCK) {
      return Status::IoError("cannot lock " + path + ": " + std::strerror(err));
    }
    return Status::IoError(
        database_path + " is in use by another cdkf-server (" +
        (holder.empty() ? std::string("its host and pid not written yet") : holder) +
        "; lock file " + path + "): a database has one server at a time");
  }
  char host[256] = "unknown";
  (void)::gethostname(host, sizeof host - 1);
  char since[32] = "";
  const std::time_t now = std::time(nullptr);
  std::strftime(since, sizeof since, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  const std::string line = "host " + std::string(host) + ", pid " + std::to_string(::getpid()) +
                           ", since " + since + "\n";
  // The lock is held either way; a failed write only leaves the holder undescribed.
  const bool described = ::ftruncate(fd, 0) == 0 && ::pwrite(fd, line.data(), line.size(), 0) ==
                                                        static_cast<ssize_t>(line.size());
  (void)described;
  return DatabaseLock(fd, path);
}

DatabaseLock::DatabaseLock(DatabaseLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), path_(std::move(other.path_)) {}

DatabaseLock& DatabaseLock::operator=(DatabaseLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
  }
  return *this;
}

DatabaseLock::~DatabaseLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

}  // namespace cdkf::storage
