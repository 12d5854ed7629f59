/* arbench: what accuracy costs in time. Each benchmark prints a table, or with json one object
 * {"bench": NAME, "machine": "...", "rows": [{<knobs>, "error": e, "ms": t, ...}]}. */
#ifndef ARBENCH_H
#define ARBENCH_H

#include <stdbool.h>

/* SH order and resolution against irradiance error and time on the real maps in data_dir (the
 * shared/data folder), per-map errors at order 2, and the per-frame cost from a 512^2 probe. */
int ar_bench_sh(const char *data_dir, bool json);
/* Light extraction: direction and energy error against time, lat-long and probe. */
int ar_bench_lights(bool json);
/* Tag decimation against pose error and time on a synthetic session (640x480, noise, MJPEG). */
int ar_bench_track(bool json);
/* HDR fusion against OpenCV's MergeDebevec (one core), bandwidth, exposures and spacing. */
int ar_bench_hdr(const char *data_dir, bool json);
/* Response recovery (ours against OpenCV) and intrinsics against the number of views. */
int ar_bench_calib(const char *data_dir, bool json);

/* AO samples (5..150) against the deviation from a 4096-sample bake and bake time, per sampling
 * scheme, on the bunny, dragon and Happy Buddha (the paper's Table 1); quick: the small bunny, 1024. */
int ar_bench_ao(const char *data_dir, bool quick, bool json);
/* Shadow filters (hard, PCF 3/5/7, PCSS) against the physical soft shadow of the CPU reference (rays
 * over the light's disc): the error of the table's with / without ratio near the object, and ms. */
int ar_bench_shadows(const char *data_dir, bool quick, bool json);
/* GL frame time (both passes, shadows, AO, specular, readback) by mesh, resolution and MSAA. */
int ar_bench_render(const char *data_dir, bool quick, bool json);

#endif
