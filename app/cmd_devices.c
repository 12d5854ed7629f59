/* arlux devices: the V4L2 devices, their formats, sizes, rates and exposure controls. */
#include "cli.h"

#include "arcapture.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_devices = {
    "devices", "list the V4L2 cameras: formats, sizes, rates, exposure and gain controls",
    "usage: arlux devices [--json] [DEV...]\n\n"
    "Without DEV, every /dev/videoN. Metadata nodes (which every UVC camera also registers) are\n"
    "listed as such and cannot be recorded from. A device is named by number (N: /dev/videoN), path,\n"
    "or its name under /dev/v4l/by-id or /dev/v4l/by-path. Two cameras of one model are pointed out:\n"
    "their by-id names can be alike (or one missing) and /dev/videoN numbers can swap between boots,\n"
    "so name them by by-path (the USB port) to keep the scene and the probe apart.\n",
    cmd_devices};

static cJSON *device_json(const ar_v4l2_device *d) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "path", d->path);
  cJSON_AddStringToObject(o, "by_id", d->by_id);
  cJSON_AddStringToObject(o, "by_path", d->by_path);
  cJSON_AddStringToObject(o, "driver", d->driver);
  cJSON_AddStringToObject(o, "card", d->card);
  cJSON_AddStringToObject(o, "bus", d->bus);
  cJSON_AddBoolToObject(o, "capture", d->capture);
  cJSON *formats = cJSON_AddArrayToObject(o, "formats");
  for (int i = 0; i < d->n_formats; i++) {
    const ar_v4l2_format_desc *f = &d->formats[i];
    cJSON *fo = cJSON_CreateObject();
    char cc[5] = {0};
    memcpy(cc, &f->fourcc, 4);
    cJSON_AddStringToObject(fo, "fourcc", cc);
    cJSON_AddStringToObject(fo, "description", f->description);
    cJSON *sizes = cJSON_AddArrayToObject(fo, "sizes");
    for (int k = 0; k < f->n_sizes; k++) {
      cJSON *so = cJSON_CreateObject();
      cJSON_AddNumberToObject(so, "width_px", f->sizes[k].width);
      cJSON_AddNumberToObject(so, "height_px", f->sizes[k].height);
      cJSON_AddItemToObject(so, "fps", cJSON_CreateDoubleArray(f->sizes[k].fps, f->sizes[k].n_rates));
      cJSON_AddItemToArray(sizes, so);
    }
    cJSON_AddItemToArray(formats, fo);
  }
  cJSON *controls = cJSON_AddArrayToObject(o, "controls");
  for (int i = 0; i < d->n_controls; i++) {
    const ar_v4l2_control_desc *c = &d->controls[i];
    cJSON *co = cJSON_CreateObject();
    cJSON_AddStringToObject(co, "name", c->name);
    cJSON_AddNumberToObject(co, "id", c->id);
    cJSON_AddNumberToObject(co, "min", (double)c->minimum);
    cJSON_AddNumberToObject(co, "max", (double)c->maximum);
    cJSON_AddNumberToObject(co, "step", (double)c->step);
    cJSON_AddNumberToObject(co, "default", (double)c->default_value);
    cJSON_AddItemToArray(controls, co);
  }
  return o;
}

/* The first capture node before d of d's model, or NULL. */
static const ar_v4l2_device *twin_of(const ar_v4l2_device *all, int i) {
  for (int j = 0; j < i; j++)
    if (all[i].capture && all[j].capture && strcmp(all[j].card, all[i].card) == 0 &&
        strcmp(all[j].driver, all[i].driver) == 0 && strcmp(all[j].bus, all[i].bus) != 0)
      return &all[j];
  return NULL;
}

static void print_device(const ar_v4l2_device *d) {
  printf("%s: %s (%s, %s)%s\n", d->path, d->card, d->driver, d->bus, d->capture ? "" : " - not a video capture node (metadata)");
  if (d->by_id[0]) printf("  by-id   %s\n", d->by_id);
  if (d->by_path[0]) printf("  by-path %s\n", d->by_path);
  for (int i = 0; i < d->n_formats; i++) {
    const ar_v4l2_format_desc *f = &d->formats[i];
    printf("  %.4s (%s):", (const char *)&f->fourcc, f->description);
    for (int k = 0; k < f->n_sizes; k++) {
      printf(" %dx%d", f->sizes[k].width, f->sizes[k].height);
      for (int r = 0; r < f->sizes[k].n_rates; r++) printf("%s%g", r ? "/" : "@", f->sizes[k].fps[r]);
    }
    printf("\n");
  }
  for (int i = 0; i < d->n_controls; i++)
    printf("  control %s: %lld..%lld step %lld, default %lld\n", d->controls[i].name, (long long)d->controls[i].minimum,
           (long long)d->controls[i].maximum, (long long)d->controls[i].step, (long long)d->controls[i].default_value);
}

int cmd_devices(int argc, char **argv) {
  bool json = false;
  char (*names)[64] = calloc(64, 64);
  int n = 0;
  for (int i = 1; i < argc; i++) {
    int c = ar_cli_common_flag(&ar_cmd_devices, argv[i]);
    if (c > 0) { free(names); return EXIT_OK; }
    if (c == 0) continue;
    if (strcmp(argv[i], "--json") == 0) json = true;
    else if (argv[i][0] == '-') { free(names); return ar_cli_usage_error("devices", "unknown option '%s'", argv[i]); }
    else if (n < 64) snprintf(names[n++], 64, "%s", argv[i]);
  }
  if (n == 0) ar_v4l2_nodes(names, 64, &n);
  cJSON *arr = cJSON_CreateArray();
  int status = EXIT_OK;
  ar_v4l2_device *all = calloc((size_t)(n ? n : 1), sizeof *all);
  int described = 0;
  for (int i = 0; i < n; i++) {
    ar_v4l2_device *d = &all[described];
    if (ar_v4l2_describe(names[i], d)) {
      status = EXIT_FAILURE_INPUT;
      continue;
    }
    const ar_v4l2_device *twin = twin_of(all, described++);
    if (json) {
      cJSON *o = device_json(d);
      if (twin) cJSON_AddStringToObject(o, "same_model_as", twin->path);
      cJSON_AddItemToArray(arr, o);
      continue;
    }
    print_device(d);
    if (twin)
      printf("  the same model as %s (told apart only by the bus, %s here, %s there): name each by its\n"
             "  /dev/v4l/by-path name%s%s so that the scene and the probe keep their roles\n",
             twin->path, d->bus, twin->bus, d->by_path[0] ? ", " : "", d->by_path);
  }
  if (json) {
    cJSON *root = cJSON_CreateObject();
    cJSON_AddItemToObject(root, "devices", arr);
    arr = NULL;
    ar_cli_print_json(root);
  } else if (n == 0) {
    printf("no V4L2 devices (/dev/video*)\n");
  }
  cJSON_Delete(arr);
  free(all);
  free(names);
  return status;
}
