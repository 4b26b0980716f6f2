#pragma once
/// \file Temporal Gray code (column codes, each bit projected normal and inverse), image only:
/// per pixel the projector column code, and per row the sub-pixel positions of the code
/// boundaries. Decode rule as OpenCV's structured_light module: bit = normal > inverse, MSB
/// first, then Gray to binary.
#include <opencv2/core.hpp>

#include <vector>

namespace moire_pcl {

/// The images of one Gray-code scan of one camera: MSB first, normal and inverse per bit,
/// optional white/black frames.
struct GrayCodeSequence {
  std::vector<cv::Mat> normal, inverse;
  cv::Mat white, black;
};

/// One code boundary in an image row: where the code changes from `code_before` to
/// `code_before + 1` (or - 1), at sub-pixel column `x` (the zero crossing of the flipping bit's
/// normal - inverse difference).
struct CodeBoundary {
  float x = 0;
  int code_before = 0, code_after = 0;
};

class GrayCodeDecoder {
 public:
  struct Params {
    double min_bit_contrast_gl = 5.0;   ///< |normal - inverse| needed for every decoded bit
    double min_white_black_gl = 20.0;   ///< white - black needed (when those frames are given)
  };

  GrayCodeDecoder() = default;
  explicit GrayCodeDecoder(const Params& params) : params_(params) {}

  /// Per-pixel code (CV_32S; -1 where any bit is too weak or the pixel is unlit): the binary
  /// value of the Gray code given by the bits, MSB first (`normal[0]`, `inverse[0]` = MSB).
  /// Images are CV_8UC1 or CV_16UC1 of one size; white/black may be empty. Throws ImageError.
  cv::Mat decode(const std::vector<cv::Mat>& normal, const std::vector<cv::Mat>& inverse,
                 const cv::Mat& white = cv::Mat(), const cv::Mat& black = cv::Mat()) const;

  /// Sub-pixel code boundaries of `row` of a decoded image: between neighbouring valid pixels
  /// whose codes differ by one, located by the zero crossing of the one bit that flips.
  std::vector<CodeBoundary> boundaries(const cv::Mat& codes, const std::vector<cv::Mat>& normal,
                                       const std::vector<cv::Mat>& inverse, int row) const;

  /// Gray code of n (n ^ (n >> 1)) and its inverse.
  static int toGray(int n) { return n ^ (n >> 1); }
  static int fromGray(int g);

 private:
  Params params_;
};

/// Stripe image normalised by white and black frames: 255 * (I - black) / (white - black),
/// clamped, 0 where white - black < min_range_gl (unlit). CV_8UC1 out. Removes albedo and
/// ambient light before edge detection when a dataset has those frames.
cv::Mat normalizeStripes(const cv::Mat& image, const cv::Mat& white, const cv::Mat& black, double min_range_gl = 20.0);

}  // namespace moire_pcl
