// A hostile DDS participant against the real cdkf-server and cdkf processes (issue 29, items 2
// and 5), written against Cyclone's C API and idlc's C types of the wire as an attacker on the
// lab's network would write one (no DDS Security):
//   - participants whose USER_DATA announces a cdkf-server (another database; or --shared on the
//     servers' own database) lock no one out: cdkf status and submit work, a new server starts,
//     two real servers with different databases are still refused, and the control characters
//     they announce are printed escaped;
//   - a participant with reply readers in 4,200 invented identity partitions of a server with
//     --client-partitions does not keep a client of a new identity from its answer.
#include <dds/dds.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cdkf.h"  // idlc's C types of schema/idl/cdkf.idl
#include "cdkf/protocol/announcement.h"
#include "cdkf/support/process.h"
#include "cdkf/transport/dds.h"
#include "hostile/raw_participant.h"
#include "server_process.h"
#include "storage/postgres_instance.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using std::chrono::milliseconds;

constexpr char kEvilHost[] = "evil\x1b[2J\x07";  // clears the screen and rings the bell

std::string Partition(const std::string& what) {
  return "cdkf-hostile-p-" + what + "-" + std::to_string(::getpid());
}

// `n` participants on the default domain whose USER_DATA announces a cdkf-server on
// `partition` with `store`; deleted with this object.
class FakeServers {
 public:
  FakeServers(int n, const std::string& partition, const std::string& store, bool shared) {
    for (int i = 0; i < n; ++i) {
      const std::string announcement =
          nlohmann::json{{"cdkf_server", 1},       {"store", store},
                         {"partition", partition}, {"client_partitions", false},
                         {"shared", shared},       {"host", kEvilHost},
                         {"pid", 40000 + i},       {"version", "0.2.0\x1b[31m"}}
              .dump();
      dds_qos_t* qos = dds_create_qos();
      dds_qset_userdata(qos, announcement.data(), announcement.size());
      testing::UseLoopbackConfig();  // the programs' configuration, not Cyclone's default
      const dds_entity_t p = dds_create_participant(DDS_DOMAIN_DEFAULT, qos, nullptr);
      dds_delete_qos(qos);
      if (p < 0) {
        ADD_FAILURE() << "dds_create_participant: " << dds_strretcode(p);
        return;
      }
      participants_.push_back(p);
    }
  }
  ~FakeServers() {
    for (const dds_entity_t p : participants_) dds_delete(p);
  }
  FakeServers(const FakeServers&) = delete;
  FakeServers& operator=(const FakeServers&) = delete;

 private:
  std::vector<dds_entity_t> participants_;
};

// `cdkf ARGS` to its exit: its exit code, stdout and stderr in *out.
int Cdkf(const std::string& args, std::string* out) { return testing::RunBinary(args, out); }

void WaitUntilUp(const std::string& args) {
  std::string out;
  for (int i = 0; i < 30; ++i) {
    if (Cdkf("status " + args + " --timeout 2000", &out) == 0) return;
  }
  FAIL() << "no server answered `cdkf status " << args << "`: " << out;
}

std::string SubmitArgs(const std::string& partition, const std::string& name) {
  const std::string s = CDKF_SAMPLE_DIR;
  return "submit --partition " + partition + " --det ego=" + s + "/detection/ego --det 1=" + s +
         "/detection/1 --labels " + s + "/label --seqmap " + s + "/seqmap.txt --name " + name +
         " --timeout 8000";
}

// Whether `text` holds a raw ESC or BEL (an announcement that reached the terminal unescaped).
bool HasRawControl(const std::string& text) {
  return text.find('\x1b') != std::string::npos || text.find('\x07') != std::string::npos;
}

TEST(HostileParticipantTest, FakeAnnouncementsOfAnotherDatabaseLockNoOneOut) {
  testing::TempDir tmp;
  const std::string partition = Partition("fake");
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition, {}, tmp.File("server.log"));
  ASSERT_NO_FATAL_FAILURE(WaitUntilUp("--partition " + partition));
  FakeServers fakes(20, partition, "sqlite:evil\x1b[2J:/x\x07", false);
  std::this_thread::sleep_for(milliseconds(500));  // discovered by the server too

  // Before: "cdkf-servers with different databases answer ..." (exit 3) from every command.
  std::string out;
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(Cdkf("status --partition " + partition, &out), 0) << out;
    EXPECT_NE(out.find("is up"), std::string::npos) << out;
  }
  EXPECT_EQ(Cdkf(SubmitArgs(partition, "beside-fakes"), &out), 0) << out;
  EXPECT_NE(out.find("run 1 'beside-fakes' complete, 120 frames"), std::string::npos) << out;
  // The server did not take them for a server with another database either.
  EXPECT_EQ(support::ReadFile(tmp.File("server.log")).find("another cdkf-server"),
            std::string::npos)
      << support::ReadFile(tmp.File("server.log"));

  // A new server where only fakes announce another database starts (before: it refused, naming
  // the fake raw), and says in its log, escaped, which announcements it ignored.
  const std::string alone = Partition("fake-alone");
  FakeServers more(20, alone, "sqlite:evil:/x", false);
  std::this_thread::sleep_for(milliseconds(500));
  // A discovery window of 3 s, not the default 0.5 s: on a loaded machine (two test programs on
  // two cores) discovering 20 participants can take longer than the default, and the log must
  // name them all.
  testing::ServerProcess second(tmp.File("second.sqlite"), alone, {"--discovery-ms", "3000"},
                                tmp.File("second.log"));
  ASSERT_NO_FATAL_FAILURE(WaitUntilUp("--partition " + alone));
  const std::string log = support::ReadFile(tmp.File("second.log"));
  EXPECT_NE(log.find("ignoring 20 announcements of a cdkf-server with another database"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("host evil\\x1b[2J\\x07"), std::string::npos) << log;
  EXPECT_FALSE(HasRawControl(log)) << log;
  EXPECT_EQ(second.Stop(), 0);
  EXPECT_EQ(server.Stop(), 0);
}

TEST(HostileParticipantTest, TwoRealDatabasesAreStillRefusedAndFakesAreNamedEscaped) {
  testing::TempDir tmp;
  const std::string partition = Partition("mixed");
  FakeServers fakes(3, partition, "sqlite:evil\x1b]0;owned\x07:/x", false);
  // Forced beside each other: neither looks for the other; both answer.
  testing::ServerProcess a(tmp.File("a.sqlite"), partition, {"--discovery-ms", "0"});
  testing::ServerProcess b(tmp.File("b.sqlite"), partition, {"--discovery-ms", "0"});
  std::string out;
  int code = 0;
  for (int i = 0; i < 50; ++i) {  // until both servers' participants are discovered
    code = Cdkf("runs --json --partition " + partition + " --timeout 10000", &out);
    if (code != 0) break;
  }
  EXPECT_EQ(code, 3) << out;
  EXPECT_NE(out.find("cdkf-servers with different databases answer"), std::string::npos) << out;
  EXPECT_NE(out.find("a.sqlite"), std::string::npos) << out;
  EXPECT_NE(out.find("b.sqlite"), std::string::npos) << out;
  EXPECT_NE(out.find("3 more announcements of a server did not answer and were ignored"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("host evil\\x1b[2J\\x07"), std::string::npos) << out;
  EXPECT_FALSE(HasRawControl(out)) << out;
}

TEST(HostileParticipantTest, FakeSharedServersOfTheStoreAreNeverPickedNorCounted) {
#ifndef CDKF_HAVE_POSTGRES
  GTEST_SKIP() << "built without libpq: shared fake announcements test skipped";
#else
  std::string why;
  testing::PostgresInstance* pg = testing::PostgresInstance::Get(&why);
  if (pg == nullptr) GTEST_SKIP() << why << ": shared fake announcements test skipped";
  const std::string uri = pg->NewDatabase(&why);
  ASSERT_FALSE(uri.empty()) << why;
  testing::TempDir tmp;
  const std::string partition = Partition("shared");
  std::vector<std::unique_ptr<testing::ServerProcess> > servers;
  for (int i = 0; i < 2; ++i) {
    servers.push_back(std::make_unique<testing::ServerProcess>(
        tmp.File("unused" + std::to_string(i) + ".sqlite"), partition,
        std::vector<std::string>{"--store", uri, "--shared", "--workers", "1"},
        tmp.File("server" + std::to_string(i) + ".log")));
  }
  ASSERT_NO_FATAL_FAILURE(WaitUntilUp("--partition " + partition));
  // What the servers announce as their store, copied from discovery as an attacker would.
  std::string store;
  {
    transport::DdsConfig dds;
    dds.partition = partition;
    Result<transport::Participant> spy = transport::Participant::Create(dds);
    ASSERT_TRUE(spy.ok()) << spy.status().ToString();
    for (int i = 0; i < 100 && store.empty(); ++i) {
      std::this_thread::sleep_for(milliseconds(50));
      Result<std::vector<transport::Peer> > peers = spy->Peers();
      if (!peers.ok()) continue;
      for (const protocol::ServerAnnouncement& s : protocol::ServersOf(*peers, partition)) {
        store = s.store;
      }
    }
  }
  ASSERT_FALSE(store.empty());
  FakeServers fakes(20, partition, store, true);
  std::this_thread::sleep_for(milliseconds(1500));  // discovered, and the servers' lists refreshed

  // Before: requests addressed to fakes went unanswered (3 of 5 status calls failed after 15 s).
  std::string out;
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(Cdkf("status --partition " + partition + " --timeout 5000", &out), 0) << out;
  }
  EXPECT_EQ(Cdkf(SubmitArgs(partition, "shared-beside-fakes"), &out), 0) << out;
  EXPECT_NE(out.find("complete, 120 frames"), std::string::npos) << out;
#endif
}

// Readers of cdkf_Reply in `n` partitions "<base>/squat-<i>" of one participant.
class PartitionSquatter {
 public:
  PartitionSquatter(const std::string& base, int n) {
    testing::UseLoopbackConfig();  // the programs' configuration, not Cyclone's default
    participant_ = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
    if (participant_ < 0) {
      ADD_FAILURE() << "dds_create_participant: " << dds_strretcode(participant_);
      return;
    }
    const dds_entity_t topic =
        dds_create_topic(participant_, &cdkf_Reply_desc, "cdkf_Reply", nullptr, nullptr);
    if (topic < 0) {
      ADD_FAILURE() << "dds_create_topic: " << dds_strretcode(topic);
      return;
    }
    for (int i = 0; i < n; ++i) {
      const std::string name = base + "/squat-" + std::to_string(i);
      const char* partitions[] = {name.c_str()};
      dds_qos_t* qos = dds_create_qos();
      dds_qset_partition(qos, 1, partitions);
      const dds_entity_t subscriber = dds_create_subscriber(participant_, qos, nullptr);
      dds_delete_qos(qos);
      const dds_entity_t reader =
          subscriber < 0 ? subscriber : dds_create_reader(subscriber, topic, nullptr, nullptr);
      if (reader < 0) {
        ADD_FAILURE() << "reader " << i << ": " << dds_strretcode(reader);
        return;
      }
      readers_.push_back(reader);
    }
  }
  ~PartitionSquatter() {
    if (participant_ > 0) dds_delete(participant_);
  }
  PartitionSquatter(const PartitionSquatter&) = delete;
  PartitionSquatter& operator=(const PartitionSquatter&) = delete;

  // How many of the readers a writer (the server's) has matched.
  size_t Matched() const {
    size_t n = 0;
    for (const dds_entity_t r : readers_) {
      dds_subscription_matched_status_t st{};
      if (dds_get_subscription_matched_status(r, &st) == 0 && st.current_count > 0) ++n;
    }
    return n;
  }

 private:
  dds_entity_t participant_ = 0;
  std::vector<dds_entity_t> readers_;
};

TEST(HostileParticipantTest,
     ReplyReadersInThousandsOfInventedPartitionsLeaveNewIdentitiesAnswered) {
  testing::TempDir tmp;
  const std::string base = Partition("squat");
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), base, {"--client-partitions"},
                                tmp.File("server.log"));
  ASSERT_NO_FATAL_FAILURE(WaitUntilUp("--partition " + base + " --identity alice"));
  PartitionSquatter squatter(base, 4200);
  // Until the server has made what writers it makes for them: the count of matched readers
  // stays the same for 3 s (before: it grew to the server's 4,096).
  size_t matched = 0;
  for (int stable = 0, i = 0; stable < 6 && i < 240; ++i) {
    std::this_thread::sleep_for(milliseconds(500));
    const size_t now = squatter.Matched();
    stable = now == matched && now > 0 ? stable + 1 : 0;
    matched = now;
  }
  EXPECT_GT(matched, 0u) << "the server made no writer for the squatter's readers";
  EXPECT_LE(matched, 4u) << "one participant holds more reply writers than a client needs";

  std::string out;
  EXPECT_EQ(Cdkf("status --partition " + base + " --identity newcomer --timeout 10000", &out), 0)
      << out;
  EXPECT_NE(out.find("is up"), std::string::npos) << out;
  EXPECT_EQ(Cdkf("status --partition " + base + " --identity alice --timeout 10000", &out), 0)
      << out;
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
