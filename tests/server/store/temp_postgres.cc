#include "tests/server/store/temp_postgres.h"

#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <fmt/format.h>

namespace ferret::testing {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
    port = ntohs(a.sin_port);
  }
  ::close(fd);
  return port;
}

absl::StatusOr<std::unique_ptr<TempPostgres>> TempPostgres::Start() {
  std::unique_ptr<TempPostgres> pg(new TempPostgres);
  pg->bin_ = "/usr/lib/postgresql/15/bin";
  if (!std::filesystem::exists(pg->bin_ + "/initdb")) {
    return absl::FailedPreconditionError(
        "PostgreSQL 15 is not installed (/usr/lib/postgresql/15/bin/initdb): install the Debian "
        "package postgresql-15 (scripts/install-deps.sh does)");
  }
  std::string tmpl = (std::filesystem::temp_directory_path() / "ferret-pg-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) return absl::InternalError("mkdtemp failed");
  pg->dir_ = tmpl;
  if (::geteuid() == 0) {
    const passwd* user = ::getpwnam("postgres");
    if (user == nullptr) {
      return absl::FailedPreconditionError(
          "running as root, the test server needs the system user 'postgres' (created by the "
          "postgresql-15 package)");
    }
    if (::chown(pg->dir_.c_str(), user->pw_uid, user->pw_gid) != 0) {
      return absl::InternalError(fmt::format("cannot hand {} to user postgres", pg->dir_));
    }
    pg->run_as_ = "runuser -u postgres -- ";
  }
  pg->port_ = FreePort();
  pg->url_ = fmt::format("postgresql://ferret@127.0.0.1:{}/postgres", pg->port_);
  if (absl::Status s = pg->Run("initdb", fmt::format("-D {}/data -A trust -U ferret -E UTF8 "
                                                     "--no-sync > {}/initdb.log 2>&1",
                                                     pg->dir_, pg->dir_));
      !s.ok()) {
    return absl::UnavailableError(
        fmt::format("{}: {}", std::string(s.message()), ReadFile(pg->dir_ + "/initdb.log")));
  }
  if (absl::Status s = pg->Restart(); !s.ok()) return s;
  return pg;
}

TempPostgres::~TempPostgres() {
  if (!dir_.empty()) {
    (void)Run("pg_ctl", fmt::format("-D {}/data -m immediate -w stop > /dev/null 2>&1", dir_));
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }
}

absl::Status TempPostgres::Run(const std::string& tool, const std::string& args) const {
  const std::string command = fmt::format("{}{}/{} {}", run_as_, bin_, tool, args);
  const int rc = std::system(command.c_str());
  if (rc != 0) return absl::UnavailableError(fmt::format("'{}' exited with {}", command, rc));
  return absl::OkStatus();
}

absl::Status TempPostgres::Stop() {
  return Run("pg_ctl", fmt::format("-D {}/data -m fast -w stop > /dev/null 2>&1", dir_));
}

absl::Status TempPostgres::Restart() {
  const absl::Status s =
      Run("pg_ctl", fmt::format("-D {0}/data -l {0}/server.log -w -t 30 -o \"-p {1} -k {0} -c "
                                "listen_addresses=127.0.0.1\" start > /dev/null 2>&1",
                                dir_, port_));
  if (!s.ok()) {
    return absl::UnavailableError(
        fmt::format("{}: {}", std::string(s.message()), ReadFile(dir_ + "/server.log")));
  }
  return absl::OkStatus();
}

}  // namespace ferret::testing
