#include "moire_pcl/fringe/gray_code_decoder.h"

#include "moire_pcl/common/exceptions.h"

#include <cmath>
#include <cstdint>

namespace moire_pcl {

namespace {
double scaleOf(const cv::Mat& m) { return m.depth() == CV_16U ? 257.0 : 1.0; }

void checkSet(const std::vector<cv::Mat>& normal, const std::vector<cv::Mat>& inverse) {
  if (normal.empty() || normal.size() != inverse.size())
    throw ImageError("Gray code: need as many inverse as normal images (one pair per bit), got " +
                     std::to_string(normal.size()) + " and " + std::to_string(inverse.size()));
  if (normal.size() > 24) throw ImageError("Gray code: at most 24 bits");
  const cv::Mat& ref = normal.front();
  for (const auto* set : {&normal, &inverse})
    for (const cv::Mat& m : *set) {
      if (m.empty() || m.channels() != 1 || (m.depth() != CV_8U && m.depth() != CV_16U))
        throw ImageError("Gray code images must be 8- or 16-bit grayscale");
      if (m.size() != ref.size() || m.depth() != ref.depth())
        throw ImageError("Gray code images must all have the same size and depth");
    }
}

inline double px(const cv::Mat& m, int r, int c) {
  return m.depth() == CV_8U ? m.ptr<std::uint8_t>(r)[c] : m.ptr<std::uint16_t>(r)[c];
}
}  // namespace

int GrayCodeDecoder::fromGray(int g) {
  int n = g;
  for (int s = 1; s < 32; s <<= 1) n ^= n >> s;
  return n;
}

cv::Mat GrayCodeDecoder::decode(const std::vector<cv::Mat>& normal, const std::vector<cv::Mat>& inverse,
                                const cv::Mat& white, const cv::Mat& black) const {
  checkSet(normal, inverse);
  const cv::Mat& ref = normal.front();
  const bool wb = !white.empty() && !black.empty();
  if (wb && (white.size() != ref.size() || black.size() != ref.size()))
    throw ImageError("Gray code: white and black frames must match the pattern images in size");
  const double s = scaleOf(ref), tb = params_.min_bit_contrast_gl * s;
  const double twb = params_.min_white_black_gl * scaleOf(white.empty() ? ref : white);
  const int bits = static_cast<int>(normal.size());
  cv::Mat codes(ref.size(), CV_32S);
  for (int r = 0; r < ref.rows; ++r) {
    int* out = codes.ptr<int>(r);
    for (int c = 0; c < ref.cols; ++c) {
      if (wb && px(white, r, c) - px(black, r, c) < twb) {
        out[c] = -1;
        continue;
      }
      int gray = 0;
      bool ok = true;
      for (int b = 0; b < bits && ok; ++b) {
        const double d = px(normal[b], r, c) - px(inverse[b], r, c);
        ok = std::abs(d) >= tb;
        gray = (gray << 1) | (d > 0 ? 1 : 0);
      }
      out[c] = ok ? fromGray(gray) : -1;
    }
  }
  return codes;
}

std::vector<CodeBoundary> GrayCodeDecoder::boundaries(const cv::Mat& codes, const std::vector<cv::Mat>& normal,
                                                      const std::vector<cv::Mat>& inverse, int row) const {
  checkSet(normal, inverse);
  std::vector<CodeBoundary> out;
  const int bits = static_cast<int>(normal.size());
  const int* c = codes.ptr<int>(row);
  for (int x = 0; x + 1 < codes.cols; ++x) {
    const int a = c[x], b = c[x + 1];
    if (a < 0 || b < 0 || std::abs(a - b) != 1) continue;
    // Neighbouring codes differ in exactly one Gray bit: the one whose difference changes sign.
    const int flip = toGray(a) ^ toGray(b);
    int bit = -1;
    for (int k = 0; k < bits; ++k)
      if (flip == (1 << (bits - 1 - k))) bit = k;
    if (bit < 0) continue;
    const double d0 = px(normal[bit], row, x) - px(inverse[bit], row, x);
    const double d1 = px(normal[bit], row, x + 1) - px(inverse[bit], row, x + 1);
    if (d0 * d1 >= 0) continue;
    out.push_back({static_cast<float>(x + d0 / (d0 - d1)), a, b});
  }
  return out;
}

cv::Mat normalizeStripes(const cv::Mat& image, const cv::Mat& white, const cv::Mat& black, double min_range_gl) {
  for (const cv::Mat* m : {&image, &white, &black})
    if (m->empty() || m->channels() != 1 || (m->depth() != CV_8U && m->depth() != CV_16U))
      throw ImageError("normalisation needs 8- or 16-bit grayscale image, white and black frames");
  if (white.size() != image.size() || black.size() != image.size())
    throw ImageError("white and black frames must have the image's size");
  const double s = scaleOf(image), t = min_range_gl * s;
  cv::Mat out(image.size(), CV_8U);
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c) {
      const double w = px(white, r, c), b = px(black, r, c), range = w - b;
      const double v = range < t ? 0.0 : 255.0 * (px(image, r, c) - b) / range;
      out.ptr<std::uint8_t>(r)[c] = static_cast<std::uint8_t>(std::lround(std::min(255.0, std::max(0.0, v))));
    }
  return out;
}

}  // namespace moire_pcl
