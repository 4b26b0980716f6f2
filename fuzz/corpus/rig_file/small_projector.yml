%YAML:1.0
---
units: mm
image_width: 64
image_height: 48
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 80., 0., 3.1500000000000000e+01, 0., 80.,
       2.3500000000000000e+01, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 80., 0., 3.1500000000000000e+01, 0., 80.,
       2.3500000000000000e+01, 0., 0., 1. ]
D2: !!opencv-matrix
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
   data: [ -60., 0., 0. ]
projector_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 8.7500000000000000e+01, 0., 1.0040909090909091e+02, 0.,
       8.7500000000000000e+01, 4.7500000000000000e+01, 0., 0., 1. ]
projector_R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
projector_T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -262., 0., 0. ]
projector_width: 128
projector_height: 96
pattern_type: stripes
pattern_period: 1.7500000000000000e+01
pattern_duty: 5.0000000000000000e-01
pattern_offset: 5.7500000000000000e+00
pattern_steps: 4
reference_plane: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ 0., 0., -1., 550. ]
