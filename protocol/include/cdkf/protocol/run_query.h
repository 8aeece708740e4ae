// The history query of a QueryRunsRequest (its listing form) over any reader of stored runs: the
// one implementation that cdkf-server's handler and the client's read-only `--db FILE` share, so
// that `cdkf runs --where ... --sort ...` answers the same from a server and from a copied file.
//
// The store filters what SQL can (storage::RunFilter: name, preset, status, since, data set,
// tags, owner); this adds the conditions on metrics and configuration keys, the sort and the
// page. A query without conditions sorted by id is paged in the store (LIMIT / OFFSET, and a
// count for the total): a page of 5 of 300,000 runs reads 5 rows and 5 evaluations. Any other
// query scans the store in pages of ids, so that no read holds the store for long.
//
// A condition or sort KEY is one of
//   - a metric of dataset::kSummaryMetrics (samota, amota, ..., recall, precision), in the run's
//     own protocol, or PROTOCOL.METRIC for another (3d.samota, ab3dmot.mota): the stored
//     evaluation's overall summary (the mean over its classes when it has several);
//   - a field of the run: id, frames, iou (numbers); name, preset, dataset, status, created,
//     protocol, note (text); input, the SHA-256 fingerprint of what its evaluation was computed
//     on (server/input_fingerprint.h; text; QueryRunsRequest::dataset of 64 hex digits matches
//     it instead of the data set's name);
//   - tag.KEY: the value of a tag (text);
//   - config.A.B...: a value of the run's configuration (a number, a string or true/false).
// OP is one of >= <= > < == !=. Against a number a value compares as a number; against text as
// text (ISO-8601 times order as text). A run without a value for KEY (no evaluation, no such
// tag) fails every condition on it, and sorts after every run with one.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/protocol/messages.h"
#include "cdkf/status.h"
#include "cdkf/storage/run_store.h"

namespace cdkf::protocol {

// What a listing reads. storage::RunStore has these methods (StoreReader); the server's reader
// adds the failures it has not stored yet. ListRuns honours the whole filter, its page included.
class RunReader {
 public:
  virtual ~RunReader() = default;
  virtual Result<std::vector<storage::RunRow>> ListRuns(const storage::RunFilter& filter) = 0;
  virtual Result<int64_t> CountRuns(const storage::RunFilter& filter) = 0;
  // NotFound when the run has no evaluation.
  virtual Result<std::string> GetEvaluation(int64_t run) = 0;
};

class StoreReader final : public RunReader {
 public:
  explicit StoreReader(storage::RunStore& store) : store_(store) {}
  Result<std::vector<storage::RunRow>> ListRuns(const storage::RunFilter& filter) override {
    return store_.ListRuns(filter);
  }
  Result<int64_t> CountRuns(const storage::RunFilter& filter) override {
    return store_.CountRuns(filter);
  }
  Result<std::string> GetEvaluation(int64_t run) override { return store_.GetEvaluation(run); }

 private:
  storage::RunStore& store_;
};

// One condition "KEY OP VALUE".
struct RunCondition {
  std::string text;  // as given
  std::string key;
  std::string op;                // >= <= > < == !=
  std::string value;             // as given, trimmed
  std::optional<double> number;  // the value as a finite number, when it is one
};
// InvalidArgument "where 'TEXT': ..." naming what is wrong (no operator, an unknown KEY).
Result<RunCondition> ParseRunCondition(const std::string& text);

// A sort "KEY" or "KEY:asc" / "KEY:desc"; InvalidArgument naming it for an unknown KEY.
struct RunSort {
  std::string key = "id";
  bool descending = false;
};
Result<RunSort> ParseRunSort(const std::string& text);

// A column of a listing (QueryRunsRequest::columns, cdkf runs --columns): any KEY of a condition,
// or "tags" (all of a run's tags, "K=V K=V"); metric and field names in any case. The key as the
// reply's values use it; InvalidArgument "column 'TEXT': unknown key ..." naming the valid kinds.
Result<std::string> ParseRunColumn(const std::string& text);
// At most this many columns a listing.
inline constexpr size_t kMaxColumns = 64;

// "KEY" or "KEY=VALUE" of a tag filter; InvalidArgument naming a bad key.
Result<std::pair<std::string, std::optional<std::string>>> ParseTagFilter(const std::string& text);

// The listing answer: the runs `reader` lists under the request's store filters (of `owner`
// only, unless it is ""), that pass every condition, sorted, paged. InvalidArgument for a bad
// tag, where or sort.
Result<QueryRunsReply> AnswerQueryRuns(const QueryRunsRequest& request, RunReader& reader,
                                       const std::string& owner);

}  // namespace cdkf::protocol
