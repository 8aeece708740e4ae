// How the run store keeps a batch's input frames: content-addressed parts and a manifest.
//
// A frame is cut into parts: one per agent (its pose and detections) and one for its ground
// truth. A part is addressed by the SHA-256 of its canonical encoding, so the same detections
// or labels sent by any run, in any batch, under any path, are one part, stored once and
// counted by the batches that use it (RunStore::CommitBatch; the last run's delete removes it).
// Two runs of the same data share every part; a run on the ego alone shares the ego's parts and
// the labels with a cooperative run on the same frames. The manifest says, per frame, its
// sequence, number and timestamp and which parts make it.
//
// Encodings (compact_bytes.h for varint, zigzag and real; every real is lossless):
//   part (canonical, hashed)  varint:kind, then
//     kind 1 (agent)          real tx, tz, yaw; count n; then n values per column: real x, y,
//                             z, l, w, h, yaw, score; zigzag type; real alpha, x1, y1, x2, y2
//     kind 3 (late agent)     kind 1 with real age after yaw: an agent whose age is not +0
//                             (an in-time agent's part is kind 1, as before ages were kept)
//     kind 2 (ground truth)   count n; zigzag frame, track id; count t, t bytes type names;
//                             varint type index; zigzag truncation, occlusion; real alpha, x1,
//                             y1, x2, y2, x, y, z, l, w, h, yaw, score (each a column of n)
//   stored part               the canonical bytes, deflated
//   manifest (deflated)       varint:version 1; count frames; count sequences, bytes names;
//                             per frame: varint sequence index, zigzag frame, real timestamp,
//                             varint flags (1 has_ground_truth, 2 has a ground-truth part),
//                             count agents, varint part index per agent, [varint part index]
// A decoded frame is bit-for-bit the encoded one (every double's bit pattern, -0 and all).
//
// The encoding of schema versions 2 to 7 (one blob per batch, fixed-width, "CDKF" version 1) is
// read by DecodeLegacyFrames: migration 008 moves every stored input into this one.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/storage/run_input.h"

namespace cdkf::storage {

struct InputPart {
  std::string sha256;  // 32 bytes: the SHA-256 of the part's canonical encoding
  std::string data;    // the canonical encoding, deflated
};

struct EncodedInput {
  std::string manifest;          // deflated
  std::vector<InputPart> parts;  // distinct (no sha256 twice), in the order the manifest counts
  int64_t frames = 0;            // [count] frames it holds
};

// Encodes `frames` (any values: nothing is validated here).
EncodedInput EncodeInput(const std::vector<FrameInput>& frames);

// The frames `manifest` and `parts` (in EncodedInput's order) hold. Corruption naming `what`
// and the field when a part's bytes do not hash to its sha256, when the manifest names a part
// that is not there, or when any encoding is truncated, inflates to another length, announces
// more elements than its bytes hold or carries bytes after its last field.
Result<std::vector<FrameInput>> DecodeInput(std::string_view manifest,
                                            const std::vector<InputPart>& parts,
                                            const std::string& what);

// The legacy encoding (schema versions 2-7): "CDKF" u8:1 and fixed-width little-endian fields.
// Encode is kept for the tests that make an old file; Decode returns Corruption naming the
// byte offset for bytes that are not such an encoding.
std::string EncodeLegacyFrames(const std::vector<FrameInput>& frames);
Result<std::vector<FrameInput>> DecodeLegacyFrames(std::string_view bytes);

// A stored input of schema 2-7 as migration 008 keeps it: decoded and encoded anew, or, when it
// does not decode (a corrupt blob), its bytes as the one part under an empty manifest, so that
// nothing stored is dropped and a replay of its run says why it cannot be replayed.
EncodedInput MigrateLegacyInput(std::string_view bytes);
// What a store gives back for a stored input: DecodeInput of it, or for a kept legacy input (an
// empty manifest) DecodeLegacyFrames' answer on its bytes.
Result<std::vector<FrameInput>> DecodeStoredInput(std::string_view manifest,
                                                  const std::vector<InputPart>& parts,
                                                  const std::string& what);

// The SHA-256 (32 raw bytes) of `bytes`.
std::string Sha256(std::string_view bytes);

}  // namespace cdkf::storage
