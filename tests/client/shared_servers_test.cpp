// Several cdkf-servers on one PostgreSQL database (--store ... --shared, issue 19), the real
// processes on loopback:
//   - 8 clients submit 32 sequences (4 each, two presets) at once to three servers; the server
//     holding one of the runs is killed with SIGKILL mid-run, and every run completes on the
//     servers left, each acknowledged frame stored once, every evaluation equal to the offline
//     `cdkf track` + `cdkf eval` of the same sequences;
//   - every request is answered by exactly one server, from the moment the servers are up (the
//     client addresses it: protocol::AddressTo), and a request naming a server that died is
//     answered after the client's retry by another;
//   - a run whose server died is aborted by another server once its lease has run out.
// A private PostgreSQL (tests/storage/postgres_instance.h); skipped with a message without the
// postgresql package or without libpq.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/protocol/announcement.h"
#include "cdkf/protocol/messages.h"
#include "cdkf/transport/dds.h"
#include "sample_submission.h"
#include "server_process.h"
#include "storage/postgres_instance.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;

constexpr int kClients = 8, kSequences = 32, kFrames = 150;
constexpr int kFramesPerClient = kSequences / kClients * kFrames;

std::string Slurp(const std::string& path) {
  std::string text;
  EXPECT_EQ(support::Shell("cat " + path, &text), 0) << path;
  return text;
}

// `psql -At -c SQL` on `uri`: its output, "" on failure.
std::string Sql(const std::string& uri, const std::string& sql) {
  std::string out;
  if (support::Shell("psql '" + uri + "' -At -c \"" + sql + "\" 2>&1", &out) != 0) return "";
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

// The pid of the server holding a run in progress with committed frames, once `runs` runs have
// begun (runs.server is "<host>:<pid>:<n>"); 0 if none within 10 s.
pid_t HolderOfARunInProgress(const std::string& uri, int runs) {
  for (int i = 0; i < 400; ++i) {
    std::this_thread::sleep_for(milliseconds(25));
    const std::string row = Sql(uri,
                                "SELECT count(*), min(server) FILTER (WHERE status = 'running' "
                                "AND frames > 0) FROM runs");
    const size_t bar = row.find('|');
    if (bar == std::string::npos || std::atoi(row.c_str()) < runs) continue;
    const std::string server = row.substr(bar + 1);
    const size_t a = server.find(':'), b = server.find(':', a + 1);
    if (a != std::string::npos && b != std::string::npos) {
      return static_cast<pid_t>(std::atoi(server.substr(a + 1, b - a - 1).c_str()));
    }
  }
  return 0;
}

// Three servers sharing the database `uri` in `partition`, with leases of 2 s.
std::vector<std::unique_ptr<testing::ServerProcess>> StartServers(const testing::TempDir& tmp,
                                                                  const std::string& uri,
                                                                  const std::string& partition) {
  std::vector<std::unique_ptr<testing::ServerProcess>> servers;
  for (int i = 0; i < 3; ++i) {
    servers.push_back(std::make_unique<testing::ServerProcess>(
        tmp.File("unused" + std::to_string(i) + ".sqlite"), partition,
        std::vector<std::string>{"--store", uri, "--shared", "--lease-seconds", "2", "--workers",
                                 "1"},
        tmp.File("server" + std::to_string(i) + ".log")));
  }
  return servers;
}

void Kill(std::vector<std::unique_ptr<testing::ServerProcess>>* servers, pid_t pid) {
  bool found = false;
  for (auto& s : *servers) {
    if (s->pid() == pid) {
      ::kill(pid, SIGKILL);
      found = true;
    }
  }
  ASSERT_TRUE(found) << "the run's server " << pid << " is not one of ours";
}

#ifdef CDKF_HAVE_POSTGRES
// A fresh database of the shared test instance, or skips the test.
#define CDKF_DATABASE_OR_SKIP(uri)                                      \
  std::string why;                                                      \
  testing::PostgresInstance* pg = testing::PostgresInstance::Get(&why); \
  if (pg == nullptr) {                                                  \
    GTEST_SKIP() << why << ": shared servers test skipped";             \
  }                                                                     \
  const std::string uri = pg->NewDatabase(&why);                        \
  ASSERT_FALSE(uri.empty()) << why
#endif

TEST(SharedServersTest, RunsOfAKilledServerCompleteOnTheOthersAsTrackedOffline) {
#ifndef CDKF_HAVE_POSTGRES
  GTEST_SKIP() << "built without libpq (apt-get install libpq-dev): shared servers test skipped";
#else
  CDKF_DATABASE_OR_SKIP(uri);
  testing::TempDir tmp;
  const std::string data = tmp.File("scenes");
  std::string out;
  ASSERT_EQ(
      testing::RunBinary("simulate --out " + data + " --sequences " + std::to_string(kSequences) +
                             " --frames " + std::to_string(kFrames) + " --agents 2 --seed 3",
                         &out),
      0)
      << out;
  // Client k submits sequences 4k .. 4k+3 with its own seqmap, presets alternating.
  std::vector<std::string> lines;
  {
    std::ifstream in(data + "/seqmap.txt");
    for (std::string l; std::getline(in, l);)
      if (!l.empty()) lines.push_back(l);
  }
  ASSERT_EQ(lines.size(), static_cast<size_t>(kSequences));
  auto preset = [](int k) { return std::string(k % 2 ? "cdkf" : "ab3dmot"); };
  auto seqmap = [&](int k) { return tmp.File("seqmap-" + std::to_string(k) + ".txt"); };
  const std::string det = " --det ego=" + data + "/detection/ego --det 1=" + data + "/detection/1";
  std::vector<json> offline(kClients);
  for (int k = 0; k < kClients; ++k) {
    {
      std::ofstream s(seqmap(k));
      for (int q = 0; q < kSequences / kClients; ++q) s << lines[k * 4 + q] << "\n";
    }
    const std::string results = tmp.File("offline-" + std::to_string(k));
    ASSERT_EQ(testing::RunBinary("track --preset " + preset(k) + " --seqmap " + seqmap(k) +
                                     " --out " + results + det,
                                 &out),
              0)
        << out;
    ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " eval --labels " + data +
                                 "/label --seqmap " + seqmap(k) + " --results " + results +
                                 " --protocol 3d --json 2>/dev/null",
                             &out),
              0)
        << out;
    offline[k] = json::parse(out)["metrics"];
  }

  const std::string partition = "cdkf-shared-" + std::to_string(::getpid());
  std::vector<std::unique_ptr<testing::ServerProcess>> servers = StartServers(tmp, uri, partition);
  ASSERT_EQ(testing::RunBinary("status --timeout 10000 --partition " + partition, &out), 0) << out;
  // No wait for the servers' lists of each other to agree: the clients address their requests.
  std::vector<std::thread> clients;
  std::vector<int> codes(kClients, -1);
  for (int k = 0; k < kClients; ++k) {
    clients.emplace_back([&, k] {
      const std::string base = tmp.File("client" + std::to_string(k));
      codes[k] = std::system((testing::BinPath("cdkf") + " submit" + det + " --labels " + data +
                              "/label --seqmap " + seqmap(k) + " --preset " + preset(k) +
                              " --batch 4 --window 1 --json --timeout 1500 --name client" +
                              std::to_string(k) + " --partition " + partition + " >" + base +
                              ".out 2>" + base + ".err")
                                 .c_str());
    });
  }
  // Once every run has begun, kill the server that holds a run in progress, mid-run. A run that
  // has already ended is no test of failover: under load a client can finish before the others
  // have begun.
  const pid_t holder = HolderOfARunInProgress(uri, kClients);
  if (holder == 0) {
    for (std::thread& t : clients) t.join();
    FAIL() << "no run in progress with frames on a server";
  }
  Kill(&servers, holder);
  for (std::thread& t : clients) t.join();

  int failovers = 0;
  for (int k = 0; k < kClients; ++k) {
    const std::string base = tmp.File("client" + std::to_string(k));
    const std::string text = Slurp(base + ".out"), err = Slurp(base + ".err");
    EXPECT_EQ(codes[k], 0) << "client " << k << ": " << err;
    if (err.find("continues after") != std::string::npos) ++failovers;
    const json result = json::parse(text, nullptr, false);
    ASSERT_TRUE(result.is_object()) << text << err;
    EXPECT_EQ(result["run"]["frames"], kFramesPerClient) << "client " << k;
    const json& served = result["evaluation"]["overall"]["3d"];
    for (const char* key : {"samota", "amota", "amotp", "mota", "motp", "ids", "frag", "tp", "fp",
                            "fn", "mt", "ml"}) {
      EXPECT_EQ(served[key], offline[k][key]) << "client " << k << " " << key << "\n" << err;
    }
  }
  EXPECT_GE(failovers, 1) << "no client continued on another server";
  // Every frame stored once: the eight complete runs hold their frames exactly, no frame twice.
  EXPECT_EQ(Sql(uri, "SELECT count(*) FROM runs WHERE status = 'complete'"),
            std::to_string(kClients));
  EXPECT_EQ(Sql(uri,
                "SELECT count(*), count(DISTINCT (run_id, sequence, frame)) FROM frames f "
                "JOIN runs r ON r.id = f.run_id WHERE r.status = 'complete'"),
            std::to_string(kClients * kFramesPerClient) + "|" +
                std::to_string(kClients * kFramesPerClient));
  for (auto& s : servers) {
    if (s->pid() != holder) EXPECT_EQ(s->Stop(), 0);
  }
#endif
}

TEST(SharedServersTest, EachRequestIsAnsweredByTheServerItNamesAndOnlyByIt) {
#ifndef CDKF_HAVE_POSTGRES
  GTEST_SKIP() << "built without libpq (apt-get install libpq-dev): shared servers test skipped";
#else
  CDKF_DATABASE_OR_SKIP(uri);
  testing::TempDir tmp;
  const std::string partition = "cdkf-address-" + std::to_string(::getpid());
  std::vector<std::unique_ptr<testing::ServerProcess>> servers = StartServers(tmp, uri, partition);

  transport::DdsConfig dds;
  dds.partition = partition;
  Result<transport::Participant> p = transport::Participant::Create(dds);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  Result<transport::Writer<transport::Request>> requests =
      transport::Writer<transport::Request>::Create(*p);
  Result<transport::Reader<transport::Reply>> replies =
      transport::Reader<transport::Reply>::Create(*p);
  ASSERT_TRUE(requests.ok() && replies.ok());
  ASSERT_TRUE(requests->WaitForReaders(3, std::chrono::seconds(10)).ok());
  ASSERT_TRUE(replies->WaitForWriters(3, std::chrono::seconds(10)).ok());
  // The servers' GUIDs from their announcements; they are shared ones.
  std::vector<std::string> guids;
  for (int i = 0; i < 100 && guids.size() < 3; ++i) {
    guids.clear();
    if (Result<std::vector<transport::Peer>> peers = p->Peers(); peers.ok()) {
      for (const protocol::ServerAnnouncement& a : protocol::ServersOf(*peers, partition)) {
        EXPECT_TRUE(a.shared);
        guids.push_back(a.participant);
      }
    }
    if (guids.size() < 3) std::this_thread::sleep_for(milliseconds(100));
  }
  ASSERT_EQ(guids.size(), 3u);

  // Right after the start, each kind of request addressed to each server: one answer each.
  int64_t id = 1;
  std::map<int64_t, int> answers;
  std::vector<transport::Request> sent;
  for (int round = 0; round < 4; ++round) {
    for (const std::string& to : guids) {
      for (transport::Request r :
           {protocol::EncodeRequest(protocol::StatusRequest{}),
            protocol::EncodeRequest(protocol::QueryRunsRequest{}),
            protocol::EncodeRequest(protocol::BeginRunRequest{"addressed", "ab3dmot", "", ""})}) {
        r.client_id = "addressing-test";
        r.request_id = id++;
        protocol::AddressTo(to, &r);
        ASSERT_EQ(protocol::AddresseeOf(r), to);
        ASSERT_TRUE(requests->Write(r).ok());
        answers[r.request_id] = 0;
      }
    }
  }
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (std::chrono::steady_clock::now() < until) {
    Result<transport::TakeResult<transport::Reply>> got = replies->Take(64, milliseconds(100));
    if (!got.ok()) continue;
    for (const transport::Reply& r : got->samples) {
      if (r.client_id != "addressing-test") continue;
      EXPECT_EQ(r.code, protocol::kOk) << r.message;
      ++answers[r.request_id];
    }
  }
  for (const auto& [request, n] : answers) EXPECT_EQ(n, 1) << "request " << request;
  // Each BeginRun made one run, held by the server it named: 4 per server.
  EXPECT_EQ(Sql(uri, "SELECT count(DISTINCT server) || ':' || count(*) FROM runs"), "3:12");
  EXPECT_EQ(Sql(uri, "SELECT max(n) FROM (SELECT count(*) AS n FROM runs GROUP BY server) c"), "4");

  // A client whose first pick died: the retry names another server and is answered.
  const pid_t dead = servers[0]->pid();
  ::kill(dead, SIGKILL);
  for (int i = 0; i < 10; ++i) {
    std::string out;
    EXPECT_EQ(testing::RunBinary("runs --json --timeout 1000 --partition " + partition, &out), 0)
        << out;
  }
  for (size_t i = 1; i < servers.size(); ++i) EXPECT_EQ(servers[i]->Stop(), 0);
#endif
}

TEST(SharedServersTest, ARunOfADeadServerIsAbortedByAnotherOnceItsLeaseRunsOut) {
#ifndef CDKF_HAVE_POSTGRES
  GTEST_SKIP() << "built without libpq (apt-get install libpq-dev): shared servers test skipped";
#else
  CDKF_DATABASE_OR_SKIP(uri);
  testing::TempDir tmp;
  const std::string partition = "cdkf-abort-" + std::to_string(::getpid());
  std::vector<std::unique_ptr<testing::ServerProcess>> servers = StartServers(tmp, uri, partition);
  std::string out;
  ASSERT_EQ(testing::RunBinary("status --timeout 10000 --partition " + partition, &out), 0) << out;
  // A run begun and half streamed; then its server is killed. The client asks at random, another
  // server at each retry (3 attempts of 2 s).
  std::unique_ptr<Session> client = testing::TestSession(partition, 2000);
  ASSERT_NE(client, nullptr);
  Result<protocol::BeginRunReply> begun = client->Ask(protocol::BeginRunRequest{"orphan", "cdkf"});
  ASSERT_TRUE(begun.ok()) << begun.status().ToString();
  const int64_t run = begun->run_id;
  std::vector<transport::FrameBatch> batches =
      protocol::CutIntoBatches(testing::SampleWireFrames(), 10, 0, run);
  batches.resize(6);
  ASSERT_TRUE(client->Stream(batches, 1, [](const protocol::BatchAck&, size_t) {}).ok());
  const pid_t holder = HolderOfARunInProgress(uri, 1);
  ASSERT_GT(holder, 0);
  Kill(&servers, holder);
  // Answered once its lease has run out (2 s) and the run is interrupted; until then the servers
  // left leave it to its holder. The credential proves the client may.
  std::unique_ptr<Session> other = testing::TestSession(partition, 2000);
  ASSERT_NE(other, nullptr);
  Result<protocol::AbortReply> refused = Status::IoError("not asked");
  for (int i = 0; i < 5 && ExitCodeOf(refused.status()) == kExitNoServer; ++i) {
    refused = other->Ask(protocol::AbortRequest{run, "mine now", ""});
  }
  EXPECT_NE(refused.status().message().find("belongs to another client"), std::string::npos)
      << refused.status().ToString();
  Result<protocol::AbortReply> aborted = Status::IoError("not asked");
  for (int i = 0; i < 5 && !aborted.ok(); ++i) {
    aborted = client->Ask(protocol::AbortRequest{run, "its server died", begun->credential});
  }
  ASSERT_TRUE(aborted.ok()) << aborted.status().ToString();
  EXPECT_EQ(Sql(uri, "SELECT status || ' ' || frames FROM runs WHERE id = " + std::to_string(run)),
            "failed 60");
  EXPECT_EQ(Sql(uri, "SELECT evaluation_json FROM runs WHERE id = " + std::to_string(run)),
            R"({"aborted":"its server died"})");
  // Aborted once: a second abort says so.
  Result<protocol::AbortReply> again =
      client->Ask(protocol::AbortRequest{run, "twice", begun->credential});
  EXPECT_NE(again.status().message().find("the run was aborted already"), std::string::npos)
      << again.status().ToString();
  for (auto& s : servers) {
    if (s->pid() != holder) EXPECT_EQ(s->Stop(), 0);
  }
#endif
}

}  // namespace
}  // namespace cdkf::client
