/* events.csv read back: the probe brackets the recorder completed ("bracket" events). */
#include "arcapture.h"
#include "recording_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_EXPOSURE_US 10000000LL /* 10 s: no probe exposure is longer */

/* One "SEQ@US" at *p (advanced past it): NULL, or why it is not one. */
static const char *read_pair(const char **p, unsigned long long *seq, long long *us) {
  char *end;
  if (**p < '0' || **p > '9') return "a pair is not SEQ@US with whole numbers";
  *seq = strtoull(*p, &end, 10);
  if (*end != '@' || end[1] < '0' || end[1] > '9') return "a pair is not SEQ@US with whole numbers";
  *us = strtoll(end + 1, &end, 10);
  if (*end && *end != ' ' && *end != '\n' && *end != '\r') return "an exposure is not a whole number of microseconds";
  if (*us < 1 || *us > MAX_EXPOSURE_US) return "an exposure lies outside 1 us..10 s";
  *p = end;
  return NULL;
}

/* Appends the SEQ@US pairs of one event's detail ("id N: SEQ@US SEQ@US ...", at least one), each a
 * whole sequence number and a whole exposure in 1 us..10 s. Anything else: AR_EFORMAT with *why, and
 * nothing appended (list NULL: the detail only checked). */
static int add_pairs(const char *detail, ar_bracket_frame **list, int *n, int *cap, const char **why) {
  const char *p = strchr(detail, ':');
  char *end;
  int first = *n;
  if (strncmp(detail, "id ", 3) != 0 || !p) return *why = "not 'id N: SEQ@US ...'", AR_EFORMAT;
  long long id = strtoll(detail + 3, &end, 10);
  if (end != p || id < 0) return *why = "its id is not a whole number >= 0", AR_EFORMAT;
  *why = NULL;
  int pairs = 0;
  for (p++;; pairs++) {
    while (*p == ' ') p++;
    if (!*p || *p == '\n' || *p == '\r') break;
    unsigned long long seq;
    long long us;
    if ((*why = read_pair(&p, &seq, &us))) break;
    if (!list) continue;
    if (*n == *cap) {
      int c = *cap ? 2 * *cap : 64;
      ar_bracket_frame *l = realloc(*list, sizeof *l * (size_t)c);
      if (!l) return AR_ENOMEM;
      *list = l, *cap = c;
    }
    (*list)[(*n)++] = (ar_bracket_frame){.bracket_id = id, .sequence = seq, .exposure_us = us};
  }
  if (!*why && pairs == 0) *why = "no SEQ@US pair";
  if (!*why) return AR_OK;
  *n = first;
  return AR_EFORMAT;
}

const char *ar_bracket_event_problem(const char *detail) {
  int n = 0, cap = 0;
  const char *why;
  return add_pairs(detail, NULL, &n, &cap, &why) ? why : NULL;
}

int ar_session_bracket_frames(const char *dir, const char *stream, ar_bracket_frame **out, int *count) {
  *out = NULL, *count = 0;
  char path[AR_PATH_MAX];
  if (ar_path_join(path, sizeof path, dir, "events.csv")) return AR_EINVAL;
  FILE *f;
  int open_rc = ar_input_open(path, AR_INPUT_TABLE_MAX_BYTES, &f);
  if (open_rc == AR_ENOENT) return AR_OK; /* no events: no brackets */
  if (open_rc) return open_rc;
  char line[1024];
  int cap = 0, rc = AR_OK, number = 0;
  while (!rc && fgets(line, sizeof line, f)) {
    number++;
    char *s1 = strchr(line, ','), *s2 = s1 ? strchr(s1 + 1, ',') : NULL, *s3 = s2 ? strchr(s2 + 1, ',') : NULL;
    if (line[0] == '#' || !s3) continue;
    size_t name_len = (size_t)(s2 - s1 - 1);
    bool ours = strlen(stream) == name_len && strncmp(s1 + 1, stream, name_len) == 0;
    const char *why;
    if (ours && strncmp(s2 + 1, "bracket,", 8) == 0 && (rc = add_pairs(s3 + 1, out, count, &cap, &why)) == AR_EFORMAT) {
      ar_log(AR_LOG_WARN, "%s:%d: a bracket event passed over: %s (the others are used)", path, number, why);
      rc = AR_OK;
    }
  }
  fclose(f);
  if (rc) free(*out), *out = NULL, *count = 0;
  return rc;
}
