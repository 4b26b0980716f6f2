#include "moire_pcl/reconstruction/temporal_correlation_stereo.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/reconstruction/triangulation.h"

#include <opencv2/core/utility.hpp>

#include <cmath>
#include <limits>
#include <string>

namespace moire_pcl {

void TemporalCorrelationStereo::Params::validate() const {
  if (!(min_depth_mm > 0 && min_depth_mm < max_depth_mm))
    throw ParameterError("temporal correlation: need 0 < min_depth_mm < max_depth_mm");
  if (!(min_ncc > 0 && min_ncc <= 1) || !(min_ncc_margin >= 0) || !(min_std_gl >= 0))
    throw ParameterError("temporal correlation: min_ncc in (0, 1], min_ncc_margin >= 0, min_std_gl >= 0");
}

TemporalCorrelationStereo::TemporalCorrelationStereo(const StereoMoireRig& rig, const Params& params)
    : params_(params), rect_(rig, params.rectification) {
  params.validate();
  const Triangulation tri(rect_);
  d_min_ = tri.depthDisparity(params.max_depth_mm);
  d_max_ = tri.depthDisparity(params.min_depth_mm);
}

namespace {
// Zero-mean, unit-norm temporal profiles, N floats per pixel (row-major, pixel-major); a pixel
// whose profile varies less than `min_std` gets a zero profile and valid = 0.
void profiles(const std::vector<cv::Mat>& frames, double min_std, std::vector<float>& z, std::vector<unsigned char>& valid) {
  const int n = static_cast<int>(frames.size()), H = frames[0].rows, W = frames[0].cols;
  z.assign(static_cast<size_t>(H) * W * n, 0.0f);
  valid.assign(static_cast<size_t>(H) * W, 0);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    std::vector<double> s(n);
    for (int v = r.start; v < r.end; ++v)
      for (int x = 0; x < W; ++x) {
        double mean = 0;
        for (int k = 0; k < n; ++k) {
          const cv::Mat& f = frames[k];
          s[k] = f.depth() == CV_8U ? f.ptr<std::uint8_t>(v)[x] : f.ptr<std::uint16_t>(v)[x] / 257.0;
          mean += s[k];
        }
        mean /= n;
        double ss = 0;
        for (int k = 0; k < n; ++k) ss += (s[k] - mean) * (s[k] - mean);
        if (!(std::sqrt(ss / n) >= min_std) || ss <= 0) continue;
        const double inv = 1.0 / std::sqrt(ss);
        float* out = z.data() + (static_cast<size_t>(v) * W + x) * n;
        for (int k = 0; k < n; ++k) out[k] = static_cast<float>((s[k] - mean) * inv);
        valid[static_cast<size_t>(v) * W + x] = 1;
      }
  });
}
}  // namespace

cv::Mat TemporalCorrelationStereo::disparity(const std::vector<cv::Mat>& left_in, const std::vector<cv::Mat>& right_in) const {
  if (left_in.size() != right_in.size() || left_in.size() < 3)
    throw ImageError("temporal correlation needs the same number (>= 3) of frames per camera, got " +
                     std::to_string(left_in.size()) + " left and " + std::to_string(right_in.size()) + " right");
  std::vector<cv::Mat> left(left_in.size()), right(right_in.size());
  for (size_t k = 0; k < left_in.size(); ++k) {
    rect_.checkPair(left_in[k], right_in[k]);
    if (left_in[k].depth() != left_in[0].depth()) throw ImageError("temporal correlation: frames of mixed bit depth");
    rect_.rectifyLeft(left_in[k], left[k]);
    rect_.rectifyRight(right_in[k], right[k]);
  }
  const int n = static_cast<int>(left.size()), H = left[0].rows, W = left[0].cols;
  std::vector<float> zl, zr;
  std::vector<unsigned char> vl, vr;
  profiles(left, params_.min_std_gl, zl, vl);
  profiles(right, params_.min_std_gl, zr, vr);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat disp(H, W, CV_32F, cv::Scalar(nan));
  const int dlo = static_cast<int>(std::ceil(d_min_)), dhi = static_cast<int>(std::floor(d_max_));
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    std::vector<float> c(static_cast<size_t>(std::max(0, dhi - dlo + 1)));
    for (int v = r.start; v < r.end; ++v) {
      float* out = disp.ptr<float>(v);
      for (int x = 0; x < W; ++x) {
        if (!vl[static_cast<size_t>(v) * W + x]) continue;
        const float* a = zl.data() + (static_cast<size_t>(v) * W + x) * n;
        int best = -1;
        for (int d = dlo; d <= dhi; ++d) {
          const int xr = x - d;
          float& cd = c[d - dlo];
          cd = -1.0f;
          if (xr < 0 || xr >= W || !vr[static_cast<size_t>(v) * W + xr]) continue;
          const float* b = zr.data() + (static_cast<size_t>(v) * W + xr) * n;
          float dot = 0;
          for (int k = 0; k < n; ++k) dot += a[k] * b[k];
          cd = dot;
          if (best < 0 || dot > c[best]) best = d - dlo;
        }
        if (best < 0 || c[best] < params_.min_ncc) continue;
        float second = -1.0f;
        for (int k = 0; k < static_cast<int>(c.size()); ++k)
          if (std::abs(k - best) > 1) second = std::max(second, c[k]);
        if (c[best] - second < params_.min_ncc_margin) continue;
        double sub = 0;
        if (best > 0 && best + 1 < static_cast<int>(c.size()) && c[best - 1] > -1 && c[best + 1] > -1) {
          const double den = c[best - 1] - 2.0 * c[best] + c[best + 1];
          if (den < 0) sub = 0.5 * (c[best - 1] - c[best + 1]) / den;
        }
        out[x] = static_cast<float>(dlo + best + sub);
      }
    }
  });
  return disp;
}

}  // namespace moire_pcl
