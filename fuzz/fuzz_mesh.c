/* Meshes through assimp (OBJ here; PLY and glTF by their own signatures) and our cleaning. */
#include "arrender.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  ar_mesh m;
  const char *names[2] = {"mesh.obj", "mesh.ply"};
  for (int i = 0; i < 2; i++)
    if (ar_mesh_load(fuzz_file(names[i], data, size), &m) == AR_OK) ar_mesh_free(&m);
  return 0;
}
