// A private PostgreSQL server for the tests of the PostgreSQL run store: initdb and pg_ctl of
// Debian's `postgresql` package in a folder of its own, on a port of its own, trust
// authentication on 127.0.0.1 and a socket in that folder, fsync off. PostgreSQL refuses to run as
// root, so as root it runs as the `postgres` user. One instance per test program, started on
// first use and stopped at exit; each test gets a database of its own (NewDatabase).
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cdkf::testing {

class PostgresInstance {
 public:
  // The shared instance, or nullptr with *why set when PostgreSQL is not installed or does not
  // start.
  static PostgresInstance* Get(std::string* why) {
    static PostgresInstance instance;
    if (!instance.error_.empty()) {
      *why = instance.error_;
      return nullptr;
    }
    return &instance;
  }

  // A new empty database; its libpq connection URI ("" on failure, with *why set).
  std::string NewDatabase(std::string* why) {
    const std::string name = "cdkf_test_" + std::to_string(++databases_);
    if (Run(bin_ + "/createdb -h " + dir_ + " -p " + std::to_string(port_) + " -U postgres " +
            name) != 0) {
      *why = "createdb " + name + " failed";
      return "";
    }
    return ConnInfo(name);
  }
  std::string ConnInfo(const std::string& database) const {
    return "postgresql://postgres@127.0.0.1:" + std::to_string(port_) + "/" + database;
  }

  // Runs `sql` (several statements) with psql in the database of `uri`, stopping at the first
  // error; false with *why set (psql's output) when it fails.
  bool RunSql(const std::string& uri, const std::string& sql, std::string* why) const {
    const std::string file = dir_ + "/script-" + std::to_string(++scripts_) + ".sql";
    {
      std::ofstream out(file);
      out << sql;
    }
    const std::string log = file + ".log";
    if (Run(bin_ + "/psql -q -v ON_ERROR_STOP=1 '" + uri + "' -f " + file + " >" + log + " 2>&1") !=
        0) {
      *why = "psql failed: " + Head(log);
      return false;
    }
    return true;
  }

  PostgresInstance(const PostgresInstance&) = delete;
  PostgresInstance& operator=(const PostgresInstance&) = delete;
  ~PostgresInstance() {
    if (started_) {
      (void)Run(As() + bin_ + "/pg_ctl -D " + dir_ + "/data -m immediate -w stop >/dev/null 2>&1");
    }
    if (!dir_.empty()) {
      std::error_code ec;
      std::filesystem::remove_all(dir_, ec);
    }
  }

 private:
  PostgresInstance() {
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator("/usr/lib/postgresql", ec)) {
      if (std::filesystem::exists(e.path() / "bin" / "initdb", ec))
        bin_ = (e.path() / "bin").string();
    }
    if (bin_.empty()) {
      error_ =
          "PostgreSQL is not installed (apt-get install postgresql): no initdb under "
          "/usr/lib/postgresql/*/bin";
      return;
    }
    root_ = ::geteuid() == 0;
    if (root_ && std::system("id postgres >/dev/null 2>&1") != 0) {
      error_ = "running as root and there is no postgres user to run PostgreSQL as";
      return;
    }
    dir_ = "/tmp/cdkf-pg-" + std::to_string(::getpid());
    port_ = 20000 + static_cast<int>(::getpid() % 20000);
    std::filesystem::create_directories(dir_, ec);
    std::filesystem::permissions(dir_, std::filesystem::perms::all, ec);  // the postgres user
    if (root_) (void)Run("chown postgres " + dir_);
    const std::string log = dir_ + "/setup.log";
    if (Run(As() + bin_ + "/initdb -D " + dir_ + "/data -A trust -U postgres >" + log + " 2>&1") !=
        0) {
      error_ = "initdb failed: " + Head(log);
      return;
    }
    const std::string options = "-p " + std::to_string(port_) + " -k " + dir_ +
                                " -c listen_addresses=127.0.0.1 -c fsync=off "
                                "-c synchronous_commit=off -c max_connections=50";
    if (Run(As() + bin_ + "/pg_ctl -D " + dir_ + "/data -o '" + options + "' -l " + dir_ +
            "/server.log -w -t 60 start >>" + log + " 2>&1") != 0) {
      error_ = "pg_ctl start failed: " + Head(dir_ + "/server.log");
      return;
    }
    started_ = true;
  }

  std::string As() const { return root_ ? "runuser -u postgres -- " : ""; }
  static int Run(const std::string& cmd) {
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  static std::string Head(const std::string& path) {
    std::ifstream in(path);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str().substr(0, 600);
  }

  std::string bin_, dir_, error_;
  int port_ = 0;
  mutable int scripts_ = 0;
  bool root_ = false, started_ = false;
  int databases_ = 0;
};

}  // namespace cdkf::testing
