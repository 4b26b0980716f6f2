#include "moire_pcl/simulation/virtual_rig.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

namespace moire_pcl {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

VirtualRig::VirtualRig(const StereoMoireRig& rig, const Scene& scene, const ImagingParams& params)
    : rig_(rig), scene_(scene), params_(params) {
  if (params_.supersampling < 1 || params_.supersampling > 16)
    throw ParameterError("supersampling must be in 1..16, got " + std::to_string(params_.supersampling));
  if (params_.bit_depth != 8 && params_.bit_depth != 16)
    throw ParameterError("bit_depth must be 8 or 16, got " + std::to_string(params_.bit_depth));
  // Written as !(x >= 0) so that NaN (from a command line "nan") is refused as well.
  if (!(params_.camera_blur_px >= 0) || !(params_.projector_blur_px >= 0) || !(params_.read_noise_gl >= 0) ||
      !(params_.electrons_per_gl >= 0) || !(params_.ambient_level_gl >= 0) || !(params_.projector_level_gl >= 0) ||
      !(params_.adaptive_tolerance_gl >= 0))
    throw ParameterError("imaging parameters (blur, noise, levels, adaptive tolerance) must be non-negative");
  // Below 1 the pattern's harmonic series (FringePattern::value) converges too slowly to render.
  if (!(params_.projector_gamma >= 1 && params_.projector_gamma <= 5))
    throw ParameterError("projector gamma must be in [1, 5], got " + std::to_string(params_.projector_gamma));
  if (rig_.left().width() <= 0) throw ParameterError("the virtual rig needs cameras with an image size");
  r_ref_ = params_.reference_distance_mm;
  if (!(r_ref_ > 0) && rig_.hasProjector()) {
    double z = 550.0;
    if (rig_.referencePlane() && std::abs((*rig_.referencePlane())[2]) > 1e-9) {
      const double t = -(*rig_.referencePlane())[3] / (*rig_.referencePlane())[2];
      if (t > 0) z = t;
    }
    r_ref_ = (Eigen::Vector3d(0, 0, z) - rig_.projector().centre()).norm();
  }
}

bool VirtualRig::isLit(const Eigen::Vector3d& X, double* column) const {
  if (column) *column = kNaN;
  if (!rig_.hasProjector()) return false;
  const ProjectorModel& p = rig_.projector();
  Eigen::Vector2d uv;
  if (!p.project(X, uv) || !p.contains(uv)) return false;
  if (column) *column = uv.x();
  return !scene_.occluded(X, p.centre());
}

bool VirtualRig::isVisible(CameraId camera, const Eigen::Vector3d& X) const {
  const CameraModel& cam = camera == CameraId::Left ? rig_.left() : rig_.right();
  const Eigen::Vector3d Xc = camera == CameraId::Left ? X : rig_.toRight(X);
  Eigen::Vector2d px;
  if (!cam.project(Xc, px) || !cam.contains(px)) return false;
  const Eigen::Vector3d C = camera == CameraId::Left ? Eigen::Vector3d::Zero() : rig_.rightCentre();
  return !scene_.occluded(X, C);
}

bool VirtualRig::castPixel(CameraId camera, const Eigen::Vector2d& pixel, Hit& hit) const {
  const bool left = camera == CameraId::Left;
  const CameraModel& cam = left ? rig_.left() : rig_.right();
  Ray ray;
  const Eigen::Vector3d d = cam.backproject(pixel);
  ray.origin = left ? Eigen::Vector3d::Zero() : rig_.rightCentre();
  ray.dir = left ? d : Eigen::Vector3d(rig_.R().transpose() * d);
  return scene_.intersect(ray, 1e-6, std::numeric_limits<double>::infinity(), hit);
}

double VirtualRig::radiance(const Hit& hit, int object, int step, double uniform, bool* lit) const {
  const double albedo = scene_.objects()[object].albedo.value(hit.point);
  double e = params_.ambient_level_gl;
  if (lit) *lit = false;
  if (rig_.hasProjector()) {
    const ProjectorModel& p = rig_.projector();
    Eigen::Vector2d uv;
    if (p.project(hit.point, uv) && p.contains(uv)) {
      const Eigen::Vector3d to_p = p.centre() - hit.point;
      const double r = to_p.norm();
      const double cosi = hit.normal.dot(to_p) / r;
      if (cosi > 0 && !scene_.occluded(hit.point, p.centre())) {
        const double pattern = uniform >= 0 ? uniform : p.pattern().value(uv.x(), params_.projector_blur_px, step, params_.projector_gamma);
        e += params_.projector_level_gl * pattern * cosi * (r_ref_ * r_ref_) / (r * r);
        if (lit) *lit = true;
      }
    }
  }
  return albedo * e;
}

cv::Mat VirtualRig::renderFloat(CameraId camera, int step, double uniform) const {
  if (params_.adaptive_tolerance_gl > 0 && params_.supersampling > 1) return renderAdaptive(camera, step, uniform);
  const bool left = camera == CameraId::Left;
  const CameraModel& cam = left ? rig_.left() : rig_.right();
  const int s = params_.supersampling, W = cam.width() * s, H = cam.height() * s;
  const Eigen::Vector3d origin = left ? Eigen::Vector3d::Zero() : rig_.rightCentre();
  const Eigen::Matrix3d Rt = left ? Eigen::Matrix3d::Identity() : Eigen::Matrix3d(rig_.R().transpose());
  cv::Mat img(H, W, CV_32F);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& range) {
    std::vector<cv::Point2d> px(W);
    std::vector<Eigen::Vector3d> rays;
    for (int V = range.start; V < range.end; ++V) {
      for (int U = 0; U < W; ++U) px[U] = {(U + 0.5) / s - 0.5, (V + 0.5) / s - 0.5};
      cam.backproject(px, rays);
      float* row = img.ptr<float>(V);
      Hit hit;
      int object = -1;
      for (int U = 0; U < W; ++U) {
        Ray ray{origin, Rt * rays[U]};
        row[U] = scene_.intersect(ray, 1e-6, std::numeric_limits<double>::infinity(), hit, &object)
                     ? static_cast<float>(radiance(hit, object, step, uniform))
                     : 0.0f;
      }
    }
  });
  return img;
}

cv::Mat VirtualRig::renderAdaptive(CameraId camera, int step, double uniform) const {
  const bool left = camera == CameraId::Left;
  const CameraModel& cam = left ? rig_.left() : rig_.right();
  const int s = params_.supersampling, w = cam.width(), h = cam.height();
  const Eigen::Vector3d origin = left ? Eigen::Vector3d::Zero() : rig_.rightCentre();
  const Eigen::Matrix3d Rt = left ? Eigen::Matrix3d::Identity() : Eigen::Matrix3d(rig_.R().transpose());
  // One sample: radiance, and what must agree for a pixel to be smooth (object, lit or not).
  auto sample = [&](double x, double y, int* key) {
    Hit hit;
    int object = -1;
    const Ray ray{origin, Rt * cam.backproject(Eigen::Vector2d(x, y))};
    if (!scene_.intersect(ray, 1e-6, std::numeric_limits<double>::infinity(), hit, &object)) {
      *key = -1;
      return 0.0f;
    }
    bool lit = false;
    const float r = static_cast<float>(radiance(hit, object, step, uniform, &lit));
    *key = 2 * object + (lit ? 1 : 0);
    return r;
  };
  // Pixel corners (u - 0.5, v - 0.5), u = 0..w, v = 0..h.
  cv::Mat corner(h + 1, w + 1, CV_32F), key(h + 1, w + 1, CV_32S);
  cv::parallel_for_(cv::Range(0, h + 1), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v)
      for (int u = 0; u <= w; ++u) corner.at<float>(v, u) = sample(u - 0.5, v - 0.5, &key.at<int>(v, u));
  });
  // Bilinear interpolation is exact for linear shading; its error is bounded by the curvature,
  // which the corners' second differences measure (a step between two corners makes them large).
  cv::Mat curvature(h + 1, w + 1, CV_32F);
  for (int v = 0; v <= h; ++v)
    for (int u = 0; u <= w; ++u) {
      const float c = corner.at<float>(v, u);
      float d = 0;
      if (u > 0 && u < w) d = std::abs(corner.at<float>(v, u - 1) - 2 * c + corner.at<float>(v, u + 1));
      else d = std::abs(corner.at<float>(v, u == 0 ? 1 : w - 1) - c);  // border: the step itself
      if (v > 0 && v < h) d = std::max(d, std::abs(corner.at<float>(v - 1, u) - 2 * c + corner.at<float>(v + 1, u)));
      else d = std::max(d, std::abs(corner.at<float>(v == 0 ? 1 : h - 1, u) - c));
      curvature.at<float>(v, u) = d;
    }
  const float tol = static_cast<float>(params_.adaptive_tolerance_gl);
  cv::Mat img(h * s, w * s, CV_32F);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v)
      for (int u = 0; u < w; ++u) {
        const float c00 = corner.at<float>(v, u), c01 = corner.at<float>(v, u + 1);
        const float c10 = corner.at<float>(v + 1, u), c11 = corner.at<float>(v + 1, u + 1);
        const int k = key.at<int>(v, u);
        const bool same = k == key.at<int>(v, u + 1) && k == key.at<int>(v + 1, u) && k == key.at<int>(v + 1, u + 1);
        const float bend = std::max({curvature.at<float>(v, u), curvature.at<float>(v, u + 1),
                                     curvature.at<float>(v + 1, u), curvature.at<float>(v + 1, u + 1)});
        const bool smooth = same && bend <= tol;
        // Sub-samples at the same positions as the full render: (U + 0.5) / s - 0.5.
        for (int i = 0; i < s; ++i) {
          float* row = img.ptr<float>(v * s + i) + u * s;
          const double ty = (i + 0.5) / s;
          for (int j = 0; j < s; ++j) {
            const double tx = (j + 0.5) / s;
            if (smooth) {
              row[j] = static_cast<float>((1 - ty) * ((1 - tx) * c00 + tx * c01) + ty * ((1 - tx) * c10 + tx * c11));
            } else {
              int unused;
              row[j] = sample(u - 0.5 + tx, v - 0.5 + ty, &unused);
            }
          }
        }
      }
  });
  return img;
}

cv::Mat VirtualRig::integrate(const cv::Mat& radiance) const {
  const int s = params_.supersampling;
  cv::Mat blurred = radiance;
  if (params_.camera_blur_px > 0) {
    const double sigma = params_.camera_blur_px * s;
    const int k = 2 * static_cast<int>(std::ceil(4 * sigma)) + 1;
    cv::GaussianBlur(radiance, blurred, cv::Size(k, k), sigma, sigma, cv::BORDER_REFLECT);
  }
  cv::Mat px;
  if (s > 1) cv::resize(blurred, px, cv::Size(radiance.cols / s, radiance.rows / s), 0, 0, cv::INTER_AREA);
  else px = blurred;
  return px;
}

const cv::Mat& VirtualRig::noiseFree(CameraId camera, int step) const {
  std::lock_guard<std::mutex> lock(cache_->mutex);
  cv::Mat& m = cache_->images[{camera == CameraId::Left ? 0 : 1, step}];
  if (m.empty()) m = integrate(renderFloat(camera, step, -1.0));
  return m;  // never changed once filled; std::map keeps the reference valid
}

cv::Mat VirtualRig::quantize(const cv::Mat& px, std::uint64_t seed) const {
  cv::RNG rng(seed * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull);
  const bool deep = params_.bit_depth == 16;
  const double scale = deep ? 257.0 : 1.0, maxv = deep ? 65535.0 : 255.0;
  cv::Mat out(px.size(), deep ? CV_16U : CV_8U);
  for (int v = 0; v < px.rows; ++v) {
    const float* in = px.ptr<float>(v);
    for (int u = 0; u < px.cols; ++u) {
      double I = in[u];
      if (params_.electrons_per_gl > 0 && I > 0)
        I += rng.gaussian(std::sqrt(I / params_.electrons_per_gl));
      if (params_.read_noise_gl > 0) I += rng.gaussian(params_.read_noise_gl);
      const double q = std::min(maxv, std::max(0.0, std::round(I * scale)));
      if (deep) out.ptr<std::uint16_t>(v)[u] = static_cast<std::uint16_t>(q);
      else out.ptr<std::uint8_t>(v)[u] = static_cast<std::uint8_t>(q);
    }
  }
  return out;
}

cv::Mat VirtualRig::renderImage(CameraId camera, int step, std::uint64_t seed) const {
  return quantize(noiseFree(camera, step), seed);
}

cv::Mat VirtualRig::renderUniform(CameraId camera, double pattern_value, std::uint64_t seed) const {
  return quantize(integrate(renderFloat(camera, 0, std::max(0.0, pattern_value))), seed);
}

StereoFrame VirtualRig::render(std::uint64_t frame_index) const {
  StereoFrame f;
  int steps = 1;
  if (rig_.hasProjector() && rig_.projector().pattern().type == PatternType::Sinusoid)
    steps = rig_.projector().pattern().steps;
  for (int k = 0; k < steps; ++k) {
    const std::uint64_t base = params_.seed + 2 * (frame_index * steps + k);
    f.left.push_back(renderImage(CameraId::Left, k, base));
    f.right.push_back(renderImage(CameraId::Right, k, base + 1));
  }
  f.seq = static_cast<std::uint32_t>(frame_index);
  f.stamp_us = frame_index * 33333ull;  // a virtual 30 Hz clock
  return f;
}

CameraGroundTruth VirtualRig::groundTruth(CameraId camera) const {
  const CameraModel& cam = camera == CameraId::Left ? rig_.left() : rig_.right();
  const int W = cam.width(), H = cam.height();
  CameraGroundTruth gt;
  gt.point.create(H, W, CV_64FC3);
  gt.depth.create(H, W, CV_64F);
  gt.surface.create(H, W, CV_32S);
  gt.lit.create(H, W, CV_8U);
  gt.projector_column.create(H, W, CV_64F);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v)
      for (int u = 0; u < W; ++u) {
        Hit hit;
        if (!castPixel(camera, {double(u), double(v)}, hit)) {
          gt.point.at<cv::Vec3d>(v, u) = {kNaN, kNaN, kNaN};
          gt.depth.at<double>(v, u) = kNaN;
          gt.surface.at<int>(v, u) = -1;
          gt.lit.at<std::uint8_t>(v, u) = 0;
          gt.projector_column.at<double>(v, u) = kNaN;
          continue;
        }
        gt.point.at<cv::Vec3d>(v, u) = {hit.point.x(), hit.point.y(), hit.point.z()};
        gt.depth.at<double>(v, u) = hit.point.z();
        gt.surface.at<int>(v, u) = hit.surface;
        double col;
        gt.lit.at<std::uint8_t>(v, u) = isLit(hit.point, &col) ? 1 : 0;
        gt.projector_column.at<double>(v, u) = col;
      }
  });
  return gt;
}

}  // namespace moire_pcl
