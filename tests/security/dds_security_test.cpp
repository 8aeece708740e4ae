// DDS Security end to end: scripts/gen-dds-security.sh makes a lab PKI in a temp dir, the real
// cdkf-server runs with the server's secure Cyclone configuration on a test-unique domain, and
// real `cdkf` processes connect with various configurations:
//   (a) the authenticated, granted client submits data/sample and queries runs, summary, tracks;
//   (b) a client with the plain loopback configuration (no security),
//   (c) an intruder whose identity and permissions are signed by another, untrusted CA,
//   (e) a client with a valid identity whose subject has no grant: with the lab's permissions it
//       cannot even create a participant; with a grant it signed itself (an untrusted permissions
//       CA) the server refuses it,
// none of which can submit, list runs or read tracks (exit 3, no server answered); and
//   (d) afterwards the database holds exactly the run of (a).
// A second test revokes a host by replacing the permissions CA, and shows that re-signing the
// permissions without its grant is not enough (transport/security/README.md).
// Skips only when openssl or Cyclone's security plugins are missing.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/transport/dds.h"
#include "client/sample_submission.h"
#include "rpc.h"
#include "test_env.h"

namespace cdkf {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kScript = std::string(CDKF_SAMPLE_DIR) + "/../../scripts/gen-dds-security.sh";
constexpr int kRefusedTimeoutMs = 1500;  // how long a refused client waits for a server

// "" when the three plugins are installed, else what is missing. Debian keeps them in a private
// folder of libddsc (where its Cyclone looks first); upstream installs them beside libddsc.
std::string MissingSecurityPlugins() {
  std::vector<fs::path> dirs = {"/usr/lib", "/usr/local/lib", "/usr/lib64"};
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/usr/lib", ec)) {
    if (!e.is_directory(ec)) continue;
    dirs.push_back(e.path());
    dirs.push_back(e.path() / "libddsc0debian");
  }
  for (const fs::path& d : dirs) {
    bool all = true;
    for (const char* p : {"auth", "ac", "crypto"}) {
      all = all && fs::exists(d / ("libdds_security_" + std::string(p) + ".so"), ec);
    }
    if (all) return "";
  }
  return "Cyclone DDS security plugins (libdds_security_{auth,ac,crypto}.so) not found";
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Outcome {
  int code = -1;
  std::string out;
  std::string err;
};

// Runs a shell command line with stdout and stderr captured into files under `dir`.
Outcome Shell(const std::string& cmd, const std::string& dir) {
  static std::atomic<int> counter{0};
  const std::string base = dir + "/cmd" + std::to_string(counter++);
  const int status = std::system((cmd + " >" + base + ".out 2>" + base + ".err").c_str());
  Outcome o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.out = ReadFile(base + ".out");
  o.err = ReadFile(base + ".err");
  return o;
}

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// The first 300 characters, for failure messages (a leaked reply can be 100 KB of tracks).
std::string Head(const std::string& s) { return s.size() <= 300 ? s : s.substr(0, 300) + "..."; }

// One cdkf-server process; its log goes to a file shown on failure.
class Server {
 public:
  Server(const std::string& db, const std::string& config, int domain, const std::string& partition,
         const std::string& log)
      : log_(log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);  // no orphaned server if the test process dies
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      const std::string bin = std::string(CDKF_BIN_DIR) + "/cdkf-server";
      const std::string d = std::to_string(domain);
      // Client partitions: the lab's grants (scripts/gen-dds-security.sh) give each client only
      // its own partition, so a server without them would not hear the clients.
      ::execl(bin.c_str(), bin.c_str(), "--db", db.c_str(), "--dds-config", config.c_str(),
              "--domain", d.c_str(), "--partition", partition.c_str(), "--client-partitions",
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  int Stop() {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = 0;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  ~Server() { Stop(); }
  std::string Log() const { return ReadFile(log_); }

 private:
  pid_t pid_ = 0;
  std::string log_;
};

class DdsSecurityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::system("openssl version >/dev/null 2>&1") != 0) {
      GTEST_SKIP() << "openssl not found (apt-get install openssl): DDS Security test skipped";
    }
    if (std::string missing = MissingSecurityPlugins(); !missing.empty()) {
      GTEST_SKIP() << missing << ": DDS Security test skipped";
    }
    ASSERT_FALSE(tmp_.path().empty());
    // A domain of its own (DDS domains go up to 230; the other tests use 0 and 7-9) and a
    // partition of its own.
    domain_ = 20 + static_cast<int>(::getpid() % 200);
    partition_ = "cdkf-sec-" + std::to_string(::getpid());
  }

  // Runs the generator; fails the test with its output unless it succeeds.
  void Generate(const std::string& out, const std::string& hosts, const std::string& extra = "") {
    const Outcome g = Shell("bash " + Quote(kScript) + " " + Quote(out) + " --hosts " +
                                Quote(hosts) + " --domain " + std::to_string(domain_) +
                                " --partition " + partition_ + " --days 2 " + extra,
                            tmp_.path());
    ASSERT_EQ(g.code, 0) << g.out << g.err;
  }

  // `cdkf <command> <args>` on the test's domain and partition; config "" = plain loopback. The
  // identity is `identity`, else the configuration's name (lab/client.xml: "client"), else (plain
  // loopback) "client".
  Outcome Cdkf(const std::string& command, const std::string& config, int timeout_ms,
               const std::string& args = "", std::string identity = "") {
    if (identity.empty()) identity = config.empty() ? "client" : fs::path(config).stem().string();
    std::string cmd = Quote(std::string(CDKF_BIN_DIR) + "/cdkf") + " " + command + " " + args +
                      " --domain " + std::to_string(domain_) + " --partition " + partition_ +
                      " --identity " + identity + " --timeout " + std::to_string(timeout_ms);
    if (!config.empty()) cmd += " --dds-config " + Quote(config);
    return Shell(cmd, tmp_.path());
  }

  std::string SubmitArgs(const std::string& name) const {
    const std::string s = CDKF_SAMPLE_DIR;
    return "--det ego=" + s + "/detection/ego --det 1=" + s + "/detection/1 --labels " + s +
           "/label --seqmap " + s + "/seqmap.txt --preset cdkf --name " + name + " --json";
  }

  testing::TempDir tmp_;
  int domain_ = 0;
  std::string partition_;
};

TEST_F(DdsSecurityTest, AuthenticatedClientSubmitsAndQueriesOthersCanNeitherSubmitNorRead) {
  const std::string lab = tmp_.File("lab");
  const std::string rogue = tmp_.File("rogue");
  ASSERT_NO_FATAL_FAILURE(Generate(lab, "server client", "--no-grant nogrant"));
  // Another PKI: its own identity and permissions CAs. "intruder" is an identity of it; its
  // permissions document also grants "CN=nogrant,O=CDKF-Track Lab", the subject of a valid lab
  // identity that has no grant in the lab's permissions.
  ASSERT_NO_FATAL_FAILURE(Generate(rogue, "intruder nogrant", "--servers intruder"));
  // nogrant with its valid lab identity but the rogue access control (a self-made grant).
  std::string forged = ReadFile(lab + "/nogrant.xml");
  for (const char* f : {"/permissions_ca.pem<", "/governance.p7s<", "/permissions.p7s<"}) {
    const size_t at = forged.find(lab + f);
    ASSERT_NE(at, std::string::npos) << f << " in " << forged;
    forged.replace(at, lab.size(), rogue);
  }
  const std::string forged_config = tmp_.File("nogrant-forged.xml");
  std::ofstream(forged_config) << forged;

  Server server(tmp_.File("cdkf.sqlite"), lab + "/server.xml", domain_, partition_,
                tmp_.File("server.log"));
  const std::string client = lab + "/client.xml";

  // (a) The authenticated client submits and queries.
  const Outcome submit = Cdkf("submit", client, 20000, SubmitArgs("secure-run"));
  ASSERT_EQ(submit.code, 0) << submit.err << "\nserver log:\n" << server.Log();
  const json submitted = json::parse(submit.out);
  const int64_t run = submitted["run"]["id"].get<int64_t>();
  EXPECT_EQ(submitted["run"]["frames"], 120);
  const Outcome runs = Cdkf("runs", client, 5000, "--json");
  ASSERT_EQ(runs.code, 0) << runs.err;
  ASSERT_EQ(json::parse(runs.out)["runs"].size(), 1u) << runs.out;
  const Outcome summary = Cdkf("summary", client, 5000, std::to_string(run) + " --json");
  ASSERT_EQ(summary.code, 0) << summary.err;
  EXPECT_NE(summary.out.find("samota"), std::string::npos) << summary.out;
  const std::string tracks_args = std::to_string(run) + " --sequence 0000 --json";
  const Outcome tracks = Cdkf("tracks", client, 5000, tracks_args);
  ASSERT_EQ(tracks.code, 0) << tracks.err;
  EXPECT_FALSE(json::parse(tracks.out).empty()) << tracks.out;

  // (b), (c), (e): every refused client's commands at once (each waits kRefusedTimeoutMs).
  struct Refused {
    std::string who, config, identity, command, args;
    Outcome got;
  };
  std::vector<Refused> refused;
  for (const auto& [who, config, identity] : std::vector<std::array<std::string, 3>>{
           {"plain loopback client (no security) claiming to be client", "", "client"},
           {"intruder (identity and permissions of an untrusted CA)", rogue + "/intruder.xml",
            "intruder"},
           {"nogrant with a self-signed grant (untrusted permissions CA)", forged_config,
            "nogrant"}}) {
    refused.push_back({who, config, identity, "submit", SubmitArgs("intruded"), {}});
    refused.push_back({who, config, identity, "runs", "--json", {}});
    refused.push_back({who, config, identity, "tracks", tracks_args, {}});
  }
  std::vector<std::thread> threads;
  for (Refused& r : refused) {
    threads.emplace_back(
        [&] { r.got = Cdkf(r.command, r.config, kRefusedTimeoutMs, r.args, r.identity); });
  }
  // (e) The lab's permissions have no grant for nogrant: its own participant is refused.
  const Outcome nogrant = Cdkf("runs", lab + "/nogrant.xml", kRefusedTimeoutMs, "--json");
  for (std::thread& t : threads) t.join();
  for (const Refused& r : refused) {
    const std::string what = r.who + ": cdkf " + r.command;
    EXPECT_EQ(r.got.code, 3) << what << "\n" << Head(r.got.out) << Head(r.got.err);
    EXPECT_TRUE(r.got.out.empty()) << what << " printed results: " << Head(r.got.out);
    EXPECT_NE(r.got.err.find("no cdkf-server answered"), std::string::npos) << what << "\n"
                                                                            << Head(r.got.err);
  }
  EXPECT_EQ(nogrant.code, 2) << nogrant.out << nogrant.err;
  EXPECT_TRUE(nogrant.out.empty()) << Head(nogrant.out);
  EXPECT_NE(nogrant.err.find("create DDS participant"), std::string::npos) << nogrant.err;

  // (d) Nothing the refused clients sent reached the database.
  const Outcome after = Cdkf("runs", client, 5000, "--json");
  ASSERT_EQ(after.code, 0) << after.err;
  const json rows = json::parse(after.out)["runs"];
  ASSERT_EQ(rows.size(), 1u) << after.out;
  EXPECT_EQ(rows[0]["id"], run) << after.out;
  EXPECT_EQ(rows[0]["name"], "secure-run") << after.out;
  EXPECT_EQ(server.Stop(), 0) << server.Log();

  // Control: the other PKI's files work among themselves, so (c) and (e) were refused for whom
  // they trust, not for broken files.
  Server rogue_server(tmp_.File("rogue.sqlite"), rogue + "/intruder.xml", domain_, partition_,
                      tmp_.File("rogue-server.log"));
  const Outcome among = Cdkf("runs", rogue + "/nogrant.xml", 20000, "--json");
  EXPECT_EQ(among.code, 0) << among.err << "\nserver log:\n" << rogue_server.Log();
  EXPECT_EQ(rogue_server.Stop(), 0) << rogue_server.Log();
}

// Re-signing permissions without a host's grant does not revoke it: every participant sends its
// own signed permissions document, and its old one stays valid until its not_after. Replacing
// the permissions CA does: the documents the revoked host holds no longer verify.
TEST_F(DdsSecurityTest, ReplacingThePermissionsCaRevokesAHostReSigningAloneDoesNot) {
  const std::string old_pki = tmp_.File("old");
  const std::string new_pki = tmp_.File("new");
  ASSERT_NO_FATAL_FAILURE(Generate(old_pki, "server client revoked"));
  fs::copy(old_pki, new_pki, fs::copy_options::recursive);  // old/ is what "revoked" keeps
  const std::string revoked_config = old_pki + "/revoked.xml";

  // Only re-signed without the grant: the revoked host's old document still gets it in.
  ASSERT_NO_FATAL_FAILURE(Generate(new_pki, "server client"));
  ASSERT_EQ(ReadFile(new_pki + "/permissions.xml").find("CN=revoked"), std::string::npos);
  {
    Server server(tmp_.File("cdkf.sqlite"), new_pki + "/server.xml", domain_, partition_,
                  tmp_.File("server1.log"));
    const Outcome still = Cdkf("runs", revoked_config, 20000, "--json");
    EXPECT_EQ(still.code, 0) << still.err << "\nserver log:\n" << server.Log();
    EXPECT_EQ(server.Stop(), 0) << server.Log();
  }

  ASSERT_NO_FATAL_FAILURE(Generate(new_pki, "server client", "--new-permissions-ca"));
  EXPECT_EQ(ReadFile(old_pki + "/identity_ca.pem"), ReadFile(new_pki + "/identity_ca.pem"));
  EXPECT_EQ(ReadFile(old_pki + "/client_cert.pem"), ReadFile(new_pki + "/client_cert.pem"))
      << "identities are kept";
  EXPECT_NE(ReadFile(old_pki + "/permissions_ca.pem"), ReadFile(new_pki + "/permissions_ca.pem"));
  Server server(tmp_.File("cdkf.sqlite"), new_pki + "/server.xml", domain_, partition_,
                tmp_.File("server2.log"));
  const Outcome ok = Cdkf("runs", new_pki + "/client.xml", 20000, "--json");
  ASSERT_EQ(ok.code, 0) << ok.err << "\nserver log:\n" << server.Log();
  const Outcome revoked = Cdkf("runs", revoked_config, kRefusedTimeoutMs, "--json");
  EXPECT_EQ(revoked.code, 3) << revoked.out << revoked.err;
  EXPECT_TRUE(revoked.out.empty()) << Head(revoked.out);
  EXPECT_EQ(server.Stop(), 0) << server.Log();
}

// Roles (issue 18): the permissions give a client no right to publish a reply, so an
// authenticated client cannot forge the server's answers; nor may it read other clients' batches.
TEST_F(DdsSecurityTest, OnlyTheServerMayPublishRepliesOrReadBatches) {
  const std::string out = tmp_.File("pki");
  Generate(out, "server client");
  transport::DdsConfig c;
  c.config_path = out + "/client.xml";
  c.domain = static_cast<uint32_t>(domain_);
  c.partition = transport::ClientPartition(partition_, "client");
  Result<transport::Participant> p = transport::Participant::Create(c);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_TRUE(transport::Writer<transport::Request>::Create(*p).ok());
  EXPECT_TRUE(transport::Writer<transport::FrameBatch>::Create(*p).ok());
  EXPECT_TRUE(transport::Reader<transport::Reply>::Create(*p).ok());
  Result<transport::Writer<transport::Reply>> forged =
      transport::Writer<transport::Reply>::Create(*p);
  EXPECT_FALSE(forged.ok()) << "a client may publish replies";
  EXPECT_FALSE(transport::Reader<transport::FrameBatch>::Create(*p).ok())
      << "a client may read other clients' batches";
}

// Identities (issue 18): the lab's grants give each client only its partition "<partition>/<name>",
// and a server with --client-partitions makes a run its identity's. A second authenticated
// identity can neither read the first's replies nor write in its partition (so it can neither
// overhear the credential nor pass for it), nor forge replies, nor change its run even with its
// credential; a new process of the first identity continues the run without the credential.
// (One process holds one DDS configuration per domain at a time, so alice and bob take turns.)
TEST_F(DdsSecurityTest, AnotherIdentityCannotReadChangeOrPassForTheFirst) {
  const std::string pki = tmp_.File("pki");
  ASSERT_NO_FATAL_FAILURE(Generate(pki, "server alice bob"));
  Server server(tmp_.File("cdkf.sqlite"), pki + "/server.xml", domain_, partition_,
                tmp_.File("server.log"));
  auto dds = [&](const std::string& config, const std::string& identity) {
    transport::DdsConfig c;
    c.config_path = pki + "/" + config + ".xml";
    c.domain = static_cast<uint32_t>(domain_);
    c.partition = transport::ClientPartition(partition_, identity);
    return c;
  };
  auto session = [&](const std::string& config, const std::string& identity) {
    auto s = client::Session::Create(dds(config, identity), std::chrono::milliseconds(20000), 1);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(*s) : nullptr;
  };
  const std::vector<transport::Frame> frames = testing::SampleWireFrames();
  ASSERT_FALSE(frames.empty());

  // Alice begins a run and streams its first half.
  protocol::BeginRunReply run;
  std::vector<transport::FrameBatch> batches;
  {
    std::unique_ptr<client::Session> alice = session("alice", "alice");
    ASSERT_TRUE(alice) << server.Log();
    protocol::BeginRunRequest begin;
    begin.name = "alice's";
    begin.preset = "ab3dmot";
    Result<protocol::BeginRunReply> begun = alice->Ask(begin);
    ASSERT_TRUE(begun.ok()) << begun.status().ToString() << "\n" << server.Log();
    run = *begun;
    batches = protocol::CutIntoBatches(frames, 10, 0, run.run_id);
    const std::vector<transport::FrameBatch> first(batches.begin(),
                                                   batches.begin() + batches.size() / 2);
    ASSERT_TRUE(alice->Stream(first, 4, [](const protocol::BatchAck&, size_t) {}).ok());
  }

  // Bob: nothing in alice's partition, no pattern that covers it, no replies anywhere.
  {
    Result<transport::Participant> bob = transport::Participant::Create(dds("bob", "alice"));
    ASSERT_TRUE(bob.ok()) << bob.status().ToString();
    const std::string alices = transport::ClientPartition(partition_, "alice");
    const std::string every = transport::ClientPartition(partition_, "*");
    EXPECT_FALSE(transport::Reader<transport::Reply>::Create(*bob, nullptr, "", alices).ok())
        << "bob may read alice's replies";
    EXPECT_FALSE(transport::Reader<transport::Reply>::Create(*bob, nullptr, "", every).ok())
        << "bob may read every client's replies";
    EXPECT_FALSE(transport::Writer<transport::Request>::Create(*bob, "", alices).ok())
        << "bob may send requests as alice";
    EXPECT_FALSE(transport::Writer<transport::FrameBatch>::Create(*bob, "", alices).ok())
        << "bob may send batches as alice";
    EXPECT_FALSE(transport::Writer<transport::Reply>::Create(*bob, "", alices).ok())
        << "bob may forge replies to alice";
    const std::string bobs = transport::ClientPartition(partition_, "bob");
    EXPECT_TRUE(transport::Reader<transport::Reply>::Create(*bob, nullptr, "", bobs).ok());
    EXPECT_TRUE(transport::Writer<transport::Request>::Create(*bob, "", bobs).ok());
  }
  {
    // Bob as himself holds alice's credential (as if it had leaked): still refused.
    std::unique_ptr<client::Session> bob = session("bob", "bob");
    ASSERT_TRUE(bob);
    const Status abort =
        bob->Ask(protocol::AbortRequest{run.run_id, "bob was here", run.credential}).status();
    EXPECT_NE(abort.message().find("belongs to identity 'alice'"), std::string::npos)
        << abort.ToString();
    const Status end = bob->Ask(protocol::EndRunRequest{run.run_id, run.credential}).status();
    EXPECT_NE(end.message().find("only that identity may change it"), std::string::npos)
        << end.ToString();
    const Status batch = bob->Stream({batches.back()}, 1, [](const protocol::BatchAck&, size_t) {});
    EXPECT_NE(batch.message().find("belongs to identity 'alice'"), std::string::npos)
        << batch.ToString();
  }

  // A new process of alice's identity, without the credential, finishes her run.
  {
    std::unique_ptr<client::Session> alice = session("alice", "alice");
    ASSERT_TRUE(alice);
    const std::vector<transport::FrameBatch> rest(batches.begin() + batches.size() / 2,
                                                  batches.end());
    const Status streamed = alice->Stream(rest, 4, [](const protocol::BatchAck&, size_t) {});
    ASSERT_TRUE(streamed.ok()) << streamed.ToString();
    Result<protocol::EndRunReply> end = alice->Ask(protocol::EndRunRequest{run.run_id, ""});
    ASSERT_TRUE(end.ok()) << end.status().ToString();
    EXPECT_EQ(end->frames, static_cast<int64_t>(frames.size()));
  }
  EXPECT_EQ(server.Stop(), 0) << server.Log();
}

}  // namespace
}  // namespace cdkf
