/* arlux fuse: an HDR image from bracketed stills (PNG or JPEG) and their exposure times. */
#include "cli.h"

#include "arcapture.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

const ar_command ar_cmd_fuse = {
    "fuse", "fuse bracketed stills into an HDR .exr (Debevec-Malik)",
    "usage: arlux fuse --out OUT.exr [--response FILE] [--log] [--half] [--preview FILE.png] [--json]\n"
    "                  IMAGE:SECONDS ...\n\n"
    "Merges 8-bit stills of one scene taken with different exposure times through the camera's\n"
    "inverse response (a 'value,r,g,b' CSV as arlux writes it; without --response, gamma 2.2),\n"
    "with weights exactly zero at 0 and 255 and moving things taken from one reference exposure (each\n"
    "image's expected values measured against it from the images themselves). SECONDS: a decimal or a\n"
    "fraction (0.004, 1/1024, 30), at most 3600; a longer exposure must be the brighter image.\n"
    "Pixels saturated (or black) in every image get a bound and are counted.\n"
    "  --log    Debevec & Malik's log-domain mean (default: linear, inverse-variance weights)\n"
    "  --half   write half floats (default: 32-bit floats); ZIP compression either way\n"
    "  --preview FILE  the fused radiance tonemapped, pixels clipped in every image red, black blue\n",
    cmd_fuse};

#define MAX_STILLS 32

int cmd_fuse(int argc, char **argv) {
  const char *out = NULL, *resp_path = NULL, *preview = NULL;
  bool json = false, half = false;
  ar_hdr_options opt = {0};
  char *inputs[MAX_STILLS];
  int n = 0;
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(&ar_cmd_fuse, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(s, "--json") == 0) json = true;
    else if (strcmp(s, "--log") == 0) opt.log_domain = true;
    else if (strcmp(s, "--half") == 0) half = true;
    else if (strcmp(s, "--preview") == 0 && i + 1 < argc) {
      preview = argv[++i];
      int rc = ar_preview_check_name("fuse", preview);
      if (rc >= 0) return rc;
    } else if ((strcmp(s, "--out") == 0 || strcmp(s, "--response") == 0) && i + 1 < argc) {
      if (s[2] == 'o') out = argv[++i];
      else resp_path = argv[++i];
    } else if (s[0] == '-') return ar_cli_usage_error("fuse", "unknown option '%s'", s);
    else if (n == MAX_STILLS) return ar_cli_usage_error("fuse", "at most %d images", MAX_STILLS);
    else inputs[n++] = argv[i];
  }
  if (!out || n == 0) return ar_cli_usage_error("fuse", "--out OUT.exr and at least one IMAGE:SECONDS are needed");
  size_t len = strlen(out); /* the extension says what the file is: EXR bytes under another name would mislead */
  if (len < 4 || strcasecmp(out + len - 4, ".exr") != 0)
    return ar_cli_usage_error("fuse", "--out '%s': arlux fuse writes OpenEXR; name the file *.exr", out);
  ar_image imgs[MAX_STILLS] = {0}, radiance = {0};
  const ar_image *ptrs[MAX_STILLS];
  double t[MAX_STILLS];
  int status = ar_cli_read_stills("fuse", inputs, n, imgs, t);
  for (int i = 0; i < n; i++) ptrs[i] = &imgs[i];
  int shorter, longer;
  if (status < 0 && ar_hdr_check_order(ptrs, t, n, &shorter, &longer))
    status = ar_cli_fail("fuse", "%s (%g s) is not brighter than %s (%g s), a shorter exposure: the exposure times are swapped or wrong",
                         inputs[longer], t[longer], inputs[shorter], t[shorter]);
  ar_response r;
  if (status < 0) {
    if (resp_path) {
      if (ar_response_load(resp_path, &r)) status = ar_cli_fail("fuse", "%s: not a usable response file", resp_path);
    } else {
      ar_response_gamma(&r, 2.2);
    }
  }
  uint8_t *mask = NULL;
  ar_hdr_stats st = {0};
  if (status < 0) {
    if (ar_image_alloc(&radiance, AR_PIX_RGBF, imgs[0].width, imgs[0].height)) status = ar_cli_fail("fuse", "out of memory");
    else mask = malloc((size_t)imgs[0].width * imgs[0].height);
  }
  if (status < 0 && ar_hdr_fuse(ptrs, t, n, &r, &opt, &radiance, mask, &st))
    status = ar_cli_fail("fuse", "the images cannot be fused (see the message above)");
  if (status < 0 && ar_exr_write(out, &radiance, half)) status = ar_cli_fail("fuse", "%s: cannot be written", out);
  if (status < 0 && preview) {
    ar_image picture = {0};
    if (ar_preview_radiance(&radiance, mask, &picture) || ar_preview_write(preview, &picture))
      status = ar_cli_fail("fuse", "%s: the picture was not made", preview);
    ar_image_free(&picture);
  }
  if (status < 0) {
    status = EXIT_OK;
    if (json) {
      cJSON *o = cJSON_CreateObject();
      cJSON_AddStringToObject(o, "out", out);
      cJSON_AddNumberToObject(o, "images", n);
      cJSON_AddNumberToObject(o, "reference", st.reference);
      cJSON_AddNumberToObject(o, "valid", (double)st.valid);
      cJSON_AddNumberToObject(o, "saturated", (double)st.saturated);
      cJSON_AddNumberToObject(o, "black", (double)st.black);
      cJSON_AddNumberToObject(o, "ghost", (double)st.ghost);
      ar_cli_print_json(o);
    } else {
      printf("%s: %d images fused (reference %d): %ld valid, %ld saturated in all, %ld black in all, %ld from the reference alone (motion)\n",
             out, n, st.reference, st.valid, st.saturated, st.black, st.ghost);
    }
  }
  for (int i = 0; i < n; i++) ar_image_free(&imgs[i]);
  ar_image_free(&radiance);
  free(mask);
  return status;
}
