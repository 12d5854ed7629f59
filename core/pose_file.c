/* Poses per frame from a CSV file (ar_pose_file_read): the synthetic truth's scene_poses.csv, or an
 * external tracker's output in the same columns. */
#include "arcore.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define POSE_FILE_MAX_BYTES (64u << 20)

#define POSE_FILE_ROTATION_TOLERANCE 1e-4 /* R's orthonormality as printed with 6 digits or more */

/* One row's 14 comma-separated numbers (nothing after them but spaces); NULL, or why not. A pose of
 * NaNs is a frame the tracker lost: kept (the replay holds the last good pose and says so). */
static const char *parse_row(char *line, ar_pose_row *row) {
  double v[14];
  int k = 0;
  char *p = line, *end = line;
  for (; k < 14; k++, p = end + 1) {
    v[k] = strtod(p, &end);
    if (end == p || (k < 2 && !isfinite(v[k]))) return "not 14 numbers (timestamp, sequence, r00..r22, tx, ty, tz)";
    if (k < 13 && *end != ',') return "not 14 comma-separated numbers (timestamp, sequence, r00..r22, tx, ty, tz)";
  }
  end += strspn(end, " \t\r");
  if (*end) return "something after the 14th number";
  if (!(v[1] >= 0 && v[1] < 1.8e19) || v[1] != floor(v[1])) return "the sequence is not a whole number >= 0";
  if (v[0] != floor(v[0])) return "the timestamp is not whole nanoseconds";
  row->t_ns = v[0], row->sequence = (uint64_t)v[1];
  memcpy(row->T.R, &v[2], sizeof row->T.R), memcpy(row->T.t, &v[11], sizeof row->T.t);
  bool lost = true;
  for (int i = 2; i < 14; i++) lost &= isnan(v[i]);
  if (!lost && !ar_pose_is_valid(&row->T, POSE_FILE_ROTATION_TOLERANCE))
    return "the pose is not a rigid one (a rotation orthonormal with det +1, finite; or all NaN for a lost frame)";
  return NULL;
}

static int by_sequence(const void *a, const void *b) {
  uint64_t x = ((const ar_pose_row *)a)->sequence, y = ((const ar_pose_row *)b)->sequence;
  return (x > y) - (x < y);
}

/* The rows after the first: times and sequences strictly increasing (a repeated or swapped row is
 * a damaged file, not a pose to pick from). */
static const char *out_of_order(const ar_pose_row *row, const ar_pose_row *before) {
  if (row->sequence == before->sequence) return "the sequence repeats the row before's";
  if (row->t_ns == before->t_ns) return "the timestamp repeats the row before's";
  if (row->sequence < before->sequence || row->t_ns < before->t_ns) return "before the row above it (rows go in time order)";
  return NULL;
}

int ar_pose_file_read(const char *path, ar_pose_file *out) {
  memset(out, 0, sizeof *out);
  uint8_t *text;
  size_t size;
  int rc = ar_input_read(path, POSE_FILE_MAX_BYTES, &text, &size);
  if (rc) {
    ar_log(AR_LOG_ERROR, "%s: the poses cannot be read (%s)", path, ar_strerror(rc));
    return rc;
  }
  size_t lines = 1;
  for (size_t i = 0; i < size; i++) lines += text[i] == '\n';
  out->rows = malloc(sizeof *out->rows * lines);
  if (!out->rows) rc = AR_ENOMEM;
  char *save = NULL, *line = rc ? NULL : strtok_r((char *)text, "\n", &save);
  for (int number = 1; line; line = strtok_r(NULL, "\n", &save), number++) {
    if (line[0] == '#' || line[0] == '\r' || line[0] == 0) continue;
    const char *why = parse_row(line, &out->rows[out->n]);
    if (!why && out->n > 0) why = out_of_order(&out->rows[out->n], &out->rows[out->n - 1]);
    if (why) {
      ar_log(AR_LOG_ERROR, "%s:%d: %s", path, number, why);
      rc = AR_EFORMAT;
      break;
    }
    out->n++;
  }
  free(text);
  if (!rc && out->n == 0) ar_log(AR_LOG_ERROR, "%s: no pose row", path), rc = AR_EFORMAT;
  if (rc) ar_pose_file_free(out); /* else sorted by sequence already: ar_pose_file_find's bsearch */
  return rc;
}

void ar_pose_file_free(ar_pose_file *f) {
  free(f->rows);
  memset(f, 0, sizeof *f);
}

const ar_pose *ar_pose_file_find(const ar_pose_file *f, uint64_t sequence) {
  ar_pose_row key = {.sequence = sequence};
  const ar_pose_row *r = f->n ? bsearch(&key, f->rows, (size_t)f->n, sizeof *f->rows, by_sequence) : NULL;
  return r ? &r->T : NULL;
}
