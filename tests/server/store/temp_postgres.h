// TempPostgres: a throw-away PostgreSQL 15 server for tests: initdb into a fresh temporary
// directory, postgres on a free loopback port with its socket in that directory, trust
// authentication for the user "ferret". As root (CI) the server runs as the system user
// "postgres", since it refuses to run as root. Stopped (immediate shutdown) and removed when
// destroyed.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace ferret::testing {

// A loopback port nobody listens on now (the kernel's choice for port 0).
int FreePort();

class TempPostgres {
 public:
  // The reason, with initdb's or the server's log, when the binaries are missing (Debian
  // package postgresql-15, scripts/install-deps.sh) or the server does not start.
  static absl::StatusOr<std::unique_ptr<TempPostgres>> Start();
  ~TempPostgres();
  TempPostgres(const TempPostgres&) = delete;
  TempPostgres& operator=(const TempPostgres&) = delete;

  // postgresql://ferret@127.0.0.1:PORT/postgres
  const std::string& url() const { return url_; }
  // Stops the server (fast shutdown: connections are cut) and starts it again on the same
  // data and port.
  absl::Status Stop();
  absl::Status Restart();

 private:
  TempPostgres() = default;
  absl::Status Run(const std::string& tool, const std::string& args) const;

  std::string bin_;  // /usr/lib/postgresql/15/bin
  std::string dir_;
  std::string run_as_;  // "runuser -u postgres -- " as root, "" otherwise
  int port_ = 0;
  std::string url_;
};

}  // namespace ferret::testing
