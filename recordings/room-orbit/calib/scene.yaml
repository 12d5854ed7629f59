%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 610., 0., 3.2130000000000001e+02, 0., 6.1250000000000000e+02,
       2.3869999999999999e+02, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.1000000000000000e-01, 5.9999999999999998e-02,
       5.9999999999999995e-04, -4.0000000000000002e-04,
       -1.0000000000000000e-02 ]
