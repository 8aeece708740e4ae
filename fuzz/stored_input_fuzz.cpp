// Fuzz target: what a run store reads back (storage/input_codec.h, storage/track_codec.h) on
// arbitrary bytes, as a damaged or hand-edited database file would give it. The input is cut at
// each "|#|" into a manifest and parts (raw: the target deflates each and addresses it by its
// SHA-256, as a store would, so the fuzzer reaches the decoders behind the hash check). Byte 0
// picks the surface: even, DecodeInput of the manifest and parts; odd, DecodeTrackBlock of the
// whole rest, DecodeLegacyFrames of it, and DecodeStoredInput of it as a kept legacy part.
// Properties: a value or a Corruption, never an exception or a crash; frames decoded re-encode
// to frames that decode bit for bit the same; tracks decoded re-encode (by sequence, by frame)
// to the same rows.
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/storage/input_codec.h"
#include "cdkf/storage/track_codec.h"
#include "compact_bytes.h"  // storage/src: Deflate, as a store's encoder writes it
#include "fuzz_support.h"

namespace {

using namespace cdkf;

void Check(const Status& s) {
  CDKF_FUZZ_CHECK(s.code() == Status::Code::kCorruption, s.ToString());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view all(reinterpret_cast<const char*>(data) + 1, size - 1);
  if ((data[0] & 1) == 0) {
    std::vector<std::string_view> pieces;
    size_t from = 0;
    for (size_t at; (at = all.find("|#|", from)) != std::string_view::npos; from = at + 3)
      pieces.push_back(all.substr(from, at - from));
    pieces.push_back(all.substr(from));
    std::vector<storage::InputPart> parts;
    for (size_t k = 1; k < pieces.size(); ++k)
      parts.push_back({storage::Sha256(pieces[k]), storage::internal::Deflate(pieces[k])});
    Result<std::vector<storage::FrameInput>> frames =
        storage::DecodeInput(storage::internal::Deflate(pieces[0]), parts, "fuzz");
    if (!frames.ok()) {
      Check(frames.status());
      return 0;
    }
    const storage::EncodedInput again = storage::EncodeInput(*frames);
    Result<std::vector<storage::FrameInput>> back =
        storage::DecodeInput(again.manifest, again.parts, "again");
    CDKF_FUZZ_CHECK(back.ok(), back.status().ToString());
    CDKF_FUZZ_CHECK(storage::EncodeLegacyFrames(*back) == storage::EncodeLegacyFrames(*frames),
                    "frames changed on the way back");
    return 0;
  }
  Result<std::vector<storage::TrackRow>> rows =
      storage::DecodeTrackBlock(storage::internal::Deflate(all), "s", "fuzz");
  if (!rows.ok()) {
    Check(rows.status());
  } else {
    std::vector<const storage::TrackRow*> pointers;
    for (const storage::TrackRow& t : *rows) pointers.push_back(&t);
    std::vector<storage::TrackRow> want;
    for (const storage::TrackBlock& b : storage::EncodeTrackBlocks(pointers)) {
      Result<std::vector<storage::TrackRow>> back = storage::DecodeTrackBlock(b.data, "s", "again");
      CDKF_FUZZ_CHECK(back.ok(), back.status().ToString());
      want.insert(want.end(), back->begin(), back->end());
    }
    std::vector<storage::TrackRow> sorted = *rows;
    storage::SortTracksByFrame(&sorted);
    CDKF_FUZZ_CHECK(want.size() == sorted.size(), "rows lost on the way back");
    for (size_t i = 0; i < want.size(); ++i) {
      const storage::TrackRow s = storage::StoredTrack(sorted[i]);
      CDKF_FUZZ_CHECK(
          want[i].frame == s.frame && want[i].track_id == s.track_id && want[i].type == s.type,
          "a row changed on the way back");
    }
  }
  Result<std::vector<storage::FrameInput>> legacy = storage::DecodeLegacyFrames(all);
  if (!legacy.ok()) Check(legacy.status());
  Result<std::vector<storage::FrameInput>> kept = storage::DecodeStoredInput(
      "", {{storage::Sha256(all), storage::internal::Deflate(all)}}, "fuzz");
  if (!kept.ok()) Check(kept.status());
  return 0;
}
