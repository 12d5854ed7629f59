%YAML:1.0
---
image_width: 512
image_height: 512
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 150., 0., 2.5559999999999999e+02, 0., 1.5040000000000001e+02,
       2.5619999999999999e+02, 0., 0., 1. ]
distortion_model: fisheye
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ 1.4999999999999999e-02, -4.0000000000000001e-03,
       8.0000000000000004e-04, -1.0000000000000000e-04 ]
max_theta: 1.7278759594743864e+00
