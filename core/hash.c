/* FNV-1a, 64 bits (Fowler, Noll, Vo): the keys of caches (AO bakes, the renderer's shadows). */
#include "arcore.h"

uint64_t ar_fnv1a(uint64_t h, const void *data, size_t n) {
  const unsigned char *b = data;
  for (size_t i = 0; i < n; i++) h = (h ^ b[i]) * 1099511628211ull;
  return h;
}
