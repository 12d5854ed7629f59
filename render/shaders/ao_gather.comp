#version 430 core
// Dynamic ambient occlusion after Sattler et al. 2004: the occluders' depth seen from K directions;
// a vertex counts direction d as open when the map along d sees nothing nearer than the vertex
// itself. Per vertex, sums.x gathers n.d over the open directions, sums.y over all of its hemisphere
// (the cosine-weighted unoccluded fraction is their ratio). One batch of maps per dispatch.
layout(local_size_x = 64) in;
const int BATCH = 16;
layout(std430, binding = 0) readonly buffer Positions { float positions[]; };
layout(std430, binding = 1) readonly buffer Normals { float normals[]; };
layout(std430, binding = 2) buffer Sums { vec2 sums[]; };
uniform int n_vertices;
uniform int n_in_batch;
uniform mat4 map_from_board[BATCH];   // to [-1, 1]^3: x y on the map, z the depth (near: -1)
uniform vec3 direction[BATCH];        // towards the open sky the map is seen from
uniform float texel_world;            // m per texel
uniform float depth_range;            // m of the depth's [0, 1]
uniform float max_distance;           // m; 0: unbounded
uniform sampler2DArray depth_maps;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= uint(n_vertices)) return;
  vec3 p = vec3(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]);
  vec3 n = vec3(normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]);
  vec2 s = sums[i];
  for (int k = 0; k < n_in_batch; k++) {
    float c = dot(n, direction[k]);
    if (c <= 0.0) continue;
    s.y += c;
    // as the shadow maps: moved 1.5 texels along the normal, a bias of one texel across the slope
    vec3 q = (map_from_board[k] * vec4(p + n * 1.5 * texel_world, 1.0)).xyz * 0.5 + 0.5;
    if (any(lessThan(q.xy, vec2(0.0))) || any(greaterThan(q.xy, vec2(1.0)))) { s.x += c; continue; }
    float blocker = texture(depth_maps, vec3(q.xy, float(k))).r;
    if (blocker >= 1.0) { s.x += c; continue; }   // nothing drawn there (a receiver beyond the far plane)
    float tan_c = sqrt(max(1.0 - c * c, 0.0)) / max(c, 0.05);
    float bias = (1.0 + min(tan_c, 8.0)) * texel_world / depth_range;
    bool hidden = q.z - bias > blocker && (max_distance <= 0.0 || (q.z - blocker) * depth_range < max_distance);
    if (!hidden) s.x += c;
  }
  sums[i] = s;
}
