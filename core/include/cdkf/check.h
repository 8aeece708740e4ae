// CDKF_CHECK: aborts on a violated programmer invariant. Never used for bad input from outside,
// which is reported through Status instead.
#pragma once

#include <cstdio>
#include <cstdlib>

#define CDKF_CHECK(cond)                                                                 \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "%s:%d: CDKF_CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                      \
    }                                                                                    \
  } while (0)
