// cdkf-server's configuration: one table for the command line and the --config file, every
// option reachable from both, the command line winning, and errors that name the file and key.
#include "cdkf/server/server_config.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace cdkf::server {
namespace {

TEST(ServerConfigTest, EveryOptionHasAFlagAKeyAndAField) {
  ServerConfig c;
  const std::vector<ServerOption> options = ServerOptions(&c);
  EXPECT_EQ(options.size(), 29u);
  std::set<std::string> flags, keys;
  for (const ServerOption& o : options) {
    flags.insert(o.flag);
    keys.insert(o.key);
    // The key is the flag without its dashes, with '_' for '-' (abandon_after for
    // --abandon-after).
    std::string k = std::string(o.flag).substr(2);
    for (char& ch : k) ch = ch == '-' ? '_' : ch;
    EXPECT_EQ(k, o.key);
  }
  EXPECT_EQ(flags.size(), options.size());
  EXPECT_EQ(keys.size(), options.size());
}

TEST(ServerConfigTest, AFileSetsEveryOptionAndTheCommandLineWins) {
  ServerConfig c;
  const std::string doc = R"({"db": "lab.sqlite", "dds_config": "lab.xml", "domain": 3,
      "partition": "lab", "workers": 4, "abandon_after": 60, "max_agents": 8, "max_boxes": 500,
      "max_batch_frames": 64, "max_runs": 10, "checkpoint_ms": 250, "max_db_mb": 1024,
      "max_runs_per_client": 3, "max_gt_boxes": 200, "max_run_frames": 5000,
      "client_partitions": true, "private_runs": true, "max_run_boxes": 7000,
      "max_eval_seconds": 30, "first_batch_within": 20, "evict_idle_after": 5,
      "begins_per_minute": 120, "begin_burst": 4, "heavy_batch_cost": 1000,
      "heavy_eval_cost": 2000})";
  ASSERT_TRUE(ApplyServerConfig(doc, "lab.json", {"--workers"}, &c).ok());
  EXPECT_EQ(c.db, "lab.sqlite");
  EXPECT_EQ(c.dds_config, "lab.xml");
  EXPECT_EQ(c.domain, 3);
  EXPECT_EQ(c.partition, "lab");
  EXPECT_EQ(c.workers, 2);  // given on the command line: the file's 4 is ignored
  EXPECT_EQ(c.abandon_after_s, 60);
  EXPECT_EQ(c.checkpoint_ms, 250);
  EXPECT_EQ(c.max_db_mb, 1024);
  EXPECT_TRUE(c.client_partitions);
  EXPECT_TRUE(c.private_runs);
  EXPECT_TRUE(CheckServerConfig(c).ok());
  const ServiceLimits l = c.Limits();
  EXPECT_EQ(l.max_agents_per_frame, 8);
  EXPECT_EQ(l.max_boxes_per_frame, 500);
  EXPECT_EQ(l.max_frames_per_batch, 64);
  EXPECT_EQ(l.max_runs_in_flight, 10);
  EXPECT_EQ(l.max_runs_per_client, 3);
  EXPECT_EQ(l.max_gt_boxes_per_frame, 200);
  EXPECT_EQ(l.max_frames_per_run, 5000);
  EXPECT_EQ(l.max_boxes_per_run, 7000);
  EXPECT_EQ(l.max_evaluation_time, std::chrono::seconds(30));
  EXPECT_EQ(l.first_batch_within, std::chrono::seconds(20));
  EXPECT_EQ(l.evictable_idle, std::chrono::seconds(5));
  EXPECT_EQ(l.begins_per_minute, 120);
  EXPECT_EQ(l.begin_burst, 4);
  EXPECT_EQ(c.heavy_batch_cost, 1000);
  EXPECT_EQ(c.heavy_eval_cost, 2000);
}

TEST(ServerConfigTest, BadDocumentsNameTheFileAndTheKey) {
  auto error_of = [](const std::string& doc) {
    ServerConfig c;
    const Status st = ApplyServerConfig(doc, "s.json", {}, &c);
    EXPECT_FALSE(st.ok()) << doc;
    return st.message();
  };
  EXPECT_NE(error_of(R"({"databse": "x"})").find("s.json: unknown key 'databse' (db, "),
            std::string::npos);
  EXPECT_NE(error_of(R"({"workers": 0})").find("s.json: workers: must be in [1, 64], got 0"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"workers": "two"})").find("s.json: workers: must be an integer"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"db": 5})").find("s.json: db: must be a string"), std::string::npos);
  EXPECT_NE(error_of(R"({"private_runs": 1})").find("s.json: private_runs: must be true or false"),
            std::string::npos);
  EXPECT_NE(error_of("[1]").find("s.json: must be a JSON object"), std::string::npos);
  EXPECT_NE(error_of("{").find("s.json: not valid JSON"), std::string::npos);
  ServerConfig c;
  EXPECT_EQ(ApplyServerConfigFile("/no/such/server.json", {}, &c).code(), Status::Code::kNotFound);
  c.private_runs = true;  // without client partitions
  EXPECT_NE(CheckServerConfig(c).message().find("--private-runs needs --client-partitions"),
            std::string::npos);
}

}  // namespace
}  // namespace cdkf::server
