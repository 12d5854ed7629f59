/* arlux bench NAME: what accuracy costs in time (see docs/benchmarks.md). */
#include "cli.h"

#include "arbench.h"

#include <stdio.h>
#include <string.h>

const ar_command ar_cmd_bench = {
    "bench", "accuracy against time: arlux bench sh | lights | track | hdr | calib | ao | shadows | render | replay | material | cycles [--json]",
    "usage: arlux bench NAME [--json] [--quick] [--data DIR]\n"
    "       arlux bench report [--out DIR] [--quick] [--data DIR]\n\n"
    "  report   every benchmark below (each as `arlux bench NAME --json`), then DIR/report.md (the\n"
    "           tables) and DIR/report.html with a plot of error against time per table, the default\n"
    "           marked (matplotlib); DIR defaults to bench-report\n"
    "  sh       SH order 1..6 and map resolution 16..1024 against irradiance error (brute-force\n"
    "           cosine integration of the full map at 100 normals) and ms, on the real maps in\n"
    "           DIR (default: ../shared/data beside the source tree); per-map errors at order 2; order 2 from a 512x512\n"
    "           fisheye probe against its cell size\n"
    "  lights   light extraction: direction and energy error and ms against the threshold\n"
    "  track    tag decimation against pose error and ms on a synthetic 640x480 session\n"
    "  hdr      HDR fusion against OpenCV's MergeDebevec (one core), exposures and spacing\n"
    "  calib    response samples against curve error and ms, ours against OpenCV's\n"
    "           CalibrateDebevec; calibration views against intrinsics error and ms\n"
    "  ao       AO samples 5..150 against the deviation from a 4096-sample bake and bake time, random,\n"
    "           stratified and Hammersley, on the bunny, dragon and Happy Buddha (the paper's Table 1)\n"
    "  shadows  hard, PCF 3x3/5x5/7x7 and PCSS against the physical soft shadow (the CPU reference's\n"
    "           rays over the light's disc) and ms\n"
    "  render   GL frame time by mesh, resolution and MSAA (headless EGL)\n"
    "  replay   the whole replay of the bundled session: fps, per-stage ms, the planner against every\n"
    "           effect over the whole frame, the differential's second pass, a matte scene\n"
    "  material the table's material: the paper's experiment (50 random Phong materials, 1000 samples,\n"
    "           100 genomes), the paper's GA against ours, noise-free and noisy; ours against NLopt's\n"
    "           CRS2-LM, ISRES, DIRECT-L, MLSL and multistart LM; population, samples, budget\n"
    "  cycles   the gap to Blender's Cycles: a Stanford mesh on a table under 3 real maps, the object's\n"
    "           relative error and the table's shadow ratio against the committed path-traced references\n"
    "           (bench/cycles); --make-references SPP renders them again with blender first\n"
    "  --quick  the small inputs only (as the test suite runs them)\n"
    "  --json   one object {\"bench\", \"machine\", \"rows\": [...]}\n",
    cmd_bench};

int cmd_bench(int argc, char **argv) {
  if (argc > 1 && strcmp(argv[1], "report") == 0) return cmd_bench_report(argc, argv);
  const char *name = NULL, *data = ARLUX_SOURCE_DIR "/../shared/data"; /* found from the source tree, not the working directory */
  bool json = false, quick = false;
  long make_samples = 0;
  for (int i = 1; i < argc; i++) {
    int c = ar_cli_common_flag(&ar_cmd_bench, argv[i]);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    if (strcmp(argv[i], "--json") == 0) json = true;
    else if (strcmp(argv[i], "--quick") == 0) quick = true;
    else if (strcmp(argv[i], "--make-references") == 0 && i + 1 < argc) {
      if (!ar_cli_parse_int(argv[++i], 1, 1 << 16, &make_samples))
        return ar_cli_usage_error("bench", "--make-references takes samples per pixel, 1..65536");
    }
    else if (strcmp(argv[i], "--data") == 0 && i + 1 < argc) data = argv[++i];
    else if (argv[i][0] == '-') return ar_cli_usage_error("bench", "unknown option '%s'", argv[i]);
    else if (name) return ar_cli_usage_error("bench", "one benchmark at a time ('%s' is extra)", argv[i]);
    else name = argv[i];
  }
  if (!name) return ar_cli_usage_error("bench", "no benchmark named (sh, lights, track, hdr, calib, ao, shadows, render, replay, material, cycles)");
  if (strcmp(name, "sh") == 0) return ar_bench_sh(data, quick, json);
  if (strcmp(name, "lights") == 0) return ar_bench_lights(json);
  if (strcmp(name, "track") == 0) return ar_bench_track(quick, json);
  if (strcmp(name, "hdr") == 0) return ar_bench_hdr(data, quick, json);
  if (strcmp(name, "calib") == 0) return ar_bench_calib(data, quick, json);
  if (strcmp(name, "ao") == 0) return ar_bench_ao(data, quick, json);
  if (strcmp(name, "shadows") == 0) return ar_bench_shadows(data, quick, json);
  if (strcmp(name, "render") == 0) return ar_bench_render(data, quick, json);
  if (strcmp(name, "replay") == 0) return ar_bench_replay(ARLUX_SOURCE_DIR, quick, json);
  if (strcmp(name, "material") == 0) return ar_bench_material(quick, json);
  if (strcmp(name, "cycles") == 0) return ar_bench_cycles(ARLUX_SOURCE_DIR, data, (int)make_samples, quick, json);
  return ar_cli_usage_error("bench", "unknown benchmark '%s' (sh, lights, track, hdr, calib, ao, shadows, render, replay, material, cycles)", name);
}
