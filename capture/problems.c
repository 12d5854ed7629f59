/* A growable list of problems found in a session. */
#include "arcapture.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

void ar_problem_list_free(ar_problem_list *list) {
  if (!list) return;
  free(list->items);
  memset(list, 0, sizeof *list);
}

void ar_problem_add(ar_problem_list *list, const char *where, const char *fmt, ...) {
  if (list->count == list->capacity) {
    int cap = list->capacity ? 2 * list->capacity : 16;
    ar_problem *items = realloc(list->items, (size_t)cap * sizeof *items);
    if (!items) return;
    list->items = items;
    list->capacity = cap;
  }
  ar_problem *p = &list->items[list->count++];
  snprintf(p->where, sizeof p->where, "%s", where);
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(p->what, sizeof p->what, fmt, ap);
  va_end(ap);
}
