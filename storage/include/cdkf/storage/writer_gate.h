// WriterGate: gives a checkpointer its turn between a writer's transactions, within one process.
//
// A RESTART checkpoint needs a moment with no writer. SQLite's busy handler polls for the lock
// with growing sleeps (up to 100 ms), and a writer that commits back to back takes the lock
// again long before the poller wakes, so the checkpoint waits until the writer stops: measured
// with 600 back-to-back batches on a loaded machine, the restart asked for at 288 WAL pages
// returned only after the writer's last commit, with 12,809 pages in the WAL. A gate shared by
// the writer's connection (OpenOptions::writer_gate) and the checkpointer
// (BackgroundCheckpointer) hands the turn over instead: once the checkpointer asks, the writer's
// next transaction waits until the checkpoint is done, and the checkpoint waits only for the
// transaction in progress.
//
// Thread-safe. Any number of writers; one holder at a time.
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>

namespace cdkf::storage {

class WriterGate {
 public:
  // Writer side, around each write transaction: Enter waits while the gate is held or asked for.
  void EnterWrite();
  void ExitWrite();

  // Checkpointer side: Acquire waits for the transactions in progress to end and keeps new ones
  // out until Release.
  void Acquire();
  // Acquire at a quiet moment: once no transaction has been in progress for `quiet`, so that a
  // writer between bursts of work (a client waiting for its run's evaluation, say) is not held up
  // mid-burst. Gives up at `deadline` and returns false without the gate; true: acquired.
  bool AcquireWhenQuiet(std::chrono::steady_clock::duration quiet,
                        std::chrono::steady_clock::time_point deadline);
  void Release();

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int writing_ = 0;
  bool asked_ = false;
  bool held_ = false;
  std::chrono::steady_clock::time_point last_exit_{};  // when the last transaction ended
};

// Holds a WriterGate for a scope (no-op for a null gate).
class GateHold {
 public:
  explicit GateHold(WriterGate* gate) : gate_(gate) {
    if (gate_ != nullptr) gate_->Acquire();
  }
  ~GateHold() {
    if (gate_ != nullptr) gate_->Release();
  }
  GateHold(const GateHold&) = delete;
  GateHold& operator=(const GateHold&) = delete;

 private:
  WriterGate* gate_;
};

}  // namespace cdkf::storage
