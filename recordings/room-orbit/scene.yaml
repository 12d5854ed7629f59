# The bundled session's scene: a vase (recordings/meshes/vase.obj, made by make_vase.py) standing on
# the table beside the printed board, 2 cm behind the real box (which hides its foot from part of the
# orbit). Board frame, metres (docs/scene-file.md).
objects:
  - mesh: ../meshes/vase.obj
    transform: {translate: [0.31, 0.035, 0]}
    material: {diffuse: [0.62, 0.64, 0.70], specular: 0.12, exponent: 60}
table:
  extent: [-0.15, -0.2, 0.55, 0.45]
  material: {diffuse: [0.42, 0.3, 0.2], specular: 0.06, exponent: 30}   # truth/world.json's tabletop
phantoms:   # the real box beside the vase (truth/world.json's box): it hides the vase behind it and takes its shadow
  - {min: [0.27, -0.075, 0], max: [0.33, -0.025, 0.08], material: {diffuse: [0.62, 0.55, 0.45]}}
