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
///   cx_right: 5.5                       # optional: the right camera's cx (cropped pairs)
///   # optional: files narrower than image_width (crops that differ between the cameras) are
///   # padded on the right by repeating their last column
///   left_image_width: 623
///   right_image_width: 553
///   sequence: [ 0, 1, ... ]             # optional: a temporal pattern sequence (space-time stereo)
///   # optional, for a pair that is not rectified (inline cameras: the rectified pair's nominal
///   # ones): the Gray code of the projector rows too, and rectification from the codes
///   # (geometry/code_rectification.h); every image the layout hands out is then rectified
///   gray_rows_normal: [ 22, 24, ... ]
///   gray_rows_inverse: [ 23, 25, ... ]
///   rectify: gray_code
///   rectify_min_disparity_px: 16        # optional: the matches' smallest disparity after it
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/fringe/gray_code_decoder.h"
#include "moire_pcl/geometry/code_rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <map>
#include <memory>
#include <mutex>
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
  bool hasSequence() const { return !sequence_.empty(); }

  std::string leftPath(const std::string& root, int frame) const;
  std::string rightPath(const std::string& root, int frame) const;
  /// A named shot ("bit6") or a frame number ("13") as a single-shot stereo frame; optionally
  /// normalised by the white and black frames (fringe/normalizeStripes). Throws ImageError.
  StereoFrame shot(const std::string& root, const std::string& name, bool normalize = false) const;
  bool hasGrayCodeRows() const { return !gray_rows_normal_.empty(); }
  /// The Gray-code sequence of one camera (with white/black when the layout has them), column
  /// codes; rectified when the layout rectifies. Throws ParameterError when there is none.
  GrayCodeSequence grayCode(const std::string& root, bool left) const;
  /// The same for the row codes (`gray_rows_normal/inverse`).
  GrayCodeSequence grayCodeRows(const std::string& root, bool left) const;
  /// The frames of `sequence` of one camera. Throws ParameterError when there is none.
  std::vector<cv::Mat> sequence(const std::string& root, bool left) const;

  /// Whether the layout rectifies its pair from the Gray codes ('rectify: gray_code').
  bool rectifiesFromCodes() const { return rectify_; }
  /// That rectification for the dataset at `root`: both views' column and row codes decoded,
  /// matched (matchCodeCentroids) and rectified (UncalibratedRectification), once per root
  /// (cached; safe to call from several threads). Throws ParameterError when the layout does not
  /// rectify, CalibrationError when the codes do not give a rectification.
  const UncalibratedRectification& rectification(const std::string& root) const;

 private:
  int frameOf(const std::string& name) const;
  /// One camera's image of a frame, padded to the rig's width when the layout says so; checked
  /// against the rig's size (ImageError); rectified when the layout rectifies.
  cv::Mat image(const std::string& root, int frame, bool left) const;
  cv::Mat rawImage(const std::string& root, int frame, bool left) const;
  /// The code frames `normal`/`inverse` (and white/black) of one camera; `raw`: as on disk,
  /// before the rectification (which is computed from them).
  GrayCodeSequence codeSequence(const std::string& root, bool left, const std::vector<int>& normal,
                                const std::vector<int>& inverse, bool raw = false) const;
  std::string name_, left_, right_;
  int white_ = -1, black_ = -1;
  std::map<std::string, int> shots_;
  std::vector<int> gray_normal_, gray_inverse_, gray_rows_normal_, gray_rows_inverse_, sequence_;
  int left_width_ = 0, right_width_ = 0;  // file widths when narrower than the rig's (0: the rig's)
  StereoMoireRig rig_;
  bool rectify_ = false;
  double rectify_min_disparity_px_ = UncalibratedRectification::Params().min_disparity_px;
  struct RectificationCache {  // per root; entries are never replaced, so references stay valid
    std::mutex mutex;
    std::map<std::string, std::unique_ptr<UncalibratedRectification>> by_root;
  };
  std::shared_ptr<RectificationCache> cache_ = std::make_shared<RectificationCache>();
};

}  // namespace moire_pcl
