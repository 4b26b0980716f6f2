%YAML:1.0
---
# Layout of ../shared/data/real/zzk-graycode-plane (ZengZhiK/binocular-gray-code-structured-light,
# commit f87d696): see its PROVENANCE.md. No image data here, only which file is which.
name: zzk-graycode-plane
left: "frames/%02d-left.png"
right: "frames/%02d-right.png"
# 00 shows the projector's desktop (ambient), 01 white, 02 black.
white: 1
black: 2
# Pairs (03,04) ... hold Gray bits 11 (MSB) .. 0 of the projector column, normal then inverse.
# Each single bit image is a multi-stripe binary pattern (bit 7: ~86 px period, bit 6: ~43 px).
shots:
  bit8: 9
  bit8-inverse: 10
  bit7: 11
  bit7-inverse: 12
  bit6: 13
  bit6-inverse: 14
  bit5: 15
  bit5-inverse: 16
# Bits 11..3 decode cleanly (bits 2..0 are finer than a camera pixel).
gray_normal: [ 3, 5, 7, 9, 11, 13, 15, 17, 19 ]
gray_inverse: [ 4, 6, 8, 10, 12, 14, 16, 18, 20 ]
# Rectified cameras, from the source's main.py: disparity_to_point_cloud(baseline=49.97,
# f=640.07, cx=642.22, cy=355.13). The projector is not calibrated: cameras-only operation.
image_width: 1280
image_height: 720
fx: 640.07
fy: 640.07
cx: 642.22
cy: 355.13
baseline_mm: 49.97
