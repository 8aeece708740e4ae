#include <utility>

#include "phases.h"

namespace cdkf::bench {

void WarmUpService(Bench& b) {
  b.RecordMemory("start", 0);
  b.RecordMemory("warm-up run", RunClients("svc-warmup", b.server.dds, b.payload, 1, b.o.window, 1,
                                           b.o.preset, b.server.pid)
                                    .frames);
  if (b.baseline.pid != 0) {
    (void)RunClients("baseline-warmup", b.baseline.dds, b.payload, 1, b.o.window, 1, b.o.preset,
                     b.baseline.pid);
  }
}

// Window 1 and --window, 1 and N clients, on --server; with a baseline server each
// configuration runs on both, one after the other, the baseline first in odd cycles and second
// in even ones, so that neither server always follows the other.
void MeasureService(Bench& b, Cycle* cycle) {
  const int n = b.o.clients, w = b.o.window, r = b.o.repeat;
  const bool baseline = b.baseline.pid != 0;
  const bool baseline_first = cycle->index % 2 == 0;
  const struct {
    const char* name;
    int clients, window;
  } configs[] = {
      {"svc-1c-w1", 1, 1}, {"svc-1c-wW", 1, w}, {"svc-Nc-w1", n, 1}, {"svc-Nc-wW", n, w}};
  for (const auto& c : configs) {
    auto on_baseline = [&] {
      cycle->baseline.push_back(RunClients(c.name, b.baseline.dds, b.payload, c.clients, c.window,
                                           r, b.o.preset, b.baseline.pid, b.baseline.stages));
    };
    if (baseline && baseline_first) on_baseline();
    cycle->service.push_back(RunClients(c.name, b.server.dds, b.payload, c.clients, c.window, r,
                                        b.o.preset, b.server.pid, b.server.stages));
    if (baseline && !baseline_first) on_baseline();
  }
}

}  // namespace cdkf::bench
