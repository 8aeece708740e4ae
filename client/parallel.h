// ParallelFor: independent work items over a few threads, for the commands that read or evaluate
// sequences one by one (cdkf eval --jobs). Each item writes only its own slot of the caller's
// output, so the results are those of the serial loop, in the same order.
#pragma once

#include <cstddef>
#include <functional>

namespace cdkf::client {

// Threads to use for `jobs`: jobs itself when >= 1; 0 means the machine's cores (at least 1).
int ResolveJobs(int jobs);

// Calls work(i) for every i in [0, n) on min(jobs, n) threads (jobs <= 1: in the caller, in
// order), and returns once every call has returned. work must not throw.
void ParallelFor(size_t n, int jobs, const std::function<void(size_t)>& work);

}  // namespace cdkf::client
