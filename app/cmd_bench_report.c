/* arlux bench report: every benchmark run as `arlux bench NAME --json` (a child process each, its
 * JSON into DIR/NAME.json and its messages into DIR/NAME.log), then bench/report.py draws the plots
 * (matplotlib) and writes DIR/report.md and DIR/report.html. */
#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

extern char **environ;

static const char *const benches[] = {"sh", "lights", "track", "hdr", "calib", "ao", "shadows", "render", "replay",
                                      "material", "cycles"};
#define N_BENCHES (sizeof benches / sizeof benches[0])

/* Runs argv with stdout and stderr into the files (NULL: inherited); the exit status, or -1. */
static int run_to(char *const *argv, const char *out, const char *err) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (out) posix_spawn_file_actions_addopen(&fa, 1, out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (err) posix_spawn_file_actions_addopen(&fa, 2, err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid;
  int rc = posix_spawnp(&pid, argv[0], &fa, NULL, argv, environ), status = 0;
  posix_spawn_file_actions_destroy(&fa);
  if (rc) return -1;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* Debian's python3 (where matplotlib is installed), else the first on the PATH. */
static const char *python(void) { return access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3" : "python3"; }

int cmd_bench_report(int argc, char **argv) {
  const char *out = "bench-report", *data = ARLUX_SOURCE_DIR "/../shared/data";
  bool quick = false;
  for (int i = 2; i < argc; i++) {
    if (ar_cli_common_flag(&ar_cmd_bench, argv[i]) > 0) return EXIT_OK; /* --help: the bench page, report first */
    if (strcmp(argv[i], "--quick") == 0) quick = true;
    else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) out = argv[++i];
    else if (strcmp(argv[i], "--data") == 0 && i + 1 < argc) data = argv[++i];
    else return ar_cli_usage_error("bench", "report takes --out DIR, --quick and --data DIR ('%s' is not one)", argv[i]);
  }
  if (mkdir(out, 0755) && errno != EEXIST) return ar_cli_fail("bench", "%s: cannot be made (%s)", out, strerror(errno));
  char self[4096];
  ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return ar_cli_fail("bench", "cannot find the arlux program itself (/proc/self/exe)");
  self[n] = 0;
  int failed = 0;
  for (size_t k = 0; k < N_BENCHES; k++) {
    char json[4200], log[4200];
    snprintf(json, sizeof json, "%s/%s.json", out, benches[k]);
    snprintf(log, sizeof log, "%s/%s.log", out, benches[k]);
    char *args[] = {self, "bench", (char *)benches[k], "--json", "--data", (char *)data, quick ? "--quick" : NULL, NULL};
    if (!ar_cli_quiet) fprintf(stderr, "bench report: %s ...\n", benches[k]);
    int rc = run_to(args, json, log);
    if (rc) {
      fprintf(stderr, "bench report: bench %s failed (exit %d): see %s\n", benches[k], rc, log);
      failed++;
    }
  }
  char script[4200];
  snprintf(script, sizeof script, "%s/bench/report.py", ARLUX_SOURCE_DIR);
  char *report_args[N_BENCHES + 4];
  report_args[0] = (char *)python(), report_args[1] = script, report_args[2] = (char *)out;
  for (size_t k = 0; k < N_BENCHES; k++) report_args[3 + k] = (char *)benches[k];
  report_args[3 + N_BENCHES] = NULL;
  int rc = run_to(report_args, NULL, NULL);
  if (rc) return ar_cli_fail("bench", "the report was not made (%s %s exited %d; it needs python3-matplotlib)",
                             report_args[0], script, rc);
  if (!ar_cli_quiet) fprintf(stderr, "bench report: %s/report.md, %s/report.html%s\n", out, out,
                             failed ? " (with the benchmarks that failed left out)" : "");
  return failed ? EXIT_FAILURE : EXIT_OK;
}
