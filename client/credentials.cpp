#include "credentials.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace cdkf::client {

namespace {

std::string FileOf(const ConnectionArgs& a, int64_t run) {
  std::string partition;
  for (const char c : a.partition)
    partition += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return CredentialDir(a) + "/" + std::to_string(a.domain) + "-" + partition + "-" +
         std::to_string(run);
}

}  // namespace

std::string CredentialDir(const ConnectionArgs& a) {
  if (!a.credential_dir.empty()) return a.credential_dir;
  if (const char* d = std::getenv("CDKF_CREDENTIALS"); d != nullptr && *d) return d;
  if (const char* d = std::getenv("XDG_STATE_HOME"); d != nullptr && *d) {
    return std::string(d) + "/cdkf/credentials";
  }
  const char* home = std::getenv("HOME");
  return std::string(home != nullptr && *home ? home : ".") + "/.local/state/cdkf/credentials";
}

Status SaveCredential(const ConnectionArgs& a, int64_t run, const std::string& credential) {
  const std::string dir = CredentialDir(a);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": cannot create: " + ec.message());
  ::chmod(dir.c_str(), 0700);
  const std::string path = FileOf(a, run);
  ::unlink(path.c_str());  // a new file, never one planted there
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW, 0600);
  if (fd < 0) return Status::IoError(path + ": cannot create: " + std::strerror(errno));
  const std::string line = credential + "\n";
  const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  if (::close(fd) != 0 || !written) return Status::IoError(path + ": write failed");
  return Status::Ok();
}

std::string LoadCredential(const ConnectionArgs& a, int64_t run) {
  const std::string path = FileOf(a, run);
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > 256) return "";
  std::ifstream in(path);
  std::string credential;
  std::getline(in, credential);
  return credential;
}

void ForgetCredential(const ConnectionArgs& a, int64_t run) { ::unlink(FileOf(a, run).c_str()); }

}  // namespace cdkf::client
