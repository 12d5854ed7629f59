/* arlux check DIR: every problem of a session; exit 1 when there is one. */
#include "cli.h"

#include "arcapture.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_check = {
    "check", "report every problem of a session (exit 1 if there is one)",
    "usage: arlux check [--json] SESSION_DIR\n\n"
    "Reads the whole session: the manifest, every index line and frame file (size, CRC-32,\n"
    "increasing timestamps), orphan frame files, named calibration and board files, events.csv\n"
    "and the CLOSED mark. Lists each problem as WHERE: WHAT. Exit 0 when there is none, 1 else.\n"
    "  --json   {\"session\": DIR, \"ok\": bool, \"problems\": [{\"where\", \"what\"}]}\n",
    cmd_check};

static void print_json(const char *dir, const ar_problem_list *p) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "session", dir);
  cJSON_AddBoolToObject(root, "ok", p->count == 0);
  cJSON *arr = cJSON_AddArrayToObject(root, "problems");
  for (int i = 0; i < p->count; i++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "where", p->items[i].where);
    cJSON_AddStringToObject(o, "what", p->items[i].what);
    cJSON_AddItemToArray(arr, o);
  }
  ar_cli_print_json(root);
}

int cmd_check(int argc, char **argv) {
  bool json;
  const char *dir;
  int status = ar_cli_session_args(&ar_cmd_check, argc, argv, &dir, &json);
  if (status >= 0) return status;
  if ((status = ar_cli_require_session("check", dir)) >= 0) return status;
  ar_session *manifest = malloc(sizeof *manifest);
  int opened = manifest ? ar_session_open(dir, manifest) : AR_ENOMEM;
  free(manifest);
  if (opened) return ar_cli_fail("check", "%s: its session.json cannot be used", dir); /* with the reason */
  ar_problem_list problems = {0};
  enum ar_log_level level = ar_log_get_level();
  ar_log_set_level(AR_LOG_SILENT); /* the problems are the report; no duplicate log lines */
  int rc = ar_session_check(dir, &problems);
  ar_log_set_level(level);
  if (rc) {
    ar_problem_list_free(&problems);
    return ar_cli_fail("check", "%s: %s", dir, ar_strerror(rc));
  }
  if (json) {
    print_json(dir, &problems);
  } else {
    for (int i = 0; i < problems.count; i++)
      printf("%s: %s\n", problems.items[i].where, problems.items[i].what);
    if (problems.count) printf("%s: %d problem%s\n", dir, problems.count, problems.count == 1 ? "" : "s");
    else printf("%s: no problems\n", dir);
  }
  status = problems.count ? EXIT_FAILURE_INPUT : EXIT_OK;
  ar_problem_list_free(&problems);
  return status;
}
