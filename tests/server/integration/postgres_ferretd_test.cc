// ferretd on a PostgreSQL store: a robot's episode survives the server being killed (the new
// process restores the session from the shared store and the episode takes the same actions
// as an uninterrupted one), and a second ferretd on the same store is refused.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "client/sim/remote_episode.h"
#include "tests/server/integration/ferretd_process.h"
#include "tests/server/integration/rpc_helpers.h"
#include "tests/server/store/temp_postgres.h"

namespace ferret::testing {
namespace {

using client::RemoteEpisode;

TEST(PostgresFerretdTest, AKilledServersSessionContinuesFromTheSharedStore) {
  auto pg = TempPostgres::Start();
  ASSERT_TRUE(pg.ok()) << pg.status();
  const sim::Scene scene = LoadScene("table_4");
  std::vector<std::string> expected;
  {
    FerretdProcess uninterrupted;
    ASSERT_TRUE(uninterrupted.Start()) << uninterrupted.log();
    auto stub = uninterrupted.Stub();
    auto e = RemoteEpisode::Start(stub.get(), scene, Deterministic(5));
    ASSERT_TRUE(e.ok()) << e.status();
    ASSERT_TRUE((*e)->Run().ok());
    expected = (*e)->result().actions;
  }
  ASSERT_GE(expected.size(), 3u);

  FerretdProcess server;
  server.set_store((*pg)->url());
  ASSERT_TRUE(server.Start()) << server.log();
  EXPECT_NE(server.log().find("store postgresql://ferret@127.0.0.1:"), std::string::npos)
      << server.log();
  auto stub = server.Stub();
  auto e = RemoteEpisode::Start(stub.get(), scene, Deterministic(5));
  ASSERT_TRUE(e.ok()) << e.status();
  for (int i = 0; i < 2; ++i) ASSERT_TRUE((*e)->Advance().ok());

  // While it runs, a second server on the same store would answer the same sessions.
  FerretdProcess second;
  second.set_store((*pg)->url());
  EXPECT_FALSE(second.Start());
  EXPECT_NE(second.log().find("in use by another ferretd"), std::string::npos) << second.log();

  server.Kill();
  ASSERT_TRUE(server.Start()) << server.log();
  EXPECT_NE(server.log().find("1 sessions restored"), std::string::npos) << server.log();
  auto stub2 = server.Stub();
  ASSERT_TRUE((*e)->Reconnect(stub2.get()).ok());
  ASSERT_TRUE((*e)->Run().ok());
  EXPECT_EQ((*e)->result().actions, expected);
  const v1::Session s = GetSession(*stub2, (*e)->result().session_id);
  EXPECT_EQ(s.steps(), expected.size());
  EXPECT_EQ(s.state(), v1::SESSION_STATE_DONE);
}

}  // namespace
}  // namespace ferret::testing
