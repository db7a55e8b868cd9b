// The PostgreSQL store against a throw-away server (temp_postgres.h): the SessionStore contract
// as the SQLite store's tests check it, one holder at a time, a server that goes away, and
// replicas sharing it.
#include "server/store/postgres_session_store.h"

#include <unistd.h>

#include <string>

#include <gtest/gtest.h>
#include <pqxx/pqxx>

#include "server/store/open_store.h"
#include "tests/server/store/temp_postgres.h"

namespace ferret::server {
namespace {

class PostgresSessionStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto pg = testing::TempPostgres::Start();
    ASSERT_TRUE(pg.ok()) << pg.status();
    pg_ = *std::move(pg);
    auto store = PostgresSessionStore::Open(pg_->url());
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }

  std::unique_ptr<testing::TempPostgres> pg_;
  std::unique_ptr<PostgresSessionStore> store_;
};

TEST_F(PostgresSessionStoreTest, SessionsStepsSnapshotsAndFramesRoundTrip) {
  StoredSession row;
  row.id = "s-1";
  row.owner = "robot-7";
  row.request_id = "r-1";
  row.config = std::string(
      "\x00\x01"
      "config"
      "\xff",
      9);                            // serialized protos hold any byte
  row.seed = 0xfedcba9876543210ull;  // above 2^63
  row.state = 3;
  row.created_at = 12.5;
  row.next_action_id = 4;
  row.pending_override = std::string("\x08\x00", 2);
  ASSERT_TRUE(store_->CreateSession(row).ok());
  EXPECT_EQ(store_->CreateSession(row).code(), absl::StatusCode::kAlreadyExists);
  auto rows = store_->LoadSessions();
  ASSERT_TRUE(rows.ok()) << rows.status();
  ASSERT_EQ(rows->size(), 1u);
  const StoredSession& back = rows->front();
  EXPECT_EQ(back.owner, "robot-7");
  EXPECT_EQ(back.config, row.config);
  EXPECT_EQ(back.seed, row.seed);
  EXPECT_EQ(back.pending_override, row.pending_override);
  EXPECT_DOUBLE_EQ(back.created_at, 12.5);

  // Step 1 with its snapshot; steps 2 and 3 with redo records, 3's frame stored apart first.
  StoredStep step;
  step.sequence = 1;
  step.reply = std::string("reply\x00 1", 8);
  ASSERT_TRUE(store_->CommitStep(row, step, "snapshot 1").ok());
  step.sequence = 2;
  EXPECT_EQ(store_->CommitStep(row, step, std::nullopt).code(), absl::StatusCode::kInvalidArgument);
  step.redo = "redo 2";
  ASSERT_TRUE(store_->CommitStep(row, step, std::nullopt).ok());
  ASSERT_TRUE(store_->SaveFrame("s-1", 3, "frame 3").ok());
  step.sequence = 3;
  step.redo = "redo 3";
  ASSERT_TRUE(store_->CommitStep(row, step, std::nullopt).ok());
  StoredStep complete;
  complete.sequence = 3;
  complete.action = "move_head 1";
  complete.reply = "reply 3";
  ASSERT_TRUE(store_->CommitStep(row, complete, std::nullopt).ok());

  auto snapshot = store_->LoadSnapshot("s-1");
  ASSERT_TRUE(snapshot.ok() && snapshot->has_value());
  EXPECT_EQ((*snapshot)->sequence, 1u);
  EXPECT_EQ((*snapshot)->bytes, "snapshot 1");
  auto after = store_->LoadStepsAfter("s-1", 1);
  ASSERT_TRUE(after.ok()) << after.status();
  ASSERT_EQ(after->size(), 2u);
  EXPECT_EQ((*after)[0].redo, "redo 2");
  EXPECT_EQ((*after)[0].frame, "");
  EXPECT_EQ((*after)[1].redo, "redo 3");
  EXPECT_EQ((*after)[1].frame, "frame 3");
  EXPECT_EQ((*after)[1].action, "move_head 1");
  auto last = store_->LoadLastStep("s-1");
  ASSERT_TRUE(last.ok() && last->has_value());
  EXPECT_EQ((*last)->reply, "reply 3");

  // A newer snapshot replaces the stored one and drops what it covers; an older one does not.
  ASSERT_TRUE(store_->SaveSnapshot("s-1", 3, "snapshot 3").ok());
  ASSERT_TRUE(store_->SaveSnapshot("s-1", 2, "snapshot 2, late").ok());
  EXPECT_EQ((*store_->LoadSnapshot("s-1"))->bytes, "snapshot 3");
  auto all = store_->LoadStepsAfter("s-1", 0);
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 3u);
  for (const StoredStep& s : *all) {
    EXPECT_TRUE(s.redo.empty()) << s.sequence;
    EXPECT_TRUE(s.frame.empty()) << s.sequence;
  }
  EXPECT_EQ((*all)[0].reply, std::string("reply\x00 1", 8));
  // A row written after creation keeps the stored configuration, whatever it carries.
  row.state = 5;
  row.config.clear();
  ASSERT_TRUE(store_->UpdateSession(row).ok());
  EXPECT_EQ((*store_->LoadSessions())[0].state, 5);
  EXPECT_EQ((*store_->LoadSessions())[0].config, back.config);
  ASSERT_TRUE(store_->DropSnapshot("s-1").ok());
  EXPECT_FALSE(store_->LoadSnapshot("s-1")->has_value());
}

// A store written when `restoring` was a flag (BOOLEAN) opens with it as a count of unfinished
// restores: a set flag is one.
TEST_F(PostgresSessionStoreTest, AStoreWithTheOldRestoringFlagOpensWithItAsACount) {
  StoredSession row;
  row.id = "s-old";
  row.config = "config";
  ASSERT_TRUE(store_->CreateSession(row).ok());
  store_.reset();
  {
    pqxx::connection c(pg_->url());
    pqxx::work w(c);
    w.exec(
        "ALTER TABLE sessions ALTER COLUMN restoring DROP DEFAULT;"
        "ALTER TABLE sessions ALTER COLUMN restoring TYPE BOOLEAN USING (restoring <> 0);"
        "ALTER TABLE sessions ALTER COLUMN restoring SET DEFAULT FALSE;"
        "UPDATE sessions SET restoring = TRUE;");
    w.commit();
  }
  auto store = PostgresSessionStore::Open(pg_->url());
  ASSERT_TRUE(store.ok()) << store.status();
  store_ = *std::move(store);
  auto rows = store_->LoadSessions();
  ASSERT_TRUE(rows.ok()) << rows.status();
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ(rows->front().restore_attempts, 1u);
  row.restore_attempts = 2;
  ASSERT_TRUE(store_->UpdateSession(row).ok());
  EXPECT_EQ((*store_->LoadSessions())[0].restore_attempts, 2u);
}

// Two servers on one store would both answer the same sequence numbers.
TEST_F(PostgresSessionStoreTest, AStoreHeldByAnotherFerretdIsRefusedUntilItCloses) {
  auto second = PostgresSessionStore::Open(pg_->url());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition) << second.status();
  // It names the holder (this process), so that its operator knows which one to stop.
  EXPECT_NE(std::string(second.status().message())
                .find("in use by another ferretd (ferretd pid " + std::to_string(::getpid())),
            std::string::npos)
      << second.status();
  store_.reset();
  auto third = PostgresSessionStore::Open(pg_->url());
  EXPECT_TRUE(third.ok()) << third.status();
}

// A server that goes away: calls fail with UNAVAILABLE (nothing changed, resend), never crash;
// the store's lock went with its connection, so the store does not write again, and a ferretd
// started after the server is back opens it.
TEST_F(PostgresSessionStoreTest, ALostServerIsUnavailableAndTheStoreOpensAgainAfterIt) {
  StoredSession row;
  row.id = "s-1";
  ASSERT_TRUE(store_->CreateSession(row).ok());
  ASSERT_TRUE(pg_->Stop().ok());
  StoredStep step;
  step.sequence = 1;
  step.redo = "redo 1";
  EXPECT_EQ(store_->CommitStep(row, step, std::nullopt).code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(store_->LoadSessions().status().code(), absl::StatusCode::kUnavailable);
  ASSERT_TRUE(pg_->Restart().ok());
  EXPECT_EQ(store_->CommitStep(row, step, std::nullopt).code(), absl::StatusCode::kUnavailable);
  store_.reset();
  auto reopened = PostgresSessionStore::Open(pg_->url());
  ASSERT_TRUE(reopened.ok()) << reopened.status();
  auto rows = (*reopened)->LoadSessions();
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_TRUE((*reopened)->LoadStepsAfter("s-1", 0)->empty());
}

// Replicas on one store (no single holder): each session held by one of them, taken over
// only when its holder is gone or its lease ran out, and a holder that lost it never writes.
class PostgresReplicaTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto pg = testing::TempPostgres::Start();
    ASSERT_TRUE(pg.ok()) << pg.status();
    pg_ = *std::move(pg);
  }
  std::unique_ptr<PostgresSessionStore> Replica(const std::string& id, double lease) {
    auto store = PostgresSessionStore::Open(pg_->url(), 2, {id, lease});
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? *std::move(store) : nullptr;
  }
  static StoredStep Step(std::uint64_t sequence) {
    StoredStep step;
    step.sequence = sequence;
    step.action = "move_base " + std::to_string(sequence);
    step.redo = "redo " + std::to_string(sequence);
    return step;
  }

  std::unique_ptr<testing::TempPostgres> pg_;
};

TEST_F(PostgresReplicaTest, ASessionIsTakenOverOnlyWhenItsHolderIsGone) {
  auto a = Replica("a", 1.0);
  auto b = Replica("b", 1.0);
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(a->shared());
  StoredSession row;
  row.id = "s-1";
  row.owner = "robot-7";
  ASSERT_TRUE(a->CreateSession(row).ok());
  EXPECT_TRUE(a->Holds("s-1"));
  EXPECT_FALSE(b->Holds("s-1"));
  EXPECT_EQ(b->Acquire("s-2").status().code(), absl::StatusCode::kNotFound);
  // In use on a for three leases: renewed, never free for b.
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(a->Holds("s-1"));
    usleep(100'000);
  }
  auto refused = b->Acquire("s-1");
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kUnavailable) << refused.status();
  EXPECT_NE(std::string(refused.status().message()).find("held by replica 'a'"), std::string::npos)
      << refused.status();
  ASSERT_TRUE(a->CommitStep(row, Step(1), std::nullopt).ok());

  // a's process ends (its connections close): b takes the session at once, lease or not.
  a.reset();
  auto taken = b->Acquire("s-1");
  ASSERT_TRUE(taken.ok()) << taken.status();
  EXPECT_EQ(taken->owner, "robot-7");
  EXPECT_TRUE(b->Holds("s-1"));
  ASSERT_TRUE(b->CommitStep(row, Step(2), std::nullopt).ok());
  EXPECT_EQ(b->LoadStepsAfter("s-1", 0)->size(), 2u);

  // Released, it goes to the next replica that asks, at once.
  b->Release("s-1");
  EXPECT_FALSE(b->Holds("s-1"));
  auto c = Replica("c", 1.0);
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->Acquire("s-1").ok());
}

// A paused holder: alive (its lock held) but silent past its lease. Another
// replica takes the session over, and the old holder's next write is refused and changes
// nothing.
TEST_F(PostgresReplicaTest, AHolderThatLostItsSessionCanNeverCommitAgain) {
  auto a = Replica("a", 0.5);
  auto b = Replica("b", 0.5);
  ASSERT_TRUE(a && b);
  StoredSession row;
  row.id = "s-1";
  ASSERT_TRUE(a->CreateSession(row).ok());
  ASSERT_TRUE(a->CommitStep(row, Step(1), std::nullopt).ok());
  usleep(1'200'000);  // a does not touch the session: its lease runs out
  auto taken = b->Acquire("s-1");
  ASSERT_TRUE(taken.ok()) << taken.status();
  StoredStep late = Step(2);
  late.action = "from the paused replica";
  const absl::Status refused = a->CommitStep(row, late, std::nullopt);
  EXPECT_EQ(refused.code(), absl::StatusCode::kUnavailable) << refused;
  EXPECT_NE(std::string(refused.message()).find("no longer held by replica 'a'"), std::string::npos)
      << refused;
  EXPECT_FALSE(a->Holds("s-1"));
  EXPECT_EQ(a->SaveSnapshot("s-1", 1, "snapshot").code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(a->UpdateSession(row).code(), absl::StatusCode::kUnavailable);
  auto steps = b->LoadStepsAfter("s-1", 0);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 1u);
  ASSERT_TRUE(b->CommitStep(row, Step(2), std::nullopt).ok());
  EXPECT_EQ(b->LoadLastStep("s-1").value()->action, "move_base 2");
  EXPECT_FALSE(b->LoadSnapshot("s-1")->has_value());
}

TEST_F(PostgresReplicaTest, ReplicaIdsAreUniqueAndALoneFerretdStaysOffAStoreReplicasHold) {
  auto a = Replica("a", 5.0);
  ASSERT_TRUE(a);
  auto twin = PostgresSessionStore::Open(pg_->url(), 1, {"a", 5.0});
  EXPECT_EQ(twin.status().code(), absl::StatusCode::kFailedPrecondition) << twin.status();
  EXPECT_NE(std::string(twin.status().message()).find("replica id 'a'"), std::string::npos)
      << twin.status();
  StoredSession row;
  row.id = "s-1";
  ASSERT_TRUE(a->CreateSession(row).ok());
  auto alone = PostgresSessionStore::Open(pg_->url());
  EXPECT_EQ(alone.status().code(), absl::StatusCode::kFailedPrecondition) << alone.status();
  EXPECT_NE(std::string(alone.status().message()).find("shared by replicas"), std::string::npos)
      << alone.status();
  EXPECT_EQ(PostgresSessionStore::Open(pg_->url(), 1, {"b", 0.0}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(OpenStoreTest, AURIsPasswordIsNotShownAndPathsStaySQLite) {
  EXPECT_EQ(RedactedStore("postgresql://ferret:s3cret@db.local:5432/ferret"),
            "postgresql://ferret:***@db.local:5432/ferret");
  EXPECT_EQ(RedactedStore("postgres://ferret@db.local/ferret"),
            "postgres://ferret@db.local/ferret");
  EXPECT_EQ(RedactedStore("/var/lib/ferret/ferret.db"), "/var/lib/ferret/ferret.db");
  EXPECT_TRUE(IsPostgresStore("postgres://h/db"));
  EXPECT_FALSE(IsPostgresStore("postgresql.db"));
}

}  // namespace
}  // namespace ferret::server
