// ParseIsoTime (client/iso_time.h): the forms `cdkf runs --since` accepts, normalized to the UTC
// time stamps the stores write, and what it refuses; and --since through the real binaries.
#include "iso_time.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

TEST(IsoTimeTest, DatesAndTimesBecomeUtcStamps) {
  const std::pair<const char*, const char*> cases[] = {
      {"2026-12-20", "2026-12-20T00:00:00.000Z"},
      {"2026-12-20T14:30", "2026-12-20T14:30:00.000Z"},
      {"2026-12-20 14:30:05", "2026-12-20T14:30:05.000Z"},
      {"2026-12-20T14:30:05.5Z", "2026-12-20T14:30:05.500Z"},
      {"2026-12-20T14:30:05.123456Z", "2026-12-20T14:30:05.123Z"},
      {"2026-12-20T14:30:00+01:00", "2026-12-20T13:30:00.000Z"},
      {"2026-12-20T00:30:00+0100", "2026-12-19T23:30:00.000Z"},
      {"2026-12-31T23:30:00-01:00", "2027-01-01T00:30:00.000Z"},
      {"2024-02-29", "2024-02-29T00:00:00.000Z"},
  };
  for (const auto& [text, want] : cases) {
    Result<std::string> got = ParseIsoTime(text);
    ASSERT_TRUE(got.ok()) << text << ": " << got.status().ToString();
    EXPECT_EQ(*got, want) << text;
  }
}

TEST(IsoTimeTest, AnythingElseIsRefusedNamingTheText) {
  for (const char* text :
       {"yesterday", "", "2026-12", "2026/12/20", "20261220", "2026-12-20T", "2026-12-20T14",
        "2026-12-20T14:30:00+1", "2026-12-20T14:30 UTC", "2026-12-20x"}) {
    Result<std::string> got = ParseIsoTime(text);
    ASSERT_FALSE(got.ok()) << text;
    EXPECT_NE(got.status().message().find(std::string("'") + text + "'"), std::string::npos)
        << got.status().ToString();
  }
  for (const char* text :
       {"2026-02-29", "2026-13-01", "2026-04-31", "2026-12-20T24:00", "2026-12-20T12:60"}) {
    EXPECT_FALSE(ParseIsoTime(text).ok()) << text;
  }
}

TEST(IsoTimeTest, RunsSinceKeepsTheRunsCreatedFromThatTime) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-since-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  std::unique_ptr<Session> client = testing::TestSession(partition);
  ASSERT_NE(client, nullptr);
  ASSERT_TRUE(client->Ask(protocol::BeginRunRequest{"since", "cdkf", "", "", "3d"}).ok());
  auto count = [&](const std::string& since) {
    std::string out;
    EXPECT_EQ(support::Shell(testing::BinPath("cdkf") + " runs --json --partition " + partition +
                                 " --since " + since + " 2>/dev/null",
                             &out),
              0)
        << since << ": " << out;
    const nlohmann::json listing = nlohmann::json::parse(out, nullptr, false);
    const nlohmann::json runs = listing.is_object() ? listing["runs"] : listing;
    return runs.is_array() ? static_cast<int>(runs.size()) : -1;
  };
  EXPECT_EQ(count("2000-01-01"), 1);
  EXPECT_EQ(count("2000-01-01T00:00:00+05:00"), 1);
  EXPECT_EQ(count("2999-01-01"), 0);
}

}  // namespace
}  // namespace cdkf::client
