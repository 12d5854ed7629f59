/* Internal to tracking: libapriltag's families by name, shared by the patterns and the detector. */
#ifndef AR_FAMILIES_H
#define AR_FAMILIES_H

#include <apriltag.h>

typedef struct ar_family_entry {
  const char *name;
  apriltag_family_t *(*create)(void);
  void (*destroy)(apriltag_family_t *);
} ar_family_entry;

/* The family of that name, or NULL (logged, with the names known). */
const ar_family_entry *ar_family_find(const char *name);
/* How many codes the family of that name has (tag36h11: 587), or -1 when it is not known. */
int ar_family_code_count(const char *name);
#endif
