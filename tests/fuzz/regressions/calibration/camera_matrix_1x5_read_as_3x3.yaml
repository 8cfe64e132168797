%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   ients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.1, -0.2, 0., 0., 0. ]
