// Several cdkf-servers on one PostgreSQL database (--store ... --shared, issue 19), the real
// processes on loopback: clients submit at once, the server holding one of the runs is killed
// with SIGKILL mid-run, and every run completes on the servers left, each acknowledged frame stored
// once and every evaluation equal to the same data's uninterrupted run on a SQLite server.
// A private PostgreSQL (tests/storage/postgres_instance.h); skipped with a message without the
// postgresql package or without libpq.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "server_process.h"
#include "storage/postgres_instance.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

constexpr int kClients = 4;

std::string SubmitCommand(const std::string& data, const std::string& partition,
                          const std::string& name, const std::string& out) {
  return testing::BinPath("cdkf") + " submit --det ego=" + data + "/detection/ego --det 1=" +
         data + "/detection/1 --labels " + data + "/label --seqmap " + data +
         "/seqmap.txt --preset ab3dmot --batch 4 --window 1 --json --timeout 1500 --name " +
         name + " --partition " + partition + " >" + out + ".out 2>" + out + ".err";
}

TEST(SharedServersTest, RunsOfAKilledServerCompleteOnTheOthersAsIfUninterrupted) {
#ifndef CDKF_HAVE_POSTGRES
  GTEST_SKIP() << "built without libpq (apt-get install libpq-dev): shared servers test skipped";
#else
  std::string why;
  testing::PostgresInstance* pg = testing::PostgresInstance::Get(&why);
  if (pg == nullptr) GTEST_SKIP() << why << ": shared servers test skipped";
  const std::string uri = pg->NewDatabase(&why);
  ASSERT_FALSE(uri.empty()) << why;
  testing::TempDir tmp;
  const std::string data = tmp.File("scenes");
  std::string out;
  ASSERT_EQ(testing::RunBinary("simulate --out " + data +
                                   " --sequences 2 --frames 300 --agents 2 --seed 3",
                               &out),
            0)
      << out;
  const std::string pid = std::to_string(::getpid());
  const std::string partition = "cdkf-shared-" + pid;

  // The reference: the same data, uninterrupted, on SQLite.
  json reference;
  {
    testing::ServerProcess sqlite(tmp.File("ref.sqlite"), partition + "-ref");
    const std::string ref = tmp.File("ref");
    ASSERT_EQ(std::system(SubmitCommand(data, partition + "-ref", "reference", ref).c_str()), 0);
    std::string text;
    ASSERT_EQ(support::Shell("cat " + ref + ".out", &text), 0);
    reference = json::parse(text)["evaluation"];
  }

  std::vector<std::unique_ptr<testing::ServerProcess>> servers;
  for (int i = 0; i < 3; ++i) {
    servers.push_back(std::make_unique<testing::ServerProcess>(
        tmp.File("unused" + std::to_string(i) + ".sqlite"), partition,
        std::vector<std::string>{"--store", uri, "--shared", "--lease-seconds", "2", "--workers",
                                 "1"},
        tmp.File("server" + std::to_string(i) + ".log")));
  }
  ASSERT_EQ(testing::RunBinary("status --timeout 10000 --partition " + partition, &out), 0) << out;
  // Each server refreshes its list of live servers once a second from discovery; until the three
  // lists agree a request can be picked by none of them (a known gap: the client's retries cover
  // it only while the lists converge within its timeout). Let them agree before the clients start.
  std::this_thread::sleep_for(std::chrono::seconds(3));
  std::vector<std::thread> clients;
  std::vector<int> codes(kClients, -1);
  for (int c = 0; c < kClients; ++c) {
    clients.emplace_back([&, c] {
      codes[c] = std::system(SubmitCommand(data, partition, "client" + std::to_string(c),
                                           tmp.File("client" + std::to_string(c)))
                                 .c_str());
    });
  }
  // Once every run has begun, kill the server that holds a run in progress, mid-run (the database
  // says which: runs.server is "<host>:<pid>:<n>"). A run that has already ended is no test of
  // failover: under load a client can finish before the others have begun.
  pid_t holder = 0;
  for (int i = 0; i < 400 && holder == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
    std::string row;
    if (support::Shell("psql '" + uri + "' -At -c \"SELECT count(*), min(server) FILTER (WHERE "
                                        "status = 'running' AND frames > 0) FROM runs\" 2>&1",
                       &row) != 0) {
      continue;
    }
    const size_t bar = row.find('|');
    if (bar == std::string::npos || std::atoi(row.c_str()) < kClients) continue;
    const std::string server = row.substr(bar + 1);
    const size_t a = server.find(':'), b = server.find(':', a + 1);
    if (a != std::string::npos && b != std::string::npos) {
      holder = static_cast<pid_t>(std::atoi(server.substr(a + 1, b - a - 1).c_str()));
    }
  }
  ASSERT_GT(holder, 0) << "no run in progress with frames on a server";
  bool killed = false;
  for (auto& s : servers) {
    if (s->pid() == holder) {
      ::kill(holder, SIGKILL);
      killed = true;
    }
  }
  ASSERT_TRUE(killed) << "the run's server " << holder << " is not one of ours";
  for (std::thread& t : clients) t.join();

  int failovers = 0;
  for (int c = 0; c < kClients; ++c) {
    const std::string base = tmp.File("client" + std::to_string(c));
    std::string text, err;
    ASSERT_EQ(support::Shell("cat " + base + ".out", &text), 0);
    ASSERT_EQ(support::Shell("cat " + base + ".err", &err), 0);
    EXPECT_EQ(codes[c], 0) << "client " << c << ": " << err;
    if (err.find("continues after") != std::string::npos) ++failovers;
    const json result = json::parse(text, nullptr, false);
    ASSERT_TRUE(result.is_object()) << text << err;
    EXPECT_EQ(result["frames"], 600) << "client " << c;
    EXPECT_EQ(result["evaluation"]["overall"], reference["overall"]) << "client " << c << err;
  }
  EXPECT_GE(failovers, 1) << "no client continued on another server";
  // Every frame stored once: the database holds each run's 600 frames exactly.
  std::string counts;
  ASSERT_EQ(support::Shell("psql '" + uri + "' -At -c \"SELECT count(*) FROM frames\"", &counts),
            0);
  EXPECT_EQ(std::atoi(counts.c_str()), 600 * kClients) << counts;
  for (auto& s : servers) {
    if (s->pid() != holder) EXPECT_EQ(s->Stop(), 0);
  }
#endif
}

}  // namespace
}  // namespace cdkf::client
