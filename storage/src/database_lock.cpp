#include "cdkf/storage/database_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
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

Result<DatabaseLock> DatabaseLock::Acquire(const std::string& database_path) {
  const std::string path = database_path + ".lock";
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
