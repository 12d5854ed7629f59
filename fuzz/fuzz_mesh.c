/* Meshes through our checks, assimp and our cleaning: the bytes as OBJ, PLY, STL and OFF (each
 * format's checks run by its name or its signature). */
#include "arrender.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  ar_mesh m;
  const char *names[4] = {"mesh.obj", "mesh.ply", "mesh.stl", "mesh.off"};
  for (int i = 0; i < 4; i++)
    if (ar_mesh_load(fuzz_file(names[i], data, size), &m) == AR_OK) ar_mesh_free(&m);
  return 0;
}
