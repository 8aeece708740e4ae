// Input that a hostile participant or a careless user sends (issue 29, items 1 and 10): JSON
// nested far deeper than any document the project writes, in every request kind and in the
// files the client reads, and boxes that are finite but huge. The real cdkf-server on loopback
// must answer with an error that names the bound and keep serving; the client must refuse, not
// crash; every box the tracker writes must be finite with positive sizes.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/support/process.h"
#include "commands.h"
#include "raw_participant.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using testing::RawParticipant;

// {"a":{"a":...}} `depth` objects deep: 100,000 is the issue's 600 KB body.
std::string DeepObject(int depth) {
  std::string s;
  s.reserve(6 * depth);
  for (int i = 0; i < depth - 1; ++i) s += "{\"a\":";
  s += "{}";
  s += std::string(depth - 1, '}');
  return s;
}

std::string Partition(const std::string& what) {
  return "cdkf-hostile-input-" + what + "-" + std::to_string(::getpid());
}

bool Alive(pid_t pid) { return ::kill(pid, 0) == 0; }

// `cdkf status` on the partition answers.
bool ServerAnswers(const std::string& partition) {
  std::string out;
  return testing::RunBinary("status --partition " + partition, &out) == 0;
}

// A real cdkf-server on a fresh database and a raw participant matched with it.
class HostileInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    partition_ = Partition(::testing::UnitTest::GetInstance()->current_test_info()->name());
    server_ = std::make_unique<testing::ServerProcess>(tmp_.File("cdkf.sqlite"), partition_);
    attacker_ = std::make_unique<RawParticipant>(partition_);
    ASSERT_TRUE(attacker_->ok());
    ASSERT_TRUE(attacker_->WaitForServer(std::chrono::seconds(20)));
  }
  testing::TempDir tmp_;
  std::string partition_;
  std::unique_ptr<testing::ServerProcess> server_;
  std::unique_ptr<RawParticipant> attacker_;
};

TEST_F(HostileInputTest, DeeplyNestedBeginRunConfigIsRefusedAndTheServerKeepsServing) {
  const std::string& partition = partition_;
  testing::ServerProcess& server = *server_;
  RawParticipant& attacker = *attacker_;

  // The config as an object in the body, and as a JSON text in a string: both refused.
  const std::string deep = DeepObject(100000);
  const std::string as_object = "{\"name\": \"deep\", \"config\": " + deep + "}";
  std::string escaped;
  for (const char c : deep) escaped += c == '"' ? std::string("\\\"") : std::string(1, c);
  const std::string as_text = "{\"name\": \"deep\", \"config\": \"" + escaped + "\"}";
  int64_t id = 7000;
  for (const std::string& body : {as_object, as_text}) {
    ASSERT_TRUE(attacker.Send(1, 0, body, ++id));
    const std::optional<testing::RawReply> r = attacker.Await(id, std::chrono::seconds(20));
    ASSERT_TRUE(r.has_value()) << "no reply: the server died? alive=" << Alive(server.pid());
    EXPECT_NE(r->code, 0);
    EXPECT_NE(r->message.find("nested deeper than 64 levels"), std::string::npos) << r->message;
  }
  EXPECT_TRUE(Alive(server.pid()));
  EXPECT_TRUE(ServerAnswers(partition));
  // A well-formed run still goes through.
  std::string out;
  EXPECT_EQ(testing::RunBinary(
                "submit --partition " + partition + " --det ego=" + std::string(CDKF_SAMPLE_DIR) +
                    "/detection/ego --labels " + CDKF_SAMPLE_DIR + "/label --seqmap " +
                    CDKF_SAMPLE_DIR + "/seqmap.txt --preset ab3dmot --name after",
                &out),
            0)
      << out;
}

// A configuration may not make the server open a file a client names (issue 30's review found
// "error_model" paths were opened; "weights" paths were refused already).
TEST_F(HostileInputTest, AConfigurationNamingAFileIsRefused) {
  int64_t id = 9000;
  for (const std::string& config : {std::string(R"({"error_model": "/dev/zero"})"),
                                    std::string(R"({"error_model": "/etc/passwd"})"),
                                    std::string(R"({"tracker": {"weights": "/dev/zero"}})"),
                                    std::string(R"({"confidence": {"model": "/dev/zero"}})"),
                                    std::string(R"({"confidence": {"model": 3}})")}) {
    ASSERT_TRUE(attacker_->Send(1, 0, R"({"name": "files", "config": )" + config + "}", ++id));
    const std::optional<testing::RawReply> r = attacker_->Await(id, std::chrono::seconds(20));
    ASSERT_TRUE(r.has_value()) << config;
    EXPECT_NE(r->code, 0) << config;
    EXPECT_NE(r->message.find("not files named by a client"), std::string::npos) << r->message;
  }
  ASSERT_TRUE(attacker_->Send(
      1, 0,
      R"({"name": "ok", "config": {"error_model": "builtin", "confidence": {"model": "builtin"}}})",
      ++id));
  const std::optional<testing::RawReply> ok = attacker_->Await(id, std::chrono::seconds(20));
  ASSERT_TRUE(ok.has_value());
  EXPECT_EQ(ok->code, 0) << ok->message;
}

// Every request kind with a body nested 200,000 deep (arrays, 400 KB) and with one nested
// deep inside an otherwise valid object: each is answered with an error or ignored; the server
// lives.
TEST_F(HostileInputTest, EveryRequestKindWithADeepBodyLeavesTheServerServing) {
  const std::string& partition = partition_;
  testing::ServerProcess& server = *server_;
  RawParticipant& attacker = *attacker_;
  const std::string arrays = std::string(200000, '[') + std::string(200000, ']');
  const std::string inside = "{\"credential\": \"x\", \"tags\": " + DeepObject(100000) +
                             ", \"server\": " + DeepObject(1000) + "}";
  int64_t id = 100;
  for (int kind = 1; kind <= 11; ++kind) {
    for (const std::string* body : {&arrays, &inside}) {
      ASSERT_TRUE(attacker.Send(kind, 1, *body, ++id));
      const std::optional<testing::RawReply> r = attacker.Await(id, std::chrono::seconds(10));
      ASSERT_TRUE(Alive(server.pid())) << "kind " << kind << " killed the server";
      if (r && kind != 6) {  // status takes no body: it answers whatever the body
        EXPECT_NE(r->code, 0) << "kind " << kind;
      }
    }
  }
  EXPECT_TRUE(ServerAnswers(partition));
}

// The client's files: a grid nested 100,000 deep or a grid that is /dev/zero is refused with its
// name, and so are a deep --config, --baseline and server --config.
TEST(HostileFilesTest, DeepOrEndlessFilesAreRefusedByTheClientAndTheServer) {
  testing::TempDir tmp;
  std::ofstream(tmp.File("deep.json")) << "{\"grid\": " << DeepObject(100000) << "}";
  std::filesystem::create_symlink("/dev/zero", tmp.File("zero.json"));
  std::string out;
  const std::string sample = CDKF_SAMPLE_DIR;
  const std::string data = " --det ego=" + sample + "/detection/ego --labels " + sample +
                           "/label --seqmap " + sample + "/seqmap.txt";
  EXPECT_EQ(testing::RunBinary("sweep --config-grid " + tmp.File("deep.json") + data +
                                   " --name deep" + " --partition " + Partition("nobody"),
                               &out),
            2)
      << out;
  EXPECT_NE(out.find("nested deeper than 64 levels"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("sweep --config-grid " + tmp.File("zero.json") + data +
                                   " --name zero" + " --partition " + Partition("nobody"),
                               &out),
            2)
      << out;
  EXPECT_NE(out.find("is a character device, not a regular file"), std::string::npos) << out;

  EXPECT_NE(testing::RunBinary("track --config " + tmp.File("deep.json") + " --det ego=" + sample +
                                   "/detection/ego --seqmap " + sample + "/seqmap.txt --out " +
                                   tmp.File("out"),
                               &out),
            0);
  EXPECT_NE(out.find("nested deeper than 64 levels"), std::string::npos) << out;
  EXPECT_NE(testing::RunBinary("gate --baseline " + tmp.File("zero.json") + " --results " +
                                   tmp.File("none") + " --labels " + sample + "/label --seqmap " +
                                   sample + "/seqmap.txt",
                               &out),
            0);
  EXPECT_NE(out.find("is a character device"), std::string::npos) << out;

  support::ChildProcess refused(testing::BinPath("cdkf-server"),
                                {"--config", tmp.File("deep.json"), "--db", tmp.File("s.sqlite"),
                                 "--partition", Partition("cfg")},
                                "", tmp.File("server.log"));
  EXPECT_EQ(refused.Wait(std::chrono::seconds(30)), 2);
  std::ifstream log(tmp.File("server.log"));
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("nested deeper than 64 levels"), std::string::npos) << text;
}

// Finite but huge boxes (l = 1e6, sizes of 1e300) are refused where they come in, naming the
// file, the line and the field; before, they made cdkf track write NaN and negative sizes.
TEST(HostileFilesTest, HugeBoxesAreRefusedAtTheInput) {
  testing::TempDir tmp;
  std::filesystem::create_directories(tmp.File("det"));
  std::ofstream(tmp.File("seqmap.txt")) << "0000 empty 0 1\n";
  std::ofstream(tmp.File("det/0000.txt")) << "0,2,0,0,0,0,0.9,1.5,1.6,3.9,3,-1,10,0,0\n"
                                          << "1,2,0,0,0,0,0.9,1.5,1.6,1000000,3,-1,10,0,0\n";
  std::string out;
  EXPECT_EQ(testing::RunBinary("track --det ego=" + tmp.File("det") + " --seqmap " +
                                   tmp.File("seqmap.txt") + " --out " + tmp.File("out"),
                               &out),
            2)
      << out;
  EXPECT_NE(out.find("0000.txt:2"), std::string::npos) << out;
  EXPECT_NE(out.find("box field 'l' is 1e+06 m, beyond the bound of 1000 m"), std::string::npos)
      << out;
}

// Every box every preset writes is finite with positive sizes, for seeded random input at the
// bounds the input accepts: sizes from 1e-6 m to 1e3 m that jump between frames, centres up to
// 1e7 m, any yaw.
TEST(HostileFilesTest, ExtremeButAcceptedBoxesGiveFinitePositiveOutputForEveryPreset) {
  testing::TempDir tmp;
  std::filesystem::create_directories(tmp.File("det"));
  std::ofstream(tmp.File("seqmap.txt")) << "0000 empty 0 39\n";
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto size = [&] {
    const double pick = unit(rng);
    return pick < 0.3 ? 1e-6 : pick < 0.6 ? 1e3 : std::pow(10.0, -6.0 + 9.0 * unit(rng));
  };
  {
    std::ofstream det(tmp.File("det/0000.txt"));
    det.precision(17);
    for (int frame = 0; frame < 40; ++frame) {
      // The same few places every frame, so tracks form and their filters see the jumps.
      for (int k = 0; k < 6; ++k) {
        const double far = k < 2 ? (1e7 - 100.0) * (k == 0 ? 1 : -1) : 0.0;
        const double x = far + k * 5.0 + (unit(rng) - 0.5) * (k == 5 ? 1e3 : 0.5);
        det << frame << ",2,0,0,0,0," << unit(rng) << "," << size() << "," << size() << ","
            << size() << "," << x << "," << (unit(rng) - 0.5) << "," << (far + 10.0 * k) << ","
            << (unit(rng) - 0.5) * 2000.0 << ",0\n";
      }
    }
  }
  for (const std::string& preset : dataset::PresetNames()) {
    SCOPED_TRACE(preset);
    TrackArgs a;
    a.det = {"ego=" + tmp.File("det")};
    a.seqmap = tmp.File("seqmap.txt");
    a.preset = preset;
    a.out = tmp.File("out-" + preset);
    std::ostringstream out, err;
    ASSERT_EQ(RunTrack(a, out, err), 0) << err.str();
    Result<std::vector<std::string>> lines = dataset::ReadLines(a.out + "/0000.txt");
    ASSERT_TRUE(lines.ok()) << lines.status().ToString();
    int boxes = 0;
    for (const std::string& line : *lines) {
      const std::vector<std::string_view> f = dataset::SplitFields(line, ' ');
      ASSERT_GE(f.size(), 17u) << line;
      // frame id type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry score
      for (size_t i = 3; i < f.size(); ++i) {
        const double v = std::strtod(std::string(f[i]).c_str(), nullptr);
        ASSERT_TRUE(std::isfinite(v)) << "field " << i << " of: " << line;
      }
      for (size_t i : {10u, 11u, 12u}) {
        ASSERT_GT(std::strtod(std::string(f[i]).c_str(), nullptr), 0.0)
            << "size " << i << ": " << line;
      }
      ++boxes;
    }
    EXPECT_GT(boxes, 0);
  }
}

}  // namespace
}  // namespace cdkf::client
