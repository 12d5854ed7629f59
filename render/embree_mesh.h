/* Internal to render: meshes handed to Embree (the AO baker and the CPU reference share it). */
#ifndef AR_EMBREE_MESH_H
#define AR_EMBREE_MESH_H

#include "arrender.h"

#include <embree3/rtcore.h>

/* Attaches m (validated by its maker: finite, indices in range) to scene as a triangle geometry;
 * its geometry id is the number attached before it. The caller commits the scene. */
void ar_embree_attach_mesh(RTCDevice dev, RTCScene scene, const ar_mesh *m);
#endif
