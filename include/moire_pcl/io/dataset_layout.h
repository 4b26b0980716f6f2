#pragma once
/// \file A documented mapping from someone else's dataset folder to our frames, so that nobody
/// renames files by hand: which numbered images are the single-shot stripe frames, the
/// white/black frames and the Gray-code sequence, and what the cameras are.
///
/// Layout file (OpenCV FileStorage YAML), paths relative to the dataset root given at run time:
///   name: zzk-graycode-plane
///   left: "frames/%02d-left.png"        # exactly one frame number: %d, %Nd or %0Nd (N <= 20);
///                                       # %% for a literal %, no other conversion
///   right: "frames/%02d-right.png"
///   white: 1                            # optional white / black frames
///   black: 2
///   shots: { bit6: 13, bit6-inverse: 14 }   # named single-shot stripe frames
///   gray_normal: [ 3, 5, ... ]          # Gray code, MSB first (optional)
///   gray_inverse: [ 4, 6, ... ]
///   # cameras: either a rig file next to the layout ...
///   rig: rig.yml
///   # ... or a rectified pair given inline (cameras only, no projector)
///   image_width: 1280, image_height: 720, fx, fy, cx, cy, baseline_mm
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/reconstruction/gray_code_stereo.h"

#include <map>
#include <string>
#include <vector>

namespace moire_pcl {

class DatasetLayout {
 public:
  /// Throws IoError / RigError naming the key at fault (IoError naming the pattern when 'left' or
  /// 'right' is not a valid frame pattern).
  static DatasetLayout load(const std::string& layout_file);

  const std::string& name() const { return name_; }
  const StereoMoireRig& rig() const { return rig_; }
  const std::map<std::string, int>& shots() const { return shots_; }
  bool hasWhiteBlack() const { return white_ >= 0 && black_ >= 0; }
  bool hasGrayCode() const { return !gray_normal_.empty(); }

  std::string leftPath(const std::string& root, int frame) const;
  std::string rightPath(const std::string& root, int frame) const;
  /// A named shot ("bit6") or a frame number ("13") as a single-shot stereo frame; optionally
  /// normalised by the white and black frames (fringe/normalizeStripes). Throws ImageError.
  StereoFrame shot(const std::string& root, const std::string& name, bool normalize = false) const;
  /// The Gray-code sequence of one camera (with white/black when the layout has them).
  GrayCodeSequence grayCode(const std::string& root, bool left) const;

 private:
  int frameOf(const std::string& name) const;
  std::string name_, left_, right_;
  int white_ = -1, black_ = -1;
  std::map<std::string, int> shots_;
  std::vector<int> gray_normal_, gray_inverse_;
  StereoMoireRig rig_;
};

}  // namespace moire_pcl
