/* Logging with levels and a hook that tests replace to capture messages. */
#include "arcore.h"

#include <stdio.h>

static enum ar_log_level current_level = AR_LOG_WARN;
static ar_log_hook current_hook;
static void *current_user;

static const char *level_name(enum ar_log_level level) {
  static const char *const names[] = {"error", "warning", "info", "debug"};
  return (level >= AR_LOG_ERROR && level <= AR_LOG_DEBUG) ? names[level] : "log";
}

void ar_log_set_level(enum ar_log_level level) { current_level = level; }
enum ar_log_level ar_log_get_level(void) { return current_level; }

void ar_log_set_hook(ar_log_hook hook, void *user) {
  current_hook = hook;
  current_user = user;
}

void ar_logv(enum ar_log_level level, const char *fmt, va_list ap) {
  if (level > current_level) return;
  char message[1024];
  vsnprintf(message, sizeof message, fmt, ap);
  if (current_hook) {
    current_hook(level, message, current_user);
    return;
  }
  fprintf(stderr, "arlux: %s: %s\n", level_name(level), message);
}

void ar_log(enum ar_log_level level, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  ar_logv(level, fmt, ap);
  va_end(ap);
}
