%YAML:1.0
---
# Layout of ../shared/data/real/feiran-bag-graycode-crop (feiran-l/Structured-light-stereo,
# commit cbc8ce3, data/bag): see its PROVENANCE.md. No image data here, only which file is which.
# Two FLIR cameras, NOT rectified and not calibrated (the calibration is not in the copy), a
# 1920x1080 projector throwing OpenCV's Gray code: file 2k is bit k (k = 0 the MSB) normal, 2k+1
# its inverse; 0-21 the projector columns, 22-43 its rows, 44 white, 45 black.
name: feiran-bag-graycode-crop
left: "left/%d.png"
right: "right/%d.png"
white: 44
black: 45
# Column bits as single shots (vertical stripes; periods in the crop from the PROVENANCE's FFT).
shots:
  bit5: 10            # 128 px
  bit5-inverse: 11
  bit6: 12            # 64 px
  bit6-inverse: 13
  bit7: 14            # 33 px
  bit7-inverse: 15
  bit8: 16            # 16.3 px
  bit8-inverse: 17
  bit9: 18            # 8.3 px
  bit9-inverse: 19
# Bits 0-9 of the columns and of the rows (bit 10, a 4 px period, is left out: it is too fine
# to decode reliably, and 2 x 2 px code cells are fine enough to match).
gray_normal: [ 0, 2, 4, 6, 8, 10, 12, 14, 16, 18 ]
gray_inverse: [ 1, 3, 5, 7, 9, 11, 13, 15, 17, 19 ]
gray_rows_normal: [ 22, 24, 26, 28, 30, 32, 34, 36, 38, 40 ]
gray_rows_inverse: [ 23, 25, 27, 29, 31, 33, 35, 37, 39, 41 ]
# The pair is rectified from its own code matches (fundamental matrix, Hartley's homographies);
# every image this layout hands out is the rectified one, and the matches' smallest disparity
# is put at 16 px.
rectify: gray_code
rectify_min_disparity_px: 16
# The rectified pair's cameras are nominal: f from the lens (25 mm, 3.4 um pixels), baseline
# unknown. Disparities are exact, depths only up to scale (and the homographies' distortion).
image_width: 768
image_height: 512
fx: 7350
fy: 7350
cx: 384
cy: 256
baseline_mm: 100
