#include "server/store/sqlite_session_store.h"
#include "tests/server/store/temp_store.h"

#include <unistd.h>

#include <sqlite3.h>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

using testing::TempStore;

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
    // A step's row, or a pause's, does not carry the configuration: the stored one stays.
    StoredSession without_config = row;
    without_config.config.clear();
    ASSERT_TRUE((*store)->UpdateSession(without_config).ok());
    StoredStep third;
    third.sequence = 3;
    third.redo = "record";
    without_config.next_sequence = 4;
    ASSERT_TRUE((*store)->CommitStep(without_config, third, std::nullopt).ok());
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
  EXPECT_EQ(rows->front().next_sequence, 4u);
  EXPECT_EQ(rows->front().owner, "robot-a");
  auto last = (*store)->LoadLastStep("s-1");
  ASSERT_TRUE(last.ok() && last->has_value());
  EXPECT_EQ((*last)->sequence, 3u);
  EXPECT_EQ((*last)->redo, "record");
  EXPECT_EQ((*(*store)->LoadSnapshot("s-1"))->bytes, "snapshot 2");
  EXPECT_EQ((*(*store)->LoadSnapshot("s-1"))->sequence, 2u);
  ASSERT_TRUE((*store)->DropSnapshot("s-1").ok());
  EXPECT_FALSE((*store)->LoadSnapshot("s-1")->has_value());
}

TEST(SqliteSessionStoreTest, StepsWithRedoRecordsKeepTheOlderSnapshotUntilANewerOneIsSaved) {
  auto store = SqliteSessionStore::Open(TempStore("store-redo.db"));
  ASSERT_TRUE(store.ok()) << store.status();
  StoredSession row;
  row.id = "s-1";
  ASSERT_TRUE((*store)->CreateSession(row).ok());
  StoredStep step;
  step.sequence = 1;
  step.reply = "reply 1";
  ASSERT_TRUE((*store)->CommitStep(row, step, "snapshot 1").ok());
  // Without a snapshot a step must say how to redo it, or complete one stored with a record.
  step.sequence = 2;
  EXPECT_EQ((*store)->CommitStep(row, step, std::nullopt).code(),
            absl::StatusCode::kInvalidArgument);
  for (std::uint64_t seq = 2; seq <= 3; ++seq) {
    step.sequence = seq;
    step.redo = "redo " + std::to_string(seq);
    ASSERT_TRUE((*store)->CommitStep(row, step, std::nullopt).ok());
  }
  EXPECT_EQ((*(*store)->LoadSnapshot("s-1"))->sequence, 1u);
  auto after = (*store)->LoadStepsAfter("s-1", 1);
  ASSERT_TRUE(after.ok());
  ASSERT_EQ(after->size(), 2u);
  EXPECT_EQ((*after)[0].redo, "redo 2");
  EXPECT_EQ((*after)[1].sequence, 3u);
  // The complete row of step 3 (action, reply) keeps its record.
  StoredStep complete;
  complete.sequence = 3;
  complete.action = "move_head 1";
  complete.reply = "reply 3";
  ASSERT_TRUE((*store)->CommitStep(row, complete, std::nullopt).ok());
  auto last = (*store)->LoadLastStep("s-1");
  ASSERT_TRUE(last.ok() && last->has_value());
  EXPECT_EQ((*last)->action, "move_head 1");
  EXPECT_EQ((*last)->reply, "reply 3");
  EXPECT_EQ((*last)->redo, "redo 3");

  // A background snapshot replaces only an older one.
  ASSERT_TRUE((*store)->SaveSnapshot("s-1", 3, "snapshot 3").ok());
  ASSERT_TRUE((*store)->SaveSnapshot("s-1", 2, "snapshot 2, late").ok());
  EXPECT_EQ((*(*store)->LoadSnapshot("s-1"))->bytes, "snapshot 3");
  EXPECT_TRUE((*store)->LoadStepsAfter("s-1", 3)->empty());
  // The records the snapshot covers are gone (a sensor step's is its frame); the log stays.
  auto all = (*store)->LoadStepsAfter("s-1", 0);
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 3u);
  for (const StoredStep& s : *all) EXPECT_TRUE(s.redo.empty()) << s.sequence;
  EXPECT_EQ((*all)[2].action, "move_head 1");
  // A completion that arrives after a snapshot covered its step still completes it; one of a
  // step never stored is refused.
  complete.action = "move_head 2";
  ASSERT_TRUE((*store)->CommitStep(row, complete, std::nullopt).ok());
  EXPECT_EQ((*(*store)->LoadLastStep("s-1"))->action, "move_head 2");
  complete.sequence = 9;
  EXPECT_EQ((*store)->CommitStep(row, complete, std::nullopt).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(SqliteSessionStoreTest, FramesStoredApartComeWithTheirStepsUntilASnapshotCoversThem) {
  auto store = SqliteSessionStore::Open(TempStore("store-frames.db"));
  ASSERT_TRUE(store.ok()) << store.status();
  StoredSession row;
  row.id = "s-1";
  ASSERT_TRUE((*store)->CreateSession(row).ok());
  StoredStep step;
  step.redo = "record";
  for (std::uint64_t seq = 1; seq <= 3; ++seq) {
    // Written before its step, as a sensor step does; a resent step writes it again.
    ASSERT_TRUE((*store)->SaveFrame("s-1", seq, "old frame").ok());
    ASSERT_TRUE((*store)->SaveFrame("s-1", seq, "frame " + std::to_string(seq)).ok());
    step.sequence = seq;
    ASSERT_TRUE((*store)->CommitStep(row, step, std::nullopt).ok());
  }
  ASSERT_TRUE((*store)->SaveFrame("s-1", 4, "a frame whose step failed").ok());
  auto steps = (*store)->LoadStepsAfter("s-1", 1);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 2u);
  EXPECT_EQ((*steps)[0].frame, "frame 2");
  EXPECT_EQ((*steps)[1].frame, "frame 3");
  ASSERT_TRUE((*store)->SaveSnapshot("s-1", 2, "snapshot 2").ok());
  steps = (*store)->LoadStepsAfter("s-1", 0);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 3u);
  EXPECT_EQ((*steps)[1].frame, "");
  EXPECT_EQ((*steps)[2].frame, "frame 3");
  // A closed session's frames go with its snapshot.
  ASSERT_TRUE((*store)->DropSnapshot("s-1").ok());
  steps = (*store)->LoadStepsAfter("s-1", 2);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 1u);
  EXPECT_EQ((*steps)[0].frame, "");
}

// Rows of `table` for session s-1, read through a connection of its own.
int RowsOf(const std::string& path, const std::string& table) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  const std::string sql = "SELECT count(*) FROM " + table + " WHERE session_id = 's-1'";
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK);
  EXPECT_EQ(sqlite3_step(st), SQLITE_ROW);
  const int n = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

// Bytes of every value, zeros included, `size` long.
std::string Noise(std::size_t size, unsigned seed) {
  std::string out(size, '\0');
  for (std::size_t i = 0; i < size; ++i) {
    seed = seed * 1103515245u + 12345u;
    out[i] = static_cast<char>(seed >> 23);
  }
  return out;
}

TEST(SqliteSessionStoreTest, ALargeSnapshotIsStoredInPartsAndComesBackWhole) {
  const std::string path = TempStore("store-parts.db");
  auto store = SqliteSessionStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status();
  StoredSession row;
  row.id = "s-1";
  ASSERT_TRUE((*store)->CreateSession(row).ok());
  StoredStep step;
  step.redo = "record";
  for (std::uint64_t seq = 1; seq <= 4; ++seq) {
    ASSERT_TRUE((*store)->SaveFrame("s-1", seq, "frame " + std::to_string(seq)).ok());
    step.sequence = seq;
    ASSERT_TRUE((*store)->CommitStep(row, step, std::nullopt).ok());
  }
  const std::string first = Noise(1'100'000, 1);  // five parts of 256 KiB
  const absl::Status saved = (*store)->SaveSnapshot("s-1", 2, first);
  ASSERT_TRUE(saved.ok()) << saved;
  auto loaded = (*store)->LoadSnapshot("s-1");
  ASSERT_TRUE(loaded.ok() && loaded->has_value()) << loaded.status();
  EXPECT_EQ((*loaded)->sequence, 2u);
  EXPECT_TRUE((*loaded)->bytes == first);
  EXPECT_EQ(RowsOf(path, "snapshot_parts"), 5);
  // What it covers is gone, the rest stays.
  auto steps = (*store)->LoadStepsAfter("s-1", 0);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 4u);
  EXPECT_EQ((*steps)[1].frame, "");
  EXPECT_TRUE((*steps)[1].redo.empty());
  EXPECT_EQ((*steps)[2].frame, "frame 3");
  EXPECT_EQ((*steps)[2].redo, "record");

  // A newer one replaces it and takes its parts away; a late older one changes nothing and
  // leaves nothing behind.
  const std::string second = Noise(600'000, 2);
  ASSERT_TRUE((*store)->SaveSnapshot("s-1", 3, second).ok());
  const absl::Status late = (*store)->SaveSnapshot("s-1", 2, first);
  ASSERT_TRUE(late.ok()) << late;
  loaded = (*store)->LoadSnapshot("s-1");
  ASSERT_TRUE(loaded.ok() && loaded->has_value());
  EXPECT_EQ((*loaded)->sequence, 3u);
  EXPECT_TRUE((*loaded)->bytes == second);
  EXPECT_EQ(RowsOf(path, "snapshot_parts"), 3);
  EXPECT_EQ(RowsOf(path, "step_frames"), 1);  // step 4's

  // Parts of a write that stopped half-way (a crash) are not read.
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db,
                           "INSERT INTO snapshot_parts VALUES ('s-1', 4, 0, x'00');"
                           "DELETE FROM snapshot_parts WHERE sequence = 3 AND part = 1;",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  // One missing from the stored snapshot is a loss, said so.
  EXPECT_EQ((*store)->LoadSnapshot("s-1").status().code(), absl::StatusCode::kDataLoss);
  // A step committed with its snapshot replaces a snapshot in parts, and takes those away.
  step.sequence = 4;
  ASSERT_TRUE((*store)->CommitStep(row, step, std::string("snapshot 4")).ok());
  loaded = (*store)->LoadSnapshot("s-1");
  ASSERT_TRUE(loaded.ok() && loaded->has_value());
  EXPECT_EQ((*loaded)->bytes, "snapshot 4");
  EXPECT_EQ(RowsOf(path, "snapshot_parts"), 1);  // the half-written one at step 4
  ASSERT_TRUE((*store)->DropSnapshot("s-1").ok());
  EXPECT_FALSE((*store)->LoadSnapshot("s-1")->has_value());
  EXPECT_EQ(RowsOf(path, "snapshot_parts"), 0);
  EXPECT_EQ(RowsOf(path, "step_frames"), 0);
}

TEST(SqliteSessionStoreTest, AStoreWithoutRedoColumnsIsMigrated) {
  const std::string path = TempStore("store-old.db");
  {
    // The schema before redo records, with one session after two steps.
    auto store = SqliteSessionStore::Open(path);
    ASSERT_TRUE(store.ok());
  }
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    const char* sql =
        "DROP TABLE steps; DROP TABLE snapshots;"
        "CREATE TABLE steps (session_id TEXT NOT NULL, sequence INTEGER NOT NULL, "
        "completed_at REAL NOT NULL, observation TEXT NOT NULL, action TEXT NOT NULL, "
        "reward REAL NOT NULL, planning_seconds REAL NOT NULL, queue_seconds REAL NOT NULL, "
        "reply BLOB NOT NULL, PRIMARY KEY (session_id, sequence));"
        "CREATE TABLE snapshots (session_id TEXT PRIMARY KEY, bytes BLOB NOT NULL);"
        "INSERT INTO steps VALUES ('s-1', 1, 0, '', 'a', 0, 0, 0, x'01');"
        "INSERT INTO steps VALUES ('s-1', 2, 0, '', 'b', 0, 0, 0, x'02');"
        "INSERT INTO snapshots VALUES ('s-1', x'0203');";
    ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  auto store = SqliteSessionStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status();
  auto snapshot = (*store)->LoadSnapshot("s-1");
  ASSERT_TRUE(snapshot.ok() && snapshot->has_value());
  EXPECT_EQ((*snapshot)->sequence, 2u);  // it was taken after the last step
  EXPECT_TRUE((*store)->LoadStepsAfter("s-1", 2)->empty());
  auto last = (*store)->LoadLastStep("s-1");
  ASSERT_TRUE(last.ok() && last->has_value());
  EXPECT_EQ((*last)->action, "b");
  EXPECT_TRUE((*last)->redo.empty());
}

// Two servers on one store would both answer the same sequence numbers.
TEST(SqliteSessionStoreTest, AStoreHeldByAnotherOpenIsRefusedUntilItCloses) {
  const std::string path = TempStore("store-held.db");
  auto first = SqliteSessionStore::Open(path);
  ASSERT_TRUE(first.ok()) << first.status();
  auto second = SqliteSessionStore::Open(path);
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(second.status().message())
                .find("in use by another ferretd (pid " + std::to_string(::getpid()) + ")"),
            std::string::npos)
      << second.status();
  first->reset();
  auto third = SqliteSessionStore::Open(path);
  EXPECT_TRUE(third.ok()) << third.status();
}

TEST(SqliteSessionStoreTest, UnopenableFileIsUnavailable) {
  auto store = SqliteSessionStore::Open("/nonexistent-dir/ferret.db");
  EXPECT_EQ(store.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(std::string(store.status().message()).find("cannot open store"), std::string::npos);
}

}  // namespace
}  // namespace ferret::server
