// A fresh SQLite store path for a test: `name` in the test's temporary directory, with this
// process's id, and no file (nor its WAL) left from an earlier run.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace ferret::testing {

inline std::string TempStore(const char* name) {
  std::string path = ::testing::TempDir() + "/" + name + "-" + std::to_string(getpid());
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  return path;
}

}  // namespace ferret::testing
