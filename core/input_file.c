/* Opening input files safely: regular files only, never blocking, bounded in size and nesting. */
#include "arcore.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int ar_input_open(const char *path, size_t max_bytes, FILE **f) {
  *f = NULL;
  int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return ar_error_from_errno(errno); /* the caller names what it missed */
  struct stat st;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ar_log(AR_LOG_ERROR, "%s: not a regular file (a directory, device or FIFO)", path);
    close(fd);
    return AR_EFORMAT;
  }
  if (max_bytes && (uint64_t)st.st_size > max_bytes) {
    ar_log(AR_LOG_ERROR, "%s: %lld bytes, more than the %zu this reader accepts", path,
           (long long)st.st_size, max_bytes);
    close(fd);
    return AR_ERANGE;
  }
  int flags = fcntl(fd, F_GETFL);
  if (flags >= 0) fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
  *f = fdopen(fd, "rb");
  if (!*f) {
    close(fd);
    return AR_ENOMEM;
  }
  return AR_OK;
}

int ar_input_require(const char *path) {
  FILE *f;
  int rc = ar_input_open(path, 0, &f);
  if (rc == AR_OK) fclose(f);
  else if (rc == AR_ENOENT) ar_log(AR_LOG_ERROR, "%s: no such file", path);
  else if (rc != AR_EFORMAT) ar_log(AR_LOG_ERROR, "%s: cannot be opened (%s)", path, ar_strerror(rc));
  return rc;
}

int ar_input_read(const char *path, size_t max_bytes, uint8_t **bytes, size_t *size) {
  *bytes = NULL;
  *size = 0;
  FILE *f;
  int rc = ar_input_open(path, max_bytes, &f);
  if (rc) return rc;
  struct stat st;
  fstat(fileno(f), &st);
  uint8_t *buf = malloc((size_t)st.st_size + 1);
  if (!buf) {
    fclose(f);
    return AR_ENOMEM;
  }
  size_t n = fread(buf, 1, (size_t)st.st_size, f);
  int err = ferror(f);
  fclose(f);
  if (err) {
    free(buf);
    ar_log(AR_LOG_ERROR, "%s: read error", path);
    return AR_EIO;
  }
  buf[n] = 0;
  *bytes = buf;
  *size = n;
  return AR_OK;
}

/* The block indentation levels open at a line indented by indent: pops the deeper ones. */
static int block_levels(int *stack, int *depth, int indent) {
  while (*depth > 0 && stack[*depth - 1] >= indent) (*depth)--;
  if (*depth < AR_INPUT_MAX_NESTING * 2) stack[(*depth)++] = indent;
  return *depth;
}

int ar_text_nesting_depth(const char *text, size_t size) {
  int stack[AR_INPUT_MAX_NESTING * 2], blocks = 0, flow = 0, deepest = 0;
  bool line_start = true;
  char quote = 0;
  for (size_t i = 0; i < size; i++) {
    char c = text[i];
    if (line_start && !quote && flow == 0) {
      size_t j = i;
      while (j < size && (text[j] == ' ' || text[j] == '-')) j++; /* "- " opens a level too */
      if (j < size && text[j] != '\n' && text[j] != '#' && text[j] != '\r') {
        int levels = block_levels(stack, &blocks, (int)(j - i > 100000 ? 100000 : j - i));
        if (levels > deepest) deepest = levels;
      }
    }
    line_start = c == '\n';
    if (quote) {
      if (c == quote) quote = 0;
      else if (c == '\\' && quote == '"') i++;
      continue;
    }
    char before = i > 0 ? text[i - 1] : '\n';
    if ((c == '"' || c == '\'') && strchr(" \t\n[{,:-", before)) quote = c;
    else if (c == '#') {
      while (i + 1 < size && text[i + 1] != '\n') i++;
    } else if (c == '[' || c == '{') {
      flow++;
      if (blocks + flow > deepest) deepest = blocks + flow;
    } else if ((c == ']' || c == '}') && flow > 0)
      flow--;
  }
  return deepest;
}

int ar_input_read_text(const char *path, uint8_t **bytes, size_t *size) {
  int rc = ar_input_read(path, AR_INPUT_TEXT_MAX_BYTES, bytes, size);
  if (rc) return rc;
  int depth = ar_text_nesting_depth((const char *)*bytes, *size);
  if (depth > AR_INPUT_MAX_NESTING) {
    ar_log(AR_LOG_ERROR, "%s: nested %s%d levels deep, more than the %d this reader accepts", path,
           depth >= AR_INPUT_MAX_NESTING * 2 ? "at least " : "", depth, AR_INPUT_MAX_NESTING);
    free(*bytes);
    *bytes = NULL;
    *size = 0;
    return AR_ERANGE;
  }
  return AR_OK;
}
