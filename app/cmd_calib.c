/* arlux calib: calibration files (so far: converting between OpenCV, ROS and Kalibr). */
#include "cli.h"

#include "arcalib.h"

#include <stdio.h>
#include <string.h>

const ar_command ar_cmd_calib = {
    "calib", "calibration files: arlux calib convert --to opencv|ros|kalibr IN OUT",
    "usage: arlux calib convert --to opencv|ros|kalibr IN OUT\n\n"
    "Reads a camera calibration in OpenCV FileStorage YAML, ROS camera_info YAML or Kalibr camchain\n"
    "YAML (the format is recognised from the content) and writes it in another, every value kept\n"
    "exactly. Kalibr's radtan model has k1 k2 p1 p2 only: a camera with k3 or rational terms is\n"
    "refused rather than truncated.\n",
    cmd_calib};

int cmd_calib(int argc, char **argv) {
  if (argc < 2) return ar_cli_usage_error("calib", "no action given (convert)");
  if (ar_cli_common_flag(&ar_cmd_calib, argv[1]) > 0) return EXIT_OK;
  if (strcmp(argv[1], "convert") != 0) return ar_cli_usage_error("calib", "unknown action '%s' (convert)", argv[1]);
  const char *to = NULL, *in = NULL, *out = NULL;
  for (int i = 2; i < argc; i++) {
    int c = ar_cli_common_flag(&ar_cmd_calib, argv[i]);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(argv[i], "--to") == 0 && i + 1 < argc) to = argv[++i];
    else if (argv[i][0] == '-') return ar_cli_usage_error("calib", "unknown option '%s'", argv[i]);
    else if (!in) in = argv[i];
    else if (!out) out = argv[i];
    else return ar_cli_usage_error("calib", "'%s' is extra", argv[i]);
  }
  ar_calib_format f = ar_calib_format_named(to);
  if (!f) return ar_cli_usage_error("calib", "--to must be opencv, ros or kalibr");
  if (!in || !out) return ar_cli_usage_error("calib", "convert needs IN and OUT");
  ar_camera cam;
  ar_calib_format from;
  if (ar_calib_read(in, &cam, &from)) return ar_cli_fail("calib", "%s: not a usable calibration file", in);
  int rc = ar_calib_write(out, f, &cam);
  if (rc) return ar_cli_fail("calib", "%s: not written: %s", out, ar_strerror(rc));
  if (!ar_cli_quiet) fprintf(stderr, "calib: %s -> %s (%s)\n", in, out, to);
  return EXIT_OK;
}
