/* Frame metadata helpers: defaults and the flag names used in recordings. */
#include "arcore.h"

#include <stdio.h>
#include <string.h>

static const struct {
  uint32_t bit;
  const char *name;
} flag_names[] = {
    {AR_FRAME_DEGRADED, "degraded"},
    {AR_FRAME_DROPPED_BEFORE, "dropped-before"},
    {AR_FRAME_SETTLING, "settling"},
    {AR_FRAME_TIME_SUSPECT, "time-suspect"},
};
#define N_FLAGS (sizeof flag_names / sizeof flag_names[0])

void ar_frame_meta_init(ar_frame_meta *m) {
  memset(m, 0, sizeof *m);
  m->bracket_id = -1;
  m->bracket_index = -1;
}

int ar_frame_flags_format(uint32_t flags, char *buf, size_t size) {
  if (!buf || size == 0) return AR_EINVAL;
  buf[0] = '\0';
  size_t used = 0;
  for (size_t i = 0; i < N_FLAGS; i++) {
    if (!(flags & flag_names[i].bit)) continue;
    int n = snprintf(buf + used, size - used, "%s%s", used ? "|" : "", flag_names[i].name);
    if (n < 0 || (size_t)n >= size - used) return AR_ERANGE;
    used += (size_t)n;
  }
  return AR_OK;
}

int ar_frame_flags_parse(const char *text, uint32_t *flags) {
  *flags = 0;
  while (text && *text) {
    size_t len = strcspn(text, "|");
    bool known = false;
    for (size_t i = 0; i < N_FLAGS; i++) {
      if (strlen(flag_names[i].name) == len && strncmp(text, flag_names[i].name, len) == 0) {
        *flags |= flag_names[i].bit;
        known = true;
      }
    }
    if (!known) return AR_EFORMAT;
    text += len;
    if (*text == '|') text++;
  }
  return AR_OK;
}
