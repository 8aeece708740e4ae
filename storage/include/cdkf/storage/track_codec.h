// How the run store keeps a run's tracks: one block per sequence of a committed batch.
//
// A track's values are kept at the precision of the result files (6 decimals: what `cdkf track`,
// `cdkf export` and AB3DMOT write, and what AB3DMOT's evaluator reads): StoredTrackValue(v) is
// the double of the decimal "%.6f" prints for v, so the export of a stored run is byte for byte
// the files its tracker would have written. A value that 6 decimals cannot hold that way (not
// finite, |v| >= 1e7, or a negative value that prints as "-0.000000") is kept as its exact bit
// pattern. The digits of a double beyond the 6th decimal (below a micrometre) are not kept (the
// sizes of the codings tried: benchmarks/README.md, "Core, evaluation and storage: measurements
// behind the design").
//
// Block encoding (compact_bytes.h), deflated as a whole:
//   varint:version 1; count frames; per frame: zigzag frame (minus the previous frame's, the
//   first minus 0), count tracks; per track, in frame order and each frame's output order:
//   zigzag track id (minus the previous id of its frame), zigzag type; then eight columns (x, y,
//   z, l, w, h, yaw, score), a varint per track: (zigzag(q - p) << 1) with q the value in
//   millionths and p the same track's q in its last frame of the block (0 if none), or 1 and
//   the value's 8-byte bit pattern.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/storage/run_store.h"

namespace cdkf::storage {

// The value the store gives back for a track value v (see above).
double StoredTrackValue(double v);
// `t` with every value as the store gives it back.
TrackRow StoredTrack(TrackRow t);

// The block of `tracks`: rows of one sequence, in frame order, each frame's rows in its output
// order. REQUIRES (checked): all of one sequence, frames not decreasing.
std::string EncodeTrackBlock(const std::vector<const TrackRow*>& tracks);

// A sequence's tracks of one batch as the stores keep them: a row of track_blocks.
struct TrackBlock {
  std::string sequence;
  int first_frame = 0;  // its first and last frame with a track
  int last_frame = 0;
  int64_t tracks = 0;  // [count] rows
  std::string data;    // EncodeTrackBlock
};
// The blocks of `rows` (of any sequences, in any frame order, each frame's rows in its output
// order): one per sequence, in the order the sequences first appear, its rows by frame.
std::vector<TrackBlock> EncodeTrackBlocks(const std::vector<const TrackRow*>& rows);
// The blocks of a batch's frames (their track_rows).
std::vector<TrackBlock> EncodeTrackBlocks(const std::vector<FrameRow>& frames);

// The rows of a block (sequence set to `sequence`, values as StoredTrackValue). Corruption naming
// `what` and the field when the bytes are not such a block.
Result<std::vector<TrackRow>> DecodeTrackBlock(std::string_view block, const std::string& sequence,
                                               const std::string& what);

// GetTracks' pieces, as every store answers it: the rows of a decoded block (only those of
// `frame`, when given) appended to `out`; then all of them by frame, each frame's rows in its
// output order.
void AppendTracks(std::vector<TrackRow> block, std::optional<int> frame,
                  std::vector<TrackRow>* out);
void SortTracksByFrame(std::vector<TrackRow>* tracks);

}  // namespace cdkf::storage
