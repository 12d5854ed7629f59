#version 430 core
// Depth from the light: a caster's positions through the light's view-projection (orthographic for
// a distant light, perspective from a positioned one), and its linear depth in the map's [0, 1]
// (depth_row: the map's depth as a function of the position; shadow_linear.frag writes it).
layout(location = 0) in vec3 position;
uniform mat4 light_from_board;
uniform vec4 depth_row;
out float v_depth;
void main() {
  gl_Position = light_from_board * vec4(position, 1.0);
  v_depth = dot(depth_row.xyz, position) + depth_row.w;
}
