// DatabaseLock: one server per database file. A server holds an exclusive advisory lock (flock)
// on "<database>.lock" for its lifetime, with its host, process id and start time written in the
// file, so that a second server on the same database refuses to start and names the holder
// instead of marking the first server's runs interrupted under it. The kernel drops the lock when
// the holder exits, however it exits (SIGKILL included): a stale lock file does not block anyone.
//
// The lock is of the file the path resolves to: symlinks are followed (the lock file sits beside
// the real file), and a database file with other hard links is refused, since two names of one
// file would give two servers two write-ahead logs of one database.
//
// Move-only; the destructor releases the lock (the file stays, with the last holder's line).
#pragma once

#include <string>

#include "cdkf/status.h"

namespace cdkf::storage {

// The absolute path `database_path` resolves to (symlinks followed; for a file not yet created,
// its folder resolved). IoError naming the path for a dangling symlink, a folder that cannot be
// resolved, or a regular file with more than one hard link.
Result<std::string> ResolveDatabaseFile(const std::string& database_path);

class DatabaseLock {
 public:
  // Takes the lock of `database_path` ("<resolved path>.lock", created if missing; see
  // ResolveDatabaseFile, whose errors it returns). IoError when
  // another process holds it: "<database_path> is in use by another cdkf-server (host H, pid P,
  // since T; lock file <database_path>.lock): a database has one server at a time"; IoError
  // naming the file when it cannot be created or locked for another reason.
  static Result<DatabaseLock> Acquire(const std::string& database_path);

  DatabaseLock(DatabaseLock&& other) noexcept;
  DatabaseLock& operator=(DatabaseLock&& other) noexcept;
  DatabaseLock(const DatabaseLock&) = delete;
  DatabaseLock& operator=(const DatabaseLock&) = delete;
  ~DatabaseLock();

  const std::string& path() const { return path_; }

 private:
  DatabaseLock(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  int fd_ = -1;
  std::string path_;
};

}  // namespace cdkf::storage
