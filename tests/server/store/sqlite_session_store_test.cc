#include "server/store/sqlite_session_store.h"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

std::string TempStore(const char* name) {
  std::string path = ::testing::TempDir() + "/" + name + "-" + std::to_string(getpid());
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  return path;
}

TEST(SqliteSessionStoreTest, CommittedStepsSurviveReopening) {
  const std::string path = TempStore("store-reopen.db");
  StoredSession row;
  row.id = "s-1";
  row.owner = "robot-a";
  row.config = std::string("\0config", 7);  // blobs keep their zero bytes
  row.seed = 42;
  {
    auto store = SqliteSessionStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
    ASSERT_TRUE((*store)->CreateSession(row).ok());
    EXPECT_EQ((*store)->CreateSession(row).code(), absl::StatusCode::kAlreadyExists);
    EXPECT_FALSE((*store)->LoadLastStep("s-1")->has_value());
    for (std::uint64_t seq = 1; seq <= 2; ++seq) {
      row.next_sequence = seq + 1;
      row.steps = static_cast<std::uint32_t>(seq);
      StoredStep step;
      step.sequence = seq;
      step.action = "move_base front";
      step.reply = "reply " + std::to_string(seq);
      ASSERT_TRUE((*store)->CommitStep(row, step, "snapshot " + std::to_string(seq)).ok());
    }
    StoredSession ghost;
    ghost.id = "s-unknown";
    EXPECT_EQ((*store)->UpdateSession(ghost).code(), absl::StatusCode::kNotFound);
  }
  auto store = SqliteSessionStore::Open(path);
  ASSERT_TRUE(store.ok());
  auto rows = (*store)->LoadSessions();
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ(rows->front().config, row.config);
  EXPECT_EQ(rows->front().next_sequence, 3u);
  EXPECT_EQ(rows->front().owner, "robot-a");
  auto last = (*store)->LoadLastStep("s-1");
  ASSERT_TRUE(last.ok() && last->has_value());
  EXPECT_EQ((*last)->sequence, 2u);
  EXPECT_EQ((*last)->reply, "reply 2");
  EXPECT_EQ(**(*store)->LoadSnapshot("s-1"), "snapshot 2");
  ASSERT_TRUE((*store)->DropSnapshot("s-1").ok());
  EXPECT_FALSE((*store)->LoadSnapshot("s-1")->has_value());
}

TEST(SqliteSessionStoreTest, UnopenableFileIsUnavailable) {
  auto store = SqliteSessionStore::Open("/nonexistent-dir/ferret.db");
  EXPECT_EQ(store.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(std::string(store.status().message()).find("cannot open store"), std::string::npos);
}

}  // namespace
}  // namespace ferret::server
