/* Scene files (YAML): objects, transforms, materials, the table, effects. A mesh path resolves
 * against the scratch folder, where mesh.obj is a valid triangle. */
#include "arrender.h"
#include "fuzz_common.h"

#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static const char tri[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  fuzz_file("mesh.obj", (const uint8_t *)tri, strlen(tri));
  ar_scene_desc *d = malloc(sizeof *d);
  ar_scene_load(fuzz_file("scene.yaml", data, size), d);
  free(d);
  return 0;
}
