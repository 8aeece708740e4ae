#include "phases.h"

namespace cdkf::bench {

void WarmUpDds(Bench& b) {
  (void)RunClients("dds-warmup", b.echo.dds, b.payload, 1, b.o.window, 1, b.o.preset, b.echo.pid);
}

// Window 1 (one batch in flight: the round trip) and --window (throughput), 1 and N clients.
void MeasureDds(Bench& b, Cycle* cycle) {
  const int n = b.o.clients, w = b.o.window, r = b.o.repeat;
  const pid_t e = b.echo.pid;
  const transport::DdsConfig& dds = b.echo.dds;
  const std::string& preset = b.o.preset;
  cycle->dds.push_back(RunClients("dds-1c-w1", dds, b.payload, 1, 1, r, preset, e));
  cycle->dds.push_back(RunClients("dds-1c-wW", dds, b.payload, 1, w, r, preset, e));
  cycle->dds.push_back(RunClients("dds-Nc-w1", dds, b.payload, n, 1, r, preset, e));
  cycle->dds.push_back(RunClients("dds-Nc-wW", dds, b.payload, n, w, r, preset, e));
}

}  // namespace cdkf::bench
