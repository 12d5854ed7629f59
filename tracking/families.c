/* libapriltag's tag families by name. */
#include "families.h"

#include "arcore.h"

#include <string.h>
#include <tag16h5.h>
#include <tag25h9.h>
#include <tag36h11.h>

static const ar_family_entry families[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
};

const ar_family_entry *ar_family_find(const char *name) {
  for (size_t i = 0; i < sizeof families / sizeof families[0]; i++)
    if (strcmp(families[i].name, name) == 0) return &families[i];
  ar_log(AR_LOG_ERROR, "tag family '%s' is not known (tag36h11, tag25h9, tag16h5)", name);
  return NULL;
}

int ar_family_code_count(const char *name) {
  const ar_family_entry *e = ar_family_find(name);
  if (!e) return -1;
  apriltag_family_t *f = e->create();
  int n = f ? (int)f->ncodes : -1;
  if (f) e->destroy(f);
  return n;
}
