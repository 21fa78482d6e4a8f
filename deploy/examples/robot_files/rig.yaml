%YAML 1.2
---
image_width: 320
image_height: 240
camera_matrix_left: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 260.64507456824111, 0., 159.5, 0., 260.64507456824111, 119.5,
       0., 0., 1. ]
distortion_left: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
camera_matrix_right: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 260.64507456824111, 0., 159.5, 0., 260.64507456824111, 119.5,
       0., 0., 1. ]
distortion_right: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -0.16200000000000001, 0., 0. ]
pan_joint_in_robot: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.10000000000000001, 0., 0.29999999999999999 ]
tilt_joint_in_pan: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0., 0. ]
T_tilt_from_left: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 0., 0., 1., 0., -1., 0., 0., 0.081000000000000003, 0., -1.,
       0., 0., 0., 0., 0., 1. ]
