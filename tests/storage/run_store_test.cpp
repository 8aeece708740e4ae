// Tests of the SQLite run store against a real database file in a temporary directory.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/storage/checkpointer.h"
#include "cdkf/storage/sqlite_run_store.h"
#include "run_store_rows.h"
#include "test_env.h"

namespace cdkf::storage {
namespace {

using testing::TempDir;

// Reads the 4-byte big-endian integer at `offset` of a file (the SQLite header keeps
// user_version at offset 60).
uint32_t ReadBigEndian32(const std::string& path, std::streamoff offset) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(offset);
  unsigned char b[4] = {0, 0, 0, 0};
  in.read(reinterpret_cast<char*>(b), 4);
  return (uint32_t{b[0]} << 24) | (uint32_t{b[1]} << 16) | (uint32_t{b[2]} << 8) | b[3];
}

void WriteBigEndian32(const std::string& path, std::streamoff offset, uint32_t v) {
  std::fstream io(path, std::ios::binary | std::ios::in | std::ios::out);
  io.seekp(offset);
  const unsigned char b[4] = {static_cast<unsigned char>(v >> 24),
                              static_cast<unsigned char>(v >> 16),
                              static_cast<unsigned char>(v >> 8), static_cast<unsigned char>(v)};
  io.write(reinterpret_cast<const char*>(b), 4);
}

constexpr std::streamoff kUserVersionOffset = 60;

SqliteRunStore OpenOrDie(const std::string& path) {
  Result<SqliteRunStore> store = SqliteRunStore::Open(path);
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  if (!store.ok()) std::abort();
  return std::move(store).value();
}

TEST(RunStoreTest, OpenCreatesSchemaAtTheNewestUserVersion) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  EXPECT_EQ(SqliteRunStore::KnownSchemaVersion(), 8);
  {
    SqliteRunStore store = OpenOrDie(path);
    Result<std::vector<RunRow>> runs = store.ListRuns();
    ASSERT_TRUE(runs.ok()) << runs.status().ToString();
    EXPECT_TRUE(runs->empty());
  }
  ASSERT_TRUE(std::filesystem::exists(path));
  EXPECT_EQ(ReadBigEndian32(path, kUserVersionOffset), 8u);
  // Reopening an up-to-date file applies nothing and succeeds.
  SqliteRunStore again = OpenOrDie(path);
  EXPECT_EQ(ReadBigEndian32(path, kUserVersionOffset), 8u);
}

TEST(RunStoreTest, RunsLeftRunningBecomeInterruptedOnReopen) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  int64_t left_running = 0, completed = 0;
  {
    SqliteRunStore store = OpenOrDie(path);
    left_running = *store.BeginRun(SampleInfo("crashed"));
    completed = *store.BeginRun(SampleInfo("done"));
    ASSERT_TRUE(store.CommitBatch(left_running, 0, {Frame("0000", 0, 1)}).ok());
    ASSERT_TRUE(store.FinishRun(completed, RunStatus::kComplete, "{}").ok());
  }
  SqliteRunStore store = OpenOrDie(path);
  Result<RunRow> crashed = store.GetRun(left_running);
  ASSERT_TRUE(crashed.ok());
  EXPECT_EQ(crashed->status, RunStatus::kInterrupted);
  EXPECT_EQ(crashed->frames, 1);  // committed frames survive
  EXPECT_EQ(crashed->finished, "");
  EXPECT_EQ(store.GetRun(completed)->status, RunStatus::kComplete);
}

TEST(RunStoreTest, OpeningAGarbageFileNamesThePath) {
  TempDir dir;
  const std::string path = dir.File("not-a-database.db");
  {
    std::ofstream out(path, std::ios::binary);
    for (int i = 0; i < 200; ++i) out << "this is not an SQLite file, just text. ";
  }
  Result<SqliteRunStore> store = SqliteRunStore::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_NE(store.status().message().find(path), std::string::npos) << store.status().ToString();
  EXPECT_NE(store.status().message().find("not a database"), std::string::npos)
      << store.status().ToString();
}

TEST(RunStoreTest, OpeningInAMissingFolderNamesThePath) {
  TempDir dir;
  const std::string path = dir.File("no/such/folder/runs.db");
  Result<SqliteRunStore> store = SqliteRunStore::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_NE(store.status().message().find(path), std::string::npos) << store.status().ToString();
}

TEST(RunStoreTest, NewerUserVersionIsRefused) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  { SqliteRunStore store = OpenOrDie(path); }
  // The last connection checkpointed and removed the WAL, so the header is the whole truth.
  ASSERT_FALSE(std::filesystem::exists(path + "-wal"));
  WriteBigEndian32(path, kUserVersionOffset, 99);
  Result<SqliteRunStore> store = SqliteRunStore::Open(path);
  ASSERT_FALSE(store.ok());
  const std::string& msg = store.status().message();
  EXPECT_NE(msg.find("99"), std::string::npos) << msg;
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
}

TEST(RunStoreTest, ThousandFramesOfTwentyTracksInBatches) {
  TempDir dir;
  SqliteRunStore store = OpenOrDie(dir.File("runs.db"));
  const int64_t run = *store.BeginRun(SampleInfo());
  constexpr int kFrames = 1000, kTracks = 20, kBatch = 100;
  for (int b = 0; b < kFrames / kBatch; ++b) {
    std::vector<FrameRow> batch;
    for (int i = 0; i < kBatch; ++i) batch.push_back(Frame("0000", b * kBatch + i, kTracks));
    Result<RunStore::CommitResult> r = store.CommitBatch(run, b, batch);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(store.GetRun(run)->frames, (b + 1) * kBatch);
  }
  EXPECT_EQ(store.GetRun(run)->frames, kFrames);
  EXPECT_EQ(store.GetFrames(run, "0000")->size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(store.GetTracks(run, "0000")->size(), static_cast<size_t>(kFrames * kTracks));
  EXPECT_EQ(store.GetTracks(run, "0000", 500)->size(), static_cast<size_t>(kTracks));
}

TEST(RunStoreTest, RunStatusNamesRoundTrip) {
  for (RunStatus s :
       {RunStatus::kRunning, RunStatus::kComplete, RunStatus::kFailed, RunStatus::kInterrupted}) {
    Result<RunStatus> parsed = ParseRunStatus(RunStatusName(s));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, s);
  }
  EXPECT_FALSE(ParseRunStatus("done").ok());
}

TEST(RunStoreTest, MovedStoreKeepsTheConnection) {
  TempDir dir;
  SqliteRunStore a = OpenOrDie(dir.File("runs.db"));
  const int64_t run = *a.BeginRun(SampleInfo());
  SqliteRunStore b = std::move(a);
  EXPECT_TRUE(b.GetRun(run).ok());
}

// The text of a schema file of the source tree (data/sample lives at the source root).
std::string SchemaFile(const std::string& name) {
  std::ifstream in(std::string(CDKF_SAMPLE_DIR) + "/../../schema/sql/sqlite/" + name);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Creates a database at `path` with the schema files `files` applied (as an older build left
// it) and runs `rows` (SQL) in it.
void CreateOldDatabase(const std::string& path, const std::vector<std::string>& files,
                       const std::string& rows) {
  std::string schema;
  for (const std::string& f : files) {
    const std::string text = SchemaFile(f);
    ASSERT_FALSE(text.empty()) << f;
    schema += text;
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, (schema + rows).c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
      << sqlite3_errmsg(db);
  sqlite3_close(db);
}

// A run row as an older build stored it.
constexpr const char* kOldRun =
    "INSERT INTO runs (name, preset, config_json, dataset, protocol, iou, software_version, "
    "status, created, frames) VALUES ('old', 'cdkf', '{}', 'd', '3d', 0.25, 'v1', "
    "'interrupted', '2026-01-01T00:00:00.000Z', 1);";

TEST(RunStoreTest, MigratesAVersion1DatabaseKeepingItsRuns) {
  TempDir dir;
  const std::string path = dir.File("v1.db");
  CreateOldDatabase(
      path, {"001_initial.sql"},
      std::string(kOldRun) + "INSERT INTO batches VALUES (1, 0, 1, '2026-01-01T00:00:00.000Z');");
  EXPECT_EQ(ReadBigEndian32(path, kUserVersionOffset), 1u);
  {
    SqliteRunStore store = OpenOrDie(path);
    Result<std::vector<StoredBatch>> batches = store.GetBatches(1);
    ASSERT_TRUE(batches.ok()) << batches.status().ToString();
    ASSERT_EQ(batches->size(), 1u);
    EXPECT_FALSE((*batches)[0].has_input);  // committed before inputs were kept
    EXPECT_EQ(store.GetRun(1)->info.name, "old");
  }
  EXPECT_EQ(ReadBigEndian32(path, kUserVersionOffset), 8u);  // checkpointed on close
}

// Version 3 moves the inputs of version 2's batches into batch_inputs, byte for byte; batches
// without an input keep none, and the file stays consistent (foreign keys, integrity).
TEST(RunStoreTest, MigratesAVersion2DatabaseMovingTheInputsOutOfBatches) {
  TempDir dir;
  const std::string path = dir.File("v2.db");
  // A batch input as version 2 stored it: the legacy encoding of its frame.
  const std::vector<FrameInput> input = Input("0000", 0, 1);
  const std::string hex = Hex(EncodeLegacyFrames(input));
  CreateOldDatabase(
      path, {"001_initial.sql", "002_batch_inputs.sql"},
      std::string(kOldRun) + "INSERT INTO batches VALUES (1, 0, 1, '2026-01-01T00:00:00.000Z', X'" +
          hex +
          "');"
          "INSERT INTO batches VALUES (1, 1, 1, '2026-01-01T00:00:00.000Z', NULL);"
          "INSERT INTO frames VALUES (1, 0, '0000', 0, 3, 2, 1, 1, 0, 0, 0, 0.5);"
          "INSERT INTO frames VALUES (1, 1, '0000', 1, 3, 2, 1, 1, 0, 0, 0, 0.5);"
          "INSERT INTO tracks VALUES (1, '0000', 0, 7, 1, 2, 3, 4, 2, 1.5, 0.1, 0.9);");
  EXPECT_EQ(ReadBigEndian32(path, kUserVersionOffset), 2u);
  {
    SqliteRunStore store = OpenOrDie(path);
    Result<std::vector<StoredBatch>> batches = store.GetBatches(1);
    ASSERT_TRUE(batches.ok()) << batches.status().ToString();
    ASSERT_EQ(batches->size(), 2u);
    EXPECT_TRUE((*batches)[0].has_input);
    EXPECT_TRUE(SameFrames((*batches)[0].input, input));  // moved into parts (008), bit for bit
    EXPECT_FALSE((*batches)[1].has_input);
    EXPECT_EQ(store.GetTracks(1, "0000")->size(), 1u);
    EXPECT_EQ(*store.IntegrityCheck(), "ok");
    // The run continues under the newest version (6), without an owner or credential.
    EXPECT_EQ(store.GetRun(1)->info.owner, "");
    EXPECT_EQ(store.GetRun(1)->info.credential_sha256, "");
    ASSERT_TRUE(store.ReopenRun(1).ok());
    ASSERT_TRUE(store.CommitBatch(1, 2, {Frame("0000", 2, 2)}, Input("0000", 2, 1)).ok());
    EXPECT_TRUE(SameFrames((*store.GetBatches(1))[2].input, Input("0000", 2, 1)));
  }
  EXPECT_EQ(ReadBigEndian32(path, kUserVersionOffset), 8u);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  auto rows = [&](const char* sql) {
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql, -1, &st, nullptr), SQLITE_OK) << sql;
    int n = 0;
    while (sqlite3_step(st) == SQLITE_ROW) ++n;
    sqlite3_finalize(st);
    return n;
  };
  EXPECT_EQ(rows("PRAGMA foreign_key_check"), 0);
  EXPECT_EQ(rows("SELECT 1 FROM pragma_table_info('batches') WHERE name = 'input'"), 0);
  EXPECT_EQ(rows("SELECT 1 FROM batch_inputs"), 2);
  // The first frame's two agents and labels; the later batch's frame has the same detections
  // (Input's values depend on the frame's place in its batch) and labels of its own frame.
  EXPECT_EQ(rows("SELECT 1 FROM input_objects"), 4);
  EXPECT_EQ(rows("SELECT 1 FROM input_objects WHERE refs = 2"), 2);
  sqlite3_close(db);
}

// Version 6 rebuilds `runs` with AUTOINCREMENT (issue 30: a deleted run's id went to the next
// run). A file of version 5 keeps every row of every table (dropping the old `runs` with foreign
// keys on would have deleted them all), its next id follows the largest it held, a deleted
// newest id is not given again, and the file opens for --db readers, whose schema check wants
// exactly what a fresh file has.
TEST(RunStoreTest, MigratesAVersion5DatabaseToIdsThatAreNeverReused) {
  TempDir dir;
  const std::string path = dir.File("v5.db");
  CreateOldDatabase(
      path,
      {"001_initial.sql", "002_batch_inputs.sql", "003_batch_inputs_table.sql", "004_run_owner.sql",
       "005_run_history.sql"},
      std::string(kOldRun) + kOldRun + kOldRun +
          "UPDATE runs SET owner = 'identity:alice', note = 'n' || id, "
          "client_version = 'c', source_commit = 'abc', evaluation_json = '{}' WHERE id = 2;"
          "INSERT INTO run_tags VALUES (2, 'paper', 'fig3');"
          "INSERT INTO run_tags VALUES (3, 'k', 'v');"
          "INSERT INTO batches VALUES (2, 0, 1, '2026-01-01T00:00:00.000Z');"
          "INSERT INTO batch_inputs VALUES (2, 0, X'00ff');"
          "INSERT INTO frames VALUES (2, 0, '0000', 0, 3, 2, 1, 1, 0, 0, 0, 0.5);"
          "INSERT INTO tracks VALUES (2, '0000', 0, 7, 1, 2, 3, 4, 2, 1.5, 0.1, 0.9, 0, 2);");
  EXPECT_EQ(ReadBigEndian32(path, kUserVersionOffset), 5u);
  {
    SqliteRunStore store = OpenOrDie(path);
    Result<RunRow> two = store.GetRun(2);
    ASSERT_TRUE(two.ok()) << two.status().ToString();
    EXPECT_EQ(two->info.owner, "identity:alice");
    EXPECT_EQ(two->info.note, "n2");
    EXPECT_EQ(two->info.source_commit, "abc");
    EXPECT_EQ(two->info.tags.at("paper"), "fig3");
    EXPECT_EQ(*store.GetEvaluation(2), "{}");
    // An input that was not a frame encoding: kept, and a replay is told why it cannot be one.
    Result<std::vector<StoredBatch>> kept = store.GetBatches(2);
    ASSERT_FALSE(kept.ok());
    EXPECT_EQ(kept.status().code(), Status::Code::kCorruption);
    EXPECT_NE(kept.status().message().find("batch 0: the input stored by a version before "
                                           "schema 8"),
              std::string::npos)
        << kept.status().ToString();
    EXPECT_EQ(store.GetFrames(2, "0000")->size(), 1u);
    EXPECT_EQ(store.GetTracks(2, "0000")->size(), 1u);
    EXPECT_EQ(*store.IntegrityCheck(), "ok");
    // Foreign keys are on again after the migration: deleting a run deletes what hangs off it.
    ASSERT_TRUE(store.DeleteRun(3).ok());
    const int64_t fourth = *store.BeginRun(SampleInfo("fourth"));
    EXPECT_EQ(fourth, 4);  // after the largest id the file held, not after the largest left
    ASSERT_TRUE(store.FinishRun(fourth, RunStatus::kComplete, "{}").ok());
    ASSERT_TRUE(store.DeleteRun(fourth).ok());
    EXPECT_EQ(*store.BeginRun(SampleInfo("fifth")), 5);
  }
  EXPECT_EQ(ReadBigEndian32(path, kUserVersionOffset), 8u);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  auto rows = [&](const char* sql) {
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql, -1, &st, nullptr), SQLITE_OK) << sql;
    int n = 0;
    while (sqlite3_step(st) == SQLITE_ROW) ++n;
    sqlite3_finalize(st);
    return n;
  };
  EXPECT_EQ(rows("PRAGMA foreign_key_check"), 0);
  EXPECT_EQ(rows("SELECT 1 FROM run_tags WHERE run_id = 3"), 0);  // deleted with its run
  EXPECT_EQ(rows("SELECT 1 FROM run_tags WHERE run_id = 2"), 1);
  EXPECT_EQ(rows("SELECT 1 FROM sqlite_schema WHERE name = 'runs_by_status'"), 1);
  sqlite3_close(db);

  OpenOptions read_only;
  read_only.read_only = true;
  Result<SqliteRunStore> reader = SqliteRunStore::Open(path, read_only);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_EQ(reader->GetRun(2)->info.note, "n2");
}

TEST(RunStoreTest, BatchInputsAreStoredWithTheirBatchExactly) {
  TempDir dir;
  SqliteRunStore store = OpenOrDie(dir.File("runs.db"));
  const int64_t run = *store.BeginRun(SampleInfo());
  const std::vector<FrameInput> input0 = Input("0000", 0, 1), input1 = Input("0000", 1, 2);
  ASSERT_TRUE(store.CommitBatch(run, 0, {Frame("0000", 0, 1)}, input0).ok());
  ASSERT_TRUE(store.CommitBatch(run, 1, {Frame("0000", 1, 1), Frame("0000", 2, 1)}, input1).ok());
  ASSERT_TRUE(store.CommitBatch(run, 2, {Frame("0000", 3, 1)}).ok());  // no input given
  // A resent batch keeps the first input.
  ASSERT_EQ(*store.CommitBatch(run, 1, {}, Input("0000", 1, 2, 9)),
            RunStore::CommitResult::kAlreadyCommitted);
  Result<std::vector<StoredBatch>> b = store.GetBatches(run);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(b->size(), 3u);
  EXPECT_EQ((*b)[0].batch, 0);
  EXPECT_EQ((*b)[0].frames, 1);
  EXPECT_TRUE((*b)[0].has_input);
  EXPECT_TRUE(SameFrames((*b)[0].input, input0));
  EXPECT_EQ((*b)[1].frames, 2);
  EXPECT_TRUE(SameFrames((*b)[1].input, input1));
  EXPECT_FALSE((*b)[2].has_input);
  EXPECT_EQ(store.GetBatches(run + 100).status().code(), Status::Code::kNotFound);
}

TEST(RunStoreTest, OnlyInterruptedOrFailedRunsReopen) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  int64_t crashed = 0, failed = 0, complete = 0, running = 0;
  {
    SqliteRunStore store = OpenOrDie(path);
    crashed = *store.BeginRun(SampleInfo("crashed"));
    ASSERT_TRUE(store.CommitBatch(crashed, 0, {Frame("0000", 0, 1)}).ok());
  }
  SqliteRunStore store = OpenOrDie(path);  // crashed is now interrupted
  failed = *store.BeginRun(SampleInfo("failed"));
  ASSERT_TRUE(store.FinishRun(failed, RunStatus::kFailed, R"({"error":"disk full"})").ok());
  complete = *store.BeginRun(SampleInfo("complete"));
  ASSERT_TRUE(store.FinishRun(complete, RunStatus::kComplete, "{}").ok());
  running = *store.BeginRun(SampleInfo("running"));

  for (int64_t run : {crashed, failed}) {
    ASSERT_TRUE(store.ReopenRun(run).ok()) << run;
    Result<RunRow> row = store.GetRun(run);
    EXPECT_EQ(row->status, RunStatus::kRunning);
    EXPECT_EQ(row->finished, "");
    EXPECT_EQ(store.GetEvaluation(run).status().code(), Status::Code::kNotFound);
  }
  EXPECT_EQ(store.GetRun(crashed)->frames, 1);
  // The reopened run takes its next batch; a batch committed before stays committed.
  EXPECT_EQ(*store.CommitBatch(crashed, 0, {}), RunStore::CommitResult::kAlreadyCommitted);
  EXPECT_EQ(*store.CommitBatch(crashed, 1, {Frame("0000", 1, 1)}),
            RunStore::CommitResult::kCommitted);
  for (int64_t run : {complete, running}) {
    Status s = store.ReopenRun(run);
    EXPECT_EQ(s.code(), Status::Code::kInvalidArgument);
    EXPECT_NE(s.message().find("only an interrupted or failed run"), std::string::npos)
        << s.ToString();
  }
  EXPECT_EQ(store.ReopenRun(999).code(), Status::Code::kNotFound);
}

// A row the database refuses inside a multi-row INSERT (a frame stored by an earlier batch: a
// batch's own duplicates are refused before, run_store.h ValidateBatch): the error names that row,
// not its chunk, and the batch leaves nothing behind.
TEST(RunStoreTest, ABadRowInsideAChunkIsNamedAndTheBatchRollsBack) {
  TempDir dir;
  SqliteRunStore store = OpenOrDie(dir.File("runs.db"));
  const int64_t run = *store.BeginRun(SampleInfo());
  ASSERT_TRUE(store.CommitBatch(run, 0, {Frame("0000", 4, 1)}).ok());
  // 8 frames in one 8-row statement; the fifth (0000/4) is stored already.
  std::vector<FrameRow> frames;
  for (int i = 0; i < 8; ++i) frames.push_back(Frame("0000", i, 3));
  Result<RunStore::CommitResult> r = store.CommitBatch(run, 1, frames);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("insert frame 0000/4:"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("UNIQUE constraint failed"), std::string::npos);
  EXPECT_EQ(store.GetRun(run)->frames, 1);
  EXPECT_EQ(store.GetFrames(run, "0000")->size(), 1u);
  EXPECT_EQ(store.GetTracks(run, "0000")->size(), 1u);
  EXPECT_EQ(store.GetBatches(run)->size(), 1u);
  // The corrected batch commits.
  frames.erase(frames.begin() + 4);
  EXPECT_TRUE(store.CommitBatch(run, 1, frames).ok());
  EXPECT_EQ(store.GetTracks(run, "0000")->size(), 22u);
}

// Commits batches of 10 frames of 20 tracks (and about 2,000 bytes of input) to `run` until one is
// refused, at most 1,000; returns the refusal (OK if none) and counts the batches committed.
Status CommitUntilRefused(SqliteRunStore& store, int64_t run, int* committed) {
  for (int b = 0; b < 1000; ++b) {
    std::vector<FrameRow> batch;
    for (int i = 0; i < 10; ++i) batch.push_back(Frame("0000", b * 10 + i, 20));
    Result<RunStore::CommitResult> r =
        store.CommitBatch(run, b, batch, BulkyInput("0000", b * 10, 10, 2000, b));
    if (!r.ok()) return r.status();
    ++*committed;
  }
  return Status::Ok();
}

TEST(RunStoreTest, SizeLimitFailsLikeAFullDiskAndKeepsWhatWasCommitted) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  OpenOptions options;
  options.max_size_bytes = 256 * 1024;
  Result<SqliteRunStore> opened = SqliteRunStore::Open(path, options);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  SqliteRunStore store = std::move(opened).value();
  const int64_t run = *store.BeginRun(SampleInfo());
  int committed = 0;
  const Status failure = CommitUntilRefused(store, run, &committed);
  ASSERT_FALSE(failure.ok()) << "256 KiB never filled";
  EXPECT_GT(committed, 0);
  EXPECT_EQ(failure.code(), Status::Code::kIoError);
  EXPECT_NE(failure.message().find("database or disk is full"), std::string::npos)
      << failure.ToString();
  EXPECT_NE(failure.message().find("commit batch " + std::to_string(committed)), std::string::npos)
      << failure.ToString();
  // The failed batch left nothing; the ones before are whole.
  EXPECT_EQ(store.GetRun(run)->frames, committed * 10);
  EXPECT_EQ(store.GetBatches(run)->size(), static_cast<size_t>(committed));
  EXPECT_EQ(store.GetTracks(run, "0000")->size(), static_cast<size_t>(committed * 10 * 20));
  EXPECT_EQ(*store.IntegrityCheck(), "ok");
  // Marking the run failed still works when full (an in-place update of one row).
  EXPECT_TRUE(store.FinishRun(run, RunStatus::kFailed, R"({"error":"full"})").ok());
  EXPECT_LE(static_cast<int64_t>(std::filesystem::file_size(path)), options.max_size_bytes);
  options.max_size_bytes = -1;
  EXPECT_EQ(SqliteRunStore::Open(path, options).status().code(), Status::Code::kInvalidArgument);
}

// The limit counts the write-ahead log: with the automatic checkpoint off (as the server runs,
// its checkpointer can be held up by readers) the WAL grows while the file does not.
TEST(RunStoreTest, SizeLimitCountsTheWriteAheadLog) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  OpenOptions options;
  options.max_size_bytes = 1024 * 1024;
  options.auto_checkpoint = false;
  Result<SqliteRunStore> opened = SqliteRunStore::Open(path, options);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  SqliteRunStore store = std::move(opened).value();
  const int64_t run = *store.BeginRun(SampleInfo());
  int committed = 0;
  const Status failure = CommitUntilRefused(store, run, &committed);
  ASSERT_FALSE(failure.ok()) << "1 MiB never filled";
  EXPECT_EQ(failure.code(), Status::Code::kIoError);
  EXPECT_NE(failure.message().find("database or disk is full: the database file ("),
            std::string::npos)
      << failure.ToString();
  EXPECT_NE(failure.message().find("write-ahead log"), std::string::npos) << failure.ToString();
  const int64_t db_bytes = static_cast<int64_t>(std::filesystem::file_size(path));
  const int64_t wal_bytes = static_cast<int64_t>(std::filesystem::file_size(path + "-wal"));
  EXPECT_LT(db_bytes, options.max_size_bytes) << "the WAL, not the file, reached the limit";
  // Past the limit by at most the last batch (about 70 KB of rows and input here).
  EXPECT_LE(db_bytes + wal_bytes, options.max_size_bytes + 128 * 1024);
  EXPECT_GE(db_bytes + wal_bytes, options.max_size_bytes);
  // Nothing is begun either; a resent batch is still acknowledged, and a run can still fail.
  EXPECT_NE(store.BeginRun(SampleInfo()).status().message().find("database or disk is full"),
            std::string::npos);
  std::vector<FrameRow> first;
  for (int i = 0; i < 10; ++i) first.push_back(Frame("0000", i, 20));
  Result<RunStore::CommitResult> again =
      store.CommitBatch(run, 0, first, BulkyInput("0000", 0, 10, 2000, 0));
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ(*again, RunStore::CommitResult::kAlreadyCommitted);
  EXPECT_TRUE(store.FinishRun(run, RunStatus::kFailed, R"({"error":"full"})").ok());
  EXPECT_EQ(store.GetRun(run)->frames, committed * 10);
}

// One server per database: an exclusive open holds the database's lock, a second exclusive open
// is refused naming the holder and changes nothing (a running run stays running), and the lock
// goes with the store.
TEST(RunStoreTest, AnExclusiveOpenKeepsASecondServerOut) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  OpenOptions exclusive;
  exclusive.exclusive = true;
  std::optional<SqliteRunStore> first;
  {
    Result<SqliteRunStore> opened = SqliteRunStore::Open(path, exclusive);
    ASSERT_TRUE(opened.ok()) << opened.status().ToString();
    first.emplace(std::move(*opened));
  }
  const int64_t run = *first->BeginRun(SampleInfo());
  Result<SqliteRunStore> second = SqliteRunStore::Open(path, exclusive);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), Status::Code::kIoError);
  const std::string& why = second.status().message();
  EXPECT_NE(why.find(path + " is in use by another cdkf-server (host "), std::string::npos) << why;
  EXPECT_NE(why.find("pid " + std::to_string(::getpid()) + ", since 20"), std::string::npos) << why;
  EXPECT_NE(why.find("a database has one server at a time"), std::string::npos) << why;
  EXPECT_EQ(first->GetRun(run)->status, RunStatus::kRunning) << "the refused open changed it";
  first.reset();  // the first server goes: the next may open, and marks the run interrupted
  Result<SqliteRunStore> third = SqliteRunStore::Open(path, exclusive);
  ASSERT_TRUE(third.ok()) << third.status().ToString();
  EXPECT_EQ(third->GetRun(run)->status, RunStatus::kInterrupted);
}

TEST(RunStoreTest, BeforeCommitHookRunsInsideTheTransaction) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  SqliteRunStore store = OpenOrDie(path);
  const int64_t run = *store.BeginRun(SampleInfo());
  std::vector<std::pair<int64_t, int64_t>> calls;
  int64_t frames_seen_by_reader = -1;
  store.SetBeforeCommitHookForTesting([&](int64_t r, int64_t b) {
    calls.emplace_back(r, b);
    // Another connection does not see the batch before COMMIT.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT count(*) FROM frames", -1, &st, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    frames_seen_by_reader = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
  });
  ASSERT_TRUE(store.CommitBatch(run, 0, {Frame("0000", 0, 1), Frame("0000", 1, 1)}).ok());
  ASSERT_EQ(calls.size(), 1u);
  EXPECT_EQ(calls[0], std::make_pair(run, int64_t{0}));
  EXPECT_EQ(frames_seen_by_reader, 0);
  EXPECT_EQ(store.GetRun(run)->frames, 2);
  ASSERT_TRUE(store.CommitBatch(run, 0, {}).ok());  // already committed: no hook
  EXPECT_EQ(calls.size(), 1u);
}

}  // namespace
}  // namespace cdkf::storage

namespace cdkf::storage {
namespace {

// A writer as the server opens it (no automatic checkpoint).
SqliteRunStore OpenWithoutAutoCheckpoint(const std::string& path) {
  OpenOptions manual;
  manual.auto_checkpoint = false;
  Result<SqliteRunStore> store = SqliteRunStore::Open(path, manual);
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  return std::move(*store);
}

// Batches [from, to) of 8 frames with 12 tracks each and a 30 KB input of its own (about a real
// batch before inputs were stored once).
void CommitBatches(RunStore& store, int64_t run, int from, int to) {
  for (int b = from; b < to; ++b) {
    std::vector<FrameRow> batch;
    for (int i = 0; i < 8; ++i) batch.push_back(Frame("0000", b * 8 + i, 12));
    ASSERT_TRUE(store.CommitBatch(run, b, batch, BulkyInput("0000", b * 8, 8, 30000, b)).ok());
  }
}

// Without the automatic checkpoint the WAL keeps every committed page until Checkpoint() copies
// them into the database from a second connection, while the writer goes on committing; the
// data is the same either way.
TEST(RunStoreTest, BackgroundCheckpointCopiesTheWalWithoutTheWriter) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  SqliteRunStore writer = OpenWithoutAutoCheckpoint(path);
  SqliteRunStore checkpointer = OpenWithoutAutoCheckpoint(path);
  const int64_t run = *writer.BeginRun(SampleInfo());
  CommitBatches(writer, run, 0, 60);
  // 60 batches of ~35 KB are well past SQLite's 1,000-page automatic checkpoint.
  Result<CheckpointResult> c = checkpointer.Checkpoint();
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_GT(c->wal_frames, 1000) << "the WAL was checkpointed automatically";
  EXPECT_EQ(c->checkpointed_frames, c->wal_frames);
  // The writer goes on after the checkpoint; everything reads back from a fresh connection.
  ASSERT_TRUE(
      writer.CommitBatch(run, 60, {Frame("0000", 480, 12)}, BulkyInput("0000", 480, 1, 30000, 60))
          .ok());
  SqliteRunStore reader = OpenOrDie(path);
  EXPECT_EQ(reader.GetRun(run)->frames, 481);
  EXPECT_EQ(reader.GetTracks(run, "0000")->size(), 481u * 12u);
  EXPECT_EQ(reader.GetBatches(run)->size(), 61u);
  EXPECT_EQ(*reader.IntegrityCheck(), "ok");
}

// Checkpoints every 2 ms, restarts past 256 WAL pages: many of both in a short test.
CheckpointerOptions FastCheckpoints() {
  CheckpointerOptions options;
  options.interval = std::chrono::milliseconds(2);
  options.restart_pages = 256;
  return options;
}

// The server's arrangement on `path`: a writer without the automatic checkpoint and a
// background checkpointer (`options`) sharing the writer's WriterGate.
std::pair<Result<SqliteRunStore>, Result<std::unique_ptr<BackgroundCheckpointer>>>
GatedWriterAndCheckpointer(const std::string& path, CheckpointerOptions options) {
  OpenOptions open;
  open.auto_checkpoint = false;
  open.writer_gate = std::make_shared<WriterGate>();
  Result<SqliteRunStore> writer = SqliteRunStore::Open(path, open);
  if (!writer.ok()) {
    const Status failed = writer.status();
    return {std::move(writer), failed};
  }
  options.writer_gate = open.writer_gate;
  return {std::move(writer), BackgroundCheckpointer::Start(path, options)};
}

// The server's arrangement: a writer without the automatic checkpoint sharing its WriterGate
// with a background checkpointer. The writer commits back to back, so passive checkpoints alone
// never let the WAL restart, and a RESTART through SQLite's busy handler alone waits until the
// writer stops (it did, at the stop that added the gate: the WAL grew to 10,000 pages). With the
// gate the restarts land between commits and the WAL stays bounded however long the writer goes
// on: it writes until it has put at least four times the largest WAL through it, which an
// unbounded WAL never allows (the cap fails the test), and nothing is lost.
TEST(BackgroundCheckpointerTest, KeepsTheWalBoundedWhileTheWriterCommits) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  CheckpointerOptions options = FastCheckpoints();
  options.restart_max_wait = std::chrono::milliseconds(10);  // never quiet: forced after 10 ms
  auto [writer, checkpointer] = GatedWriterAndCheckpointer(path, options);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  ASSERT_TRUE(checkpointer.ok()) << checkpointer.status().ToString();
  const int64_t run = *writer->BeginRun(SampleInfo());
  // Each batch writes at least its 30,000-byte input: 7 pages of 4,096 bytes.
  constexpr int64_t kPagesPerBatchAtLeast = 30000 / 4096;
  constexpr int kStep = 50;
  constexpr int kMaxBatches = 8000;
  int batches = 0;
  while (batches < kMaxBatches) {
    CommitBatches(*writer, run, batches, batches + kStep);
    batches += kStep;
    const BackgroundCheckpointer::Stats now = (*checkpointer)->stats();
    if (batches >= 600 && now.restarts >= 3 &&
        batches * kPagesPerBatchAtLeast >= 4 * now.largest_wal_pages) {
      break;
    }
  }
  const BackgroundCheckpointer::Stats stats = (*checkpointer)->stats();
  const int64_t largest = stats.largest_wal_pages;
  const int64_t restarts = stats.restarts;
  // Informational: how bounded, and how long the writer waited at the gate.
  std::printf("%d batches, %lld restarts, largest WAL %lld pages, longest restart %.2f ms\n",
              batches, static_cast<long long>(restarts), static_cast<long long>(largest),
              stats.longest_restart_ms);
  checkpointer->reset();  // stops after a last checkpoint
  EXPECT_LT(batches, kMaxBatches) << "the WAL was not kept bounded: " << restarts
                                  << " restarts, largest WAL " << largest << " pages";
  EXPECT_GE(restarts, 3);
  EXPECT_GT(largest, 0);
  SqliteRunStore reader = OpenOrDie(path);
  EXPECT_EQ(reader.GetRun(run)->frames, batches * 8);
  EXPECT_EQ(reader.GetBatches(run)->size(), static_cast<size_t>(batches));
  EXPECT_EQ(*reader.IntegrityCheck(), "ok");
  CheckpointerOptions zero;
  zero.interval = std::chrono::milliseconds(0);
  EXPECT_FALSE(BackgroundCheckpointer::Start(path, zero).ok());
  CheckpointerOptions negative;
  negative.restart_quiet = std::chrono::milliseconds(-1);
  Result<std::unique_ptr<BackgroundCheckpointer>> refused =
      BackgroundCheckpointer::Start(path, negative);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("restart_quiet"), std::string::npos);
}

// A writer that pauses between bursts (a client waiting for its run's evaluation) gets its WAL
// restarted in the pauses: the restarts wait for the writer to be idle, not hold up a burst.
TEST(BackgroundCheckpointerTest, RestartsLandWhileTheWriterIsIdle) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  CheckpointerOptions options = FastCheckpoints();
  options.restart_quiet = std::chrono::milliseconds(2);
  options.restart_max_wait = std::chrono::seconds(10);  // a burst never lasts that long
  auto [writer, checkpointer] = GatedWriterAndCheckpointer(path, options);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  ASSERT_TRUE(checkpointer.ok()) << checkpointer.status().ToString();
  const int64_t run = *writer->BeginRun(SampleInfo());
  int batches = 0;
  for (int burst = 0; burst < 40 && (*checkpointer)->stats().restarts < 3; ++burst) {
    CommitBatches(*writer, run, batches, batches + 20);  // about 140 pages
    batches += 20;
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  const BackgroundCheckpointer::Stats stats = (*checkpointer)->stats();
  checkpointer->reset();
  EXPECT_GE(stats.restarts, 3);
  // Every restart found the writer idle (none was forced: the bursts are far shorter than the
  // 10 s it may wait).
  EXPECT_EQ(stats.quiet_restarts, stats.restarts);
  SqliteRunStore reader = OpenOrDie(path);
  EXPECT_EQ(reader.GetRun(run)->frames, batches * 8);
  EXPECT_EQ(*reader.IntegrityCheck(), "ok");
}

// AcquireWhenQuiet takes the gate once no write has been in progress for the quiet time, and
// gives up at its deadline (without the gate) while writes keep coming.
TEST(WriterGateTest, AcquireWhenQuietWaitsForAnIdleWriterOrGivesUp) {
  WriterGate gate;
  using Clock = std::chrono::steady_clock;
  // Never written: quiet at once.
  ASSERT_TRUE(
      gate.AcquireWhenQuiet(std::chrono::milliseconds(5), Clock::now() + std::chrono::seconds(5)));
  std::atomic<bool> entered{false};
  std::thread blocked([&] {
    gate.EnterWrite();  // held: waits for Release
    entered = true;
    gate.ExitWrite();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_FALSE(entered.load()) << "a write entered while the gate was held";
  gate.Release();
  blocked.join();
  EXPECT_TRUE(entered.load());

  // A write in progress all along: gives up at the deadline, and does not hold the gate.
  gate.EnterWrite();
  const auto t0 = Clock::now();
  EXPECT_FALSE(
      gate.AcquireWhenQuiet(std::chrono::milliseconds(1), t0 + std::chrono::milliseconds(40)));
  EXPECT_GE(Clock::now() - t0, std::chrono::milliseconds(40));
  gate.EnterWrite();  // not held: a second write enters
  gate.ExitWrite();
  gate.ExitWrite();
  // After the last write ends it waits the quiet time, then acquires.
  const auto ended = Clock::now();
  ASSERT_TRUE(
      gate.AcquireWhenQuiet(std::chrono::milliseconds(30), ended + std::chrono::seconds(5)));
  EXPECT_GE(Clock::now() - ended, std::chrono::milliseconds(30));
  gate.Release();
}

TEST(BackgroundCheckpointerTest, ItsThreadIsNamed) {
  TempDir dir;
  const std::string path = dir.File("runs.db");
  ASSERT_TRUE(SqliteRunStore::Open(path).ok());
  Result<std::unique_ptr<BackgroundCheckpointer>> checkpointer =
      BackgroundCheckpointer::Start(path, CheckpointerOptions{});
  ASSERT_TRUE(checkpointer.ok()) << checkpointer.status().ToString();
  EXPECT_EQ(cdkf::testing::ThreadNames({"cdkf-checkpoint"}, std::chrono::seconds(10))
                .count("cdkf-checkpoint"),
            1u);
  checkpointer->reset();
  EXPECT_EQ(cdkf::testing::ThreadNames({}, std::chrono::milliseconds(0)).count("cdkf-checkpoint"),
            0u);
}

// The gate's hand-over: the holder waits for the write in progress, and a write that starts
// once the holder has asked waits until it is released. (The waits are checked for a while:
// correct code never ends them early, so the test cannot fail by timing.)
TEST(WriterGateTest, TheHolderWaitsForTheWriteInProgressAndHoldsNewOnesOff) {
  WriterGate gate;
  std::atomic<int> step{0};
  gate.EnterWrite();
  std::thread holder([&] {
    gate.Acquire();
    step = 1;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    step = 2;
    gate.Release();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(step.load(), 0) << "acquired during a write";
  std::thread second_writer([&] {
    while (step.load() == 0) std::this_thread::yield();
    gate.EnterWrite();  // the holder has it: waits for Release
    EXPECT_EQ(step.load(), 2) << "a write entered while the gate was held";
    gate.ExitWrite();
  });
  gate.ExitWrite();
  holder.join();
  second_writer.join();
  // Writers do not exclude each other; only a holder does.
  gate.EnterWrite();
  gate.EnterWrite();
  gate.ExitWrite();
  gate.ExitWrite();
  { GateHold hold(&gate); }
  { GateHold none(nullptr); }
}

// A store with a gate leaves it on every path out of a write transaction: committed, failed
// (constraint) and refused (unknown run); the gate can be acquired after each.
TEST(WriterGateTest, EveryWriteTransactionLeavesTheGate) {
  TempDir dir;
  OpenOptions open;
  open.writer_gate = std::make_shared<WriterGate>();
  Result<SqliteRunStore> store = SqliteRunStore::Open(dir.File("runs.db"), open);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  const int64_t run = *store->BeginRun(SampleInfo());
  ASSERT_TRUE(store->CommitBatch(run, 0, {Frame("0000", 0, 2)}).ok());
  { GateHold hold(open.writer_gate.get()); }
  EXPECT_FALSE(store->CommitBatch(run, 1, {Frame("0000", 0, 2)}).ok());  // frame 0 again
  { GateHold hold(open.writer_gate.get()); }
  EXPECT_FALSE(store->CommitBatch(run + 1, 0, {Frame("0000", 1, 2)}).ok());
  { GateHold hold(open.writer_gate.get()); }
  ASSERT_TRUE(store->FinishRun(run, RunStatus::kComplete, "{}").ok());
  { GateHold hold(open.writer_gate.get()); }
  EXPECT_EQ(store->GetRun(run)->frames, 1);
}

}  // namespace
}  // namespace cdkf::storage
