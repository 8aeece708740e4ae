#include "history.h"

#include <filesystem>
#include <limits>
#include <ostream>

#include "cdkf/protocol/run_query.h"
#include "cdkf/storage/sqlite_run_store.h"
#include "rpc.h"
#include "service_util.h"

namespace cdkf::client {

namespace {

class ServerHistory final : public History {
 public:
  explicit ServerHistory(std::shared_ptr<Session> session) : session_(std::move(session)) {}
  Result<protocol::QueryRunsReply> Runs(const protocol::QueryRunsRequest& r) override {
    CDKF_ASSIGN_OR_RETURN(protocol::QueryRunsReply reply, session_->Ask(r));
    if (r.listing && !reply.listing) {
      // A server of an earlier version ignored the history filters and the page.
      return Status::Internal(
          "this cdkf-server is of an earlier version: it lists runs by --name, --preset and "
          "--status only (no --tag, --dataset, --where, --sort, --limit, --offset, --since); "
          "upgrade it, or read a copy of its database with --db FILE");
    }
    return reply;
  }
  Result<protocol::SummaryReply> Summary(int64_t run) override {
    return session_->Ask(protocol::SummaryRequest{run});
  }
  Result<protocol::TracksReply> Tracks(const protocol::TracksRequest& r) override {
    return session_->Ask(r);
  }
  Result<std::vector<storage::FrameInput>> Inputs(int64_t run,
                                                  const std::string& sequence) override {
    std::vector<storage::FrameInput> frames;
    protocol::InputsRequest request{run, sequence, 0, protocol::kMaxInputFramesPerReply};
    for (;;) {
      CDKF_ASSIGN_OR_RETURN(protocol::InputsReply page, session_->Ask(request));
      for (storage::FrameInput& f : page.frames) {
        f.sequence = sequence;
        frames.push_back(std::move(f));
      }
      if (page.next < 0) return frames;
      if (page.next <= request.first) {  // a page must move on
        return Status::Internal("cdkf-server's inputs of run " + std::to_string(run) + ": page " +
                                "after frame " + std::to_string(request.first) + " starts at " +
                                std::to_string(page.next));
      }
      request.first = page.next;
    }
  }
  std::string Source() const override { return "cdkf-server"; }

 private:
  std::shared_ptr<Session> session_;
};

// A file's errors are never "no server" (exit 3): an IoError reading it is an error answer.
Status AsAnswer(Status s) {
  if (s.code() == Status::Code::kIoError) return Status::Internal(s.message());
  return s;
}
template <typename T>
Result<T> AsAnswer(Result<T> r) {
  if (!r.ok()) return AsAnswer(r.status());
  return r;
}

class FileHistory final : public History {
 public:
  FileHistory(storage::SqliteRunStore store, std::string path)
      : store_(std::move(store)), path_(std::move(path)) {}
  Result<protocol::QueryRunsReply> Runs(const protocol::QueryRunsRequest& r) override {
    protocol::StoreReader reader(store_);
    protocol::QueryRunsRequest listing = r;
    listing.listing = true;  // a file applies every filter
    return AsAnswer(protocol::AnswerQueryRuns(listing, reader, ""));
  }
  Result<protocol::SummaryReply> Summary(int64_t run) override {
    protocol::SummaryReply reply;
    CDKF_ASSIGN_OR_RETURN(reply.run, AsAnswer(store_.GetRun(run)));
    // As the server: no evaluation yet is a summary without one.
    if (Result<std::string> e = store_.GetEvaluation(run); e.ok()) {
      reply.evaluation_json = std::move(*e);
    }
    return reply;
  }
  Result<protocol::TracksReply> Tracks(const protocol::TracksRequest& r) override {
    std::optional<int> frame;
    if (r.frame >= 0) frame = r.frame;
    CDKF_ASSIGN_OR_RETURN(std::vector<storage::TrackRow> tracks,
                          AsAnswer(storage::GetTracksOrWhy(store_, r.run_id, r.sequence, frame)));
    return protocol::TracksReply{std::move(tracks)};
  }
  Result<std::vector<storage::FrameInput>> Inputs(int64_t run,
                                                  const std::string& sequence) override {
    if (cached_run_ != run) {  // every batch is decoded once for all the run's sequences
      CDKF_ASSIGN_OR_RETURN(cached_, AsAnswer(store_.GetBatches(run)));
      cached_run_ = run;
    }
    int next = -1;
    return storage::InputsOfSequence(cached_, run, sequence, 0, std::numeric_limits<int>::max(),
                                     &next);
  }
  std::string Source() const override { return path_; }

 private:
  storage::SqliteRunStore store_;
  std::string path_;
  int64_t cached_run_ = 0;  // the run whose batches cached_ holds (0: none)
  std::vector<storage::StoredBatch> cached_;
};

}  // namespace

void AddDbOption(CLI::App* cmd, ConnectionArgs& a) {
  cmd->add_option("--db", a.db,
                  "Read this SQLite database file (a cdkf-server's --db, or a copy of one) "
                  "instead of asking a server; it is opened read-only");
}

std::unique_ptr<History> OpenHistory(const ConnectionArgs& a, std::ostream& err, const char* cmd,
                                     int* code) {
  if (!a.db.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(a.db, ec)) {
      err << "cdkf " << cmd << ": --db " << a.db << ": no such database file\n";
      *code = kExitUsage;
      return nullptr;
    }
    storage::OpenOptions options;
    options.read_only = true;
    Result<storage::SqliteRunStore> store = storage::SqliteRunStore::Open(a.db, options);
    if (!store.ok()) {
      err << "cdkf " << cmd << ": --db: " << store.status().message() << "\n";
      *code = kExitUsage;
      return nullptr;
    }
    return std::make_unique<FileHistory>(std::move(*store), a.db);
  }
  std::shared_ptr<Session> session = Connect(a, err, cmd, code);
  if (!session) return nullptr;
  return std::make_unique<ServerHistory>(std::move(session));
}

}  // namespace cdkf::client
