%YAML:1.0
---
# Layout of ../shared/data/real/vase-spacetime (xland16/disparitymapping, commit de5c48e): see
# its PROVENANCE.md. No image data here, only which file is which.
# 32 frames of changing random-width vertical stripes on a vase (space-time stereo input); any
# one frame is a single-shot stripe image with no projector model (cameras-only operation).
name: vase-spacetime
left: "L_%02d.png"
right: "R_%02d.png"
shots:
  first: 0
  last: 31
# The temporal reference (all 32 frames: TemporalCorrelationStereo).
sequence: [ 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
            16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31 ]
# Rectified cameras from the source's note.txt: f 2113.121 px, baseline 241.016 mm, principal
# point (-608.754, 271.078) of the cropped left image. The crops differ: the note's disparity
# before cropping is D = (xL - xR) + 614.250, so the right camera's cx is -608.754 + 614.250.
# The right images are 553 px wide (the left 623): padded to 623 on the right.
image_width: 623
image_height: 512
fx: 2113.121
fy: 2113.121
cx: -608.754
cx_right: 5.496
cy: 271.078
baseline_mm: 241.016
left_image_width: 623
right_image_width: 553
