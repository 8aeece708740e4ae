// Mutex, MutexLock and clang's thread-safety annotations (-Wthread-safety; the clang build of
// scripts/fuzz.sh turns its findings into errors). libstdc++'s std::mutex carries no
// annotations, so the server's locks are this thin wrapper: a member declared
// `int x GUARDED_BY(mu_);` may only be touched with mu_ held, a function declared
// `void F() REQUIRES(mu_);` only called with it held, and clang checks both at compile time.
// With other compilers the annotations are empty. Modelled on Abseil's base/thread_annotations.h
// and absl::Mutex.
#pragma once

#include <condition_variable>
#include <mutex>

#if defined(__clang__)
#define CDKF_THREAD_ANNOTATION_(x) __attribute__((x))
#else
#define CDKF_THREAD_ANNOTATION_(x)
#endif

#define CAPABILITY(x) CDKF_THREAD_ANNOTATION_(capability(x))
#define SCOPED_CAPABILITY CDKF_THREAD_ANNOTATION_(scoped_lockable)
#define GUARDED_BY(x) CDKF_THREAD_ANNOTATION_(guarded_by(x))
#define PT_GUARDED_BY(x) CDKF_THREAD_ANNOTATION_(pt_guarded_by(x))
#define ACQUIRED_BEFORE(...) CDKF_THREAD_ANNOTATION_(acquired_before(__VA_ARGS__))
#define ACQUIRED_AFTER(...) CDKF_THREAD_ANNOTATION_(acquired_after(__VA_ARGS__))
#define REQUIRES(...) CDKF_THREAD_ANNOTATION_(requires_capability(__VA_ARGS__))
#define ACQUIRE(...) CDKF_THREAD_ANNOTATION_(acquire_capability(__VA_ARGS__))
#define RELEASE(...) CDKF_THREAD_ANNOTATION_(release_capability(__VA_ARGS__))
#define TRY_ACQUIRE(...) CDKF_THREAD_ANNOTATION_(try_acquire_capability(__VA_ARGS__))
#define EXCLUDES(...) CDKF_THREAD_ANNOTATION_(locks_excluded(__VA_ARGS__))
#define NO_THREAD_SAFETY_ANALYSIS CDKF_THREAD_ANNOTATION_(no_thread_safety_analysis)

namespace cdkf {

// A std::mutex the analysis knows. BasicLockable, so std::condition_variable_any waits on it.
class CAPABILITY("mutex") Mutex {
 public:
  void lock() ACQUIRE() { mu_.lock(); }
  void unlock() RELEASE() { mu_.unlock(); }
  bool try_lock() TRY_ACQUIRE(true) { return mu_.try_lock(); }

 private:
  std::mutex mu_;
};

// Holds a Mutex for its scope.
class SCOPED_CAPABILITY MutexLock {
 public:
  explicit MutexLock(Mutex* mu) ACQUIRE(mu) : mu_(mu) { mu_->lock(); }
  ~MutexLock() RELEASE() { mu_->unlock(); }
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

 private:
  Mutex* mu_;
};

// Waits on a Mutex the caller holds (held again on return). Callers loop on their condition,
// `while (!ready_) cv_.Wait(&mu_);`, so that the analysis sees the condition read under the lock
// (a predicate lambda would be analysed as a function of its own, without the lock).
class CondVar {
 public:
  void Wait(Mutex* mu) REQUIRES(mu) { cv_.wait(*mu); }
  void NotifyOne() { cv_.notify_one(); }
  void NotifyAll() { cv_.notify_all(); }

 private:
  std::condition_variable_any cv_;
};

}  // namespace cdkf
