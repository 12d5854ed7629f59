#version 430 core
// A mesh in the board frame: to the camera's clip space, with its normal and baked occlusion.
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in float ao;
uniform mat4 clip_from_board;
out vec3 v_position;
out vec3 v_normal;
out float v_ao;
void main() {
  v_position = position;
  v_normal = normal;
  v_ao = ao;
  gl_Position = clip_from_board * vec4(position, 1.0);
}
