// FerretdProcess: a real ferretd started as a child process on loopback with its own SQLite
// store in a temporary directory, for the integration tests. Port 0 and --port-file avoid
// port clashes between tests running in parallel.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <grpcpp/channel.h>

#include "ferret/v1/service.grpc.pb.h"

namespace ferret::testing {

class FerretdProcess {
 public:
  // A fresh temporary directory holds the store; `extra` flags are passed on.
  explicit FerretdProcess(std::vector<std::string> extra = {});
  ~FerretdProcess();

  // The store the next Start passes instead of the temporary SQLite file (a PostgreSQL URI).
  void set_store(std::string store) { store_ = std::move(store); }

  // Starts ferretd and waits until it serves (port file written). False on failure; the log
  // says why (see log()).
  bool Start();
  // kill -9: no drain, no goodbye.
  void Kill();
  // SIGTERM; returns the exit code.
  int Terminate();

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  // The running server's resident set (VmRSS), in bytes; 0 when it does not run.
  std::int64_t ResidentBytes() const;
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  const std::string& store() const { return store_; }
  const std::string& dir() const { return dir_; }
  std::string log() const;
  std::shared_ptr<grpc::Channel> Channel() const;
  std::unique_ptr<v1::Ferret::Stub> Stub() const;

  // Runs ferretd with `args` to completion; returns its exit code and fills *output
  // (stdout + stderr).
  static int RunToExit(const std::vector<std::string>& args, std::string* output);

 private:
  std::vector<std::string> extra_;
  std::string dir_;
  std::string store_;
  pid_t pid_ = -1;
  int port_ = 0;
  int starts_ = 0;
};

// The whole file at `path` ("" when it cannot be read).
std::string ReadAll(const std::string& path);

struct HttpReply {
  int status = 0;  // 0: the server could not be reached
  std::string body;
};

// One HTTP/1.0 GET of `path` on 127.0.0.1:`port`, with an Authorization header when given.
HttpReply HttpGet(int port, const std::string& path, const std::string& authorization = "");

// Runs `command` through the shell and returns its stdout and stderr; *code gets its exit
// status.
std::string Capture(const std::string& command, int* code);

}  // namespace ferret::testing
