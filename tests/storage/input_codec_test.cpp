// The store's encodings (input_codec.h, track_codec.h): inputs round-trip bit for bit through
// content-addressed parts, equal detections or labels are one part, damaged bytes are refused
// naming where; tracks come back at the result files' precision; the legacy encoding of schema
// 2-7 still reads.
#include "cdkf/storage/input_codec.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "cdkf/storage/track_codec.h"
#include "run_store_rows.h"

namespace cdkf::storage {
namespace {

std::string Printed(double v) {
  char buf[512];
  std::snprintf(buf, sizeof(buf), "%f", v);
  return buf;
}

TEST(InputCodecTest, FramesRoundTripBitForBit) {
  std::vector<FrameInput> in = Input("0003", 7, 6);
  in[0].timestamp = -0.0;
  in[1].agents.push_back({});  // an agent without detections
  in[2].ground_truth.clear();  // labelled, but nothing in view
  in[3].has_ground_truth = false;
  in[3].ground_truth.clear();
  in[4].agents[0].detections[0].box.x = std::nextafter(1.5, 2.0);  // no short decimal
  in[4].agents[0].detections[1].type = -7;
  const EncodedInput e = EncodeInput(in);
  EXPECT_EQ(e.frames, 6);
  Result<std::vector<FrameInput>> out = DecodeInput(e.manifest, e.parts, "test");
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  EXPECT_TRUE(SameFrames(*out, in));
  EXPECT_TRUE(std::signbit((*out)[0].timestamp));
  EXPECT_TRUE(std::isnan((*out)[0].agents[0].detections[0].y2));
  EXPECT_EQ((*out)[0].agents[0].detections[0].y1, std::numeric_limits<double>::denorm_min());

  const EncodedInput none = EncodeInput({});
  EXPECT_TRUE(DecodeInput(none.manifest, none.parts, "none")->empty());
}

TEST(InputCodecTest, EqualDetectionsAndLabelsAreOnePartAddressedByTheirContent) {
  // Input's frames repeat the ego's detections (they depend on the frame's place only through
  // the box's z): frames 0 and 0 of two encodings, and a frame encoded alone, share parts.
  const std::vector<FrameInput> a = Input("0000", 0, 3);
  const EncodedInput one = EncodeInput(a);
  std::set<std::string> shas;
  for (const InputPart& p : one.parts) {
    EXPECT_EQ(p.sha256.size(), 32u);
    EXPECT_TRUE(shas.insert(p.sha256).second) << "a part twice in one batch";
  }
  // 3 frames x (2 agents + labels on 2 of them): the agent parts differ by frame (z = 1/3 + k).
  EXPECT_EQ(one.parts.size(), 3u * 2u + 2u);
  // The same frames in another batch (another sequence name and frame numbers in the manifest
  // only): the same agent parts; labels name their frame, so the moved frames' labels differ.
  std::vector<FrameInput> moved = a;
  for (FrameInput& f : moved) f.sequence = "other";
  const EncodedInput again = EncodeInput(moved);
  ASSERT_EQ(again.parts.size(), one.parts.size());
  for (size_t k = 0; k < one.parts.size(); ++k)
    EXPECT_EQ(again.parts[k].sha256, one.parts[k].sha256);
  EXPECT_NE(again.manifest, one.manifest);
  // The address is the SHA-256 of the part's canonical bytes, not of what deflate made of them.
  for (const InputPart& p : one.parts) EXPECT_NE(p.sha256, Sha256(p.data));
  // Two agents sending identical detections in one frame: one part, named twice.
  std::vector<FrameInput> twins = Input("0000", 0, 1);
  twins[0].agents[1] = twins[0].agents[0];
  const EncodedInput t = EncodeInput(twins);
  EXPECT_EQ(t.parts.size(), 2u);  // the agents' part and the labels
  EXPECT_TRUE(SameFrames(*DecodeInput(t.manifest, t.parts, "twins"), twins));
}

TEST(InputCodecTest, ALateAgentKeepsItsAgeAndAnAgentInTimeItsPartOfBefore) {
  std::vector<FrameInput> in = Input("0003", 0, 3);
  const EncodedInput in_time = EncodeInput(in);
  in[1].agents[1].age = 0.2;
  in[2].agents[1].age = std::nextafter(0.3, 1.0);
  const EncodedInput late = EncodeInput(in);
  Result<std::vector<FrameInput>> out = DecodeInput(late.manifest, late.parts, "late");
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  EXPECT_TRUE(SameFrames(*out, in));
  EXPECT_EQ((*out)[2].agents[1].age, std::nextafter(0.3, 1.0));
  EXPECT_EQ((*out)[1].agents[0].age, 0.0);
  // The parts of the agents in time (every ego part, frame 0's other agent) and the labels are
  // the parts an in-time run stored; the two late agents' parts are new.
  std::set<std::string> before;
  for (const InputPart& p : in_time.parts) before.insert(p.sha256);
  int new_parts = 0;
  for (const InputPart& p : late.parts) new_parts += before.count(p.sha256) == 0 ? 1 : 0;
  EXPECT_EQ(late.parts.size(), in_time.parts.size());
  EXPECT_EQ(new_parts, 2);
}

TEST(InputCodecTest, DamagedBytesAreRefusedNamingWhere) {
  const EncodedInput e = EncodeInput(Input("0000", 0, 2));
  // A part whose bytes are another part's: they do not hash to its address.
  std::vector<InputPart> swapped = e.parts;
  std::swap(swapped[0].data, swapped[1].data);
  Result<std::vector<FrameInput>> r = DecodeInput(e.manifest, swapped, "batch 4");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kCorruption);
  EXPECT_NE(r.status().message().find("batch 4: input part 0: its bytes do not hash to its "
                                      "SHA-256"),
            std::string::npos)
      << r.status().ToString();
  // A part missing: the manifest names one that is not there.
  std::vector<InputPart> fewer(e.parts.begin(), e.parts.end() - 1);
  r = DecodeInput(e.manifest, fewer, "batch 4");
  ASSERT_FALSE(r.ok());
  const std::string n = std::to_string(fewer.size());  // the last part, a first use
  EXPECT_NE(r.status().message().find("a part " + n + " of " + n), std::string::npos)
      << r.status().ToString();
  // Every truncation of the manifest and of a part is refused, none crashes.
  for (size_t n = 0; n < e.manifest.size(); ++n) {
    EXPECT_FALSE(DecodeInput(e.manifest.substr(0, n), e.parts, "m").ok()) << n;
  }
  for (size_t n = 0; n < e.parts[0].data.size(); ++n) {
    std::vector<InputPart> cut = e.parts;
    cut[0].data.resize(n);
    EXPECT_FALSE(DecodeInput(e.manifest, cut, "p").ok()) << n;
  }
  // Bytes after the deflate stream.
  EXPECT_FALSE(DecodeInput(e.manifest + "x", e.parts, "m").ok());
  // A length that would make a reader allocate 2^62 bytes.
  std::string huge = "\x80\x80\x80\x80\x80\x80\x80\x80\x40";
  r = DecodeInput(huge, e.parts, "m");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("more than the"), std::string::npos) << r.status().ToString();
}

TEST(InputCodecTest, TheLegacyEncodingStillReadsAndAnUndecodableOneIsKept) {
  const std::vector<FrameInput> in = Input("0001", 3, 4);
  const std::string legacy = EncodeLegacyFrames(in);
  EXPECT_EQ(legacy.substr(0, 4), "CDKF");
  Result<std::vector<FrameInput>> back = DecodeLegacyFrames(legacy);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(SameFrames(*back, in));
  for (size_t n = 0; n < legacy.size(); n += 7)
    EXPECT_FALSE(DecodeLegacyFrames(legacy.substr(0, n)).ok());

  // Migration 008: a legacy input becomes parts; one that does not decode is kept as it was.
  const EncodedInput moved = MigrateLegacyInput(legacy);
  EXPECT_FALSE(moved.manifest.empty());
  EXPECT_TRUE(SameFrames(*DecodeStoredInput(moved.manifest, moved.parts, "b"), in));
  const EncodedInput kept = MigrateLegacyInput(std::string("\x00\xff", 2));
  EXPECT_TRUE(kept.manifest.empty());
  ASSERT_EQ(kept.parts.size(), 1u);
  Result<std::vector<FrameInput>> r = DecodeStoredInput(kept.manifest, kept.parts, "batch 0");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("batch 0: the input stored by a version before schema 8"),
            std::string::npos)
      << r.status().ToString();
  EXPECT_NE(r.status().message().find("CDKF"), std::string::npos) << r.status().ToString();
}

TEST(TrackCodecTest, AStoredValuePrintsAsTheValueDid) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-2000, 2000), small(-1e-5, 1e-5);
  std::vector<double> values = {0.0,
                                -0.0,
                                0.5e-6,
                                -0.5e-6,
                                1.5e-6,
                                2.5e-6,
                                0.0000005,
                                0.1234565,
                                -20.691526,
                                4.295991,
                                1e7,
                                -1e7,
                                9999999.9999995,
                                1e300,
                                std::numeric_limits<double>::denorm_min(),
                                std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::quiet_NaN()};
  for (int i = 0; i < 200000; ++i) values.push_back(i % 2 ? pos(rng) : small(rng));
  // Ties of the 7th decimal: 0.xxxxxx5 as decimals, each rounded by printf by its binary value.
  for (int i = 0; i < 20000; ++i) values.push_back((2 * i + 1) * 5e-7 + 0.25 * (i % 40));
  for (double v : values) {
    const double s = StoredTrackValue(v);
    ASSERT_EQ(Printed(s), Printed(v)) << "stored " << v << " as " << s;
    // Storing again changes nothing.
    ASSERT_EQ(std::bit_cast<uint64_t>(StoredTrackValue(s)), std::bit_cast<uint64_t>(s)) << v;
  }
  // Kept exactly: what 6 decimals would print otherwise, and values 6 decimals cannot hold.
  for (double v : {-4e-7, -0.0, 1e300, 12345678.25, std::numeric_limits<double>::infinity()}) {
    EXPECT_EQ(std::bit_cast<uint64_t>(StoredTrackValue(v)), std::bit_cast<uint64_t>(v)) << v;
  }
  EXPECT_EQ(StoredTrackValue(-20.6915260844201), -20.691526);
}

TEST(TrackCodecTest, BlocksRoundTripAtTheStoredPrecisionAndRefuseDamage) {
  std::vector<FrameRow> frames;
  for (int f = 0; f < 40; ++f) {
    FrameRow row = Frame(f % 2 ? "b" : "a", f, f % 5);
    for (TrackRow& t : row.track_rows) {
      t.box.x = 0.1 * f + t.track_id * 1.000000123;
      t.type = t.track_id % 3 + 1;
    }
    frames.push_back(row);
  }
  // Frame 0 ("a") has no track: "b" (frame 1) comes first.
  std::vector<TrackBlock> blocks = EncodeTrackBlocks(frames);
  ASSERT_EQ(blocks.size(), 2u);
  ASSERT_EQ(blocks[0].sequence, "b");
  ASSERT_EQ(blocks[1].sequence, "a");
  std::swap(blocks[0], blocks[1]);
  std::vector<TrackRow> want_a, want_b;
  for (const FrameRow& f : frames)
    for (const TrackRow& t : f.track_rows) (f.sequence == "a" ? want_a : want_b).push_back(t);
  EXPECT_EQ(blocks[0].first_frame, 2);  // frame 0 has no track
  EXPECT_EQ(blocks[0].last_frame, 38);
  EXPECT_EQ(blocks[0].tracks, static_cast<int64_t>(want_a.size()));
  Result<std::vector<TrackRow>> a = DecodeTrackBlock(blocks[0].data, "a", "block a");
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_TRUE(*a == Stored(want_a));
  EXPECT_TRUE(*DecodeTrackBlock(blocks[1].data, "b", "block b") == Stored(want_b));
  for (size_t n = 0; n < blocks[0].data.size(); ++n) {
    EXPECT_FALSE(DecodeTrackBlock(blocks[0].data.substr(0, n), "a", "cut").ok()) << n;
  }
  // Frames out of order in a batch: each sequence's rows by frame, a frame's in output order.
  std::vector<FrameRow> shuffled = {Frame("s", 5, 2), Frame("s", 1, 3)};
  std::swap(shuffled[1].track_rows[0], shuffled[1].track_rows[2]);
  const std::vector<TrackBlock> s = EncodeTrackBlocks(shuffled);
  ASSERT_EQ(s.size(), 1u);
  std::vector<TrackRow> want = shuffled[1].track_rows;
  want.insert(want.end(), shuffled[0].track_rows.begin(), shuffled[0].track_rows.end());
  EXPECT_TRUE(*DecodeTrackBlock(s[0].data, "s", "s") == Stored(want));
}

}  // namespace
}  // namespace cdkf::storage
