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

/* >>repeated YAML keys ----------------------------------------------------------------------- */

#define YAML_MAX_KEYS 512
#define YAML_MAX_DEPTH 32

/* A line's key ("name:" at its start after the indentation, or after "- "), NULL when none. */
static const char *line_key(const char *line, size_t len, size_t *key_len) {
  size_t k = strspn(line, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.");
  if (k == 0 || k >= len || line[k] != ':' || (k + 1 < len && line[k + 1] != ' ' && line[k + 1] != '\t' &&
                                                 line[k + 1] != '\n' && line[k + 1] != '\r'))
    return NULL;
  *key_len = k;
  return line;
}

typedef struct yaml_level {
  int indent, first;
} yaml_level;
typedef struct yaml_key {
  const char *name;
  size_t len;
} yaml_key;

int ar_yaml_repeated_key(const char *text, size_t size, char *key, size_t key_size) {
  yaml_level levels[YAML_MAX_DEPTH]; /* the open mappings and where their keys start */
  yaml_key keys[YAML_MAX_KEYS];
  int depth = 0, n_keys = 0, number = 0;
  for (const char *line = text; line < text + size; number++) {
    const char *end = memchr(line, '\n', (size_t)(text + size - line));
    size_t len = end ? (size_t)(end - line) : (size_t)(text + size - line);
    int indent = (int)strspn(line, " ");
    const char *body = line + indent;
    size_t body_len = len - (size_t)indent;
    line = end ? end + 1 : text + size;
    if (body_len == 0 || body[0] == '#' || body[0] == '%' || (body_len >= 3 && strncmp(body, "---", 3) == 0)) continue;
    bool item = body_len >= 2 && body[0] == '-' && body[1] == ' ';
    if (item) body += 2, body_len -= 2, indent += 2;
    while (depth > 0 && (levels[depth - 1].indent > indent || (item && levels[depth - 1].indent == indent)))
      n_keys = levels[--depth].first; /* that mapping ended (or a new item's begins) */
    size_t key_len;
    if (!line_key(body, body_len, &key_len)) continue;
    if ((depth == 0 || levels[depth - 1].indent < indent) && depth < YAML_MAX_DEPTH)
      levels[depth++] = (yaml_level){indent, n_keys};
    for (int k = levels[depth - 1].first; k < n_keys; k++)
      if (keys[k].len == key_len && memcmp(keys[k].name, body, key_len) == 0) {
        snprintf(key, key_size, "%.*s", (int)key_len, body);
        return number + 1;
      }
    if (n_keys < YAML_MAX_KEYS) keys[n_keys].name = body, keys[n_keys++].len = key_len;
  }
  return 0;
}
