/* JSON output's numbers (README: "numbers are printed to 10 significant digits, counts and nanosecond
 * times exactly"): one rule for the commands' --json and the benchmarks'. */
#include "arcore.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

void ar_json_round_numbers(struct cJSON *node) {
  for (cJSON *c = node; c; c = c->next) {
    if (cJSON_IsNumber(c) && isfinite(c->valuedouble) && c->valuedouble != floor(c->valuedouble)) {
      char text[32];
      snprintf(text, sizeof text, "%.10g", c->valuedouble);
      cJSON_SetNumberValue(c, strtod(text, NULL));
    }
    if (c->child) ar_json_round_numbers(c->child);
  }
}
