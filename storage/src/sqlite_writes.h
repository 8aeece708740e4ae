// The SQLite store's inserts of a batch's input and tracks, inside a write transaction: what
// CommitBatch writes and the migration to stored-once inputs and track blocks (schema version 8)
// writes of the rows it moves. Internal to storage/.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/storage/input_codec.h"
#include "cdkf/storage/track_codec.h"
#include "sqlite_statement.h"

namespace cdkf::storage::internal {

// A batch's input, its parts (each stored unless a batch of some run stored it already;
// batch_parts counts it) and its manifest.
Status InsertInput(sqlite3* db, StatementCache& cache, int64_t run, int64_t batch,
                   const EncodedInput& input, const std::string& what);

// A batch's tracks, a block per sequence.
Status InsertTrackBlocks(sqlite3* db, StatementCache& cache, int64_t run, int64_t batch,
                         const std::vector<TrackBlock>& blocks, const std::string& what);

}  // namespace cdkf::storage::internal
