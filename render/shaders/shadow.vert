#version 430 core
// Depth from the light: a caster's positions through the light's orthographic view-projection.
layout(location = 0) in vec3 position;
uniform mat4 light_from_board;
void main() { gl_Position = light_from_board * vec4(position, 1.0); }
