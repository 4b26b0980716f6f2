#pragma once
/// \file The virtual rig: renders what the two cameras of a StereoMoireRig see of a Scene lit by
/// the rig's projector, and the ground truth per pixel.
///
/// Image formation, per camera pixel (all physically motivated, each switchable):
///   - s x s supersampled rays from the camera centre (with the rig's lens distortion);
///     optionally only where the image is not smooth (ImagingParams::adaptive_tolerance_gl);
///   - first hit = camera occlusion; a shadow ray to the projector centre = projector shadows;
///   - irradiance = albedo * (ambient + level * pattern(u_p) * cos(incidence) * (r_ref / r)^2),
///     the pattern through the projector's response (gamma) and blurred by its defocus
///     (Gaussian, projector pixels);
///   - camera lens blur (Gaussian PSF on the supersampled image), pixel-area integration;
///   - shot noise (Poisson, via electrons per grey level) and read noise (Gaussian);
///   - 8- or 16-bit quantisation with clipping.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/simulation/scene.h"

#include <opencv2/core.hpp>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <utility>

namespace moire_pcl {

/// Imaging parameters of the virtual rig. Grey levels ("_gl") are on the 8-bit scale.
struct ImagingParams {
  int supersampling = 4;            ///< s: s x s rays per pixel
  double camera_blur_px = 0.7;      ///< lens PSF sigma, camera pixels (0 = none)
  double projector_blur_px = 0.5;   ///< projector defocus sigma, projector pixels
  /// Projector response: it emits pattern^gamma, gamma in [1, 5] (1 = linear; video projectors
  /// are near 2.2 unless linearised). Changes sinusoid patterns only.
  double projector_gamma = 1.0;
  double projector_level_gl = 180;  ///< white surface facing the projector at the reference distance
  double ambient_level_gl = 20;     ///< ambient irradiance on a white surface
  double read_noise_gl = 2.0;       ///< Gaussian read noise sigma
  double electrons_per_gl = 0;      ///< shot noise: photo-electrons per grey level (0 = off)
  int bit_depth = 8;                ///< 8 or 16
  std::uint64_t seed = 1;           ///< noise seed (frame i uses seed + i)
  /// Adaptive supersampling (0 = off: every pixel gets s x s rays). When > 0, one ray per pixel
  /// corner first; a pixel whose four corners see the same object, equally lit or shadowed, and
  /// whose corners' radiance second differences (the curvature bilinear interpolation misses)
  /// are within this many grey levels, is interpolated from them; only the others (stripe
  /// edges, silhouettes, shadow boundaries) get their s x s rays. For moving scenes rendered
  /// live; the image differs from full supersampling by well under this tolerance.
  double adaptive_tolerance_gl = 0;
  /// Distance at which `projector_level_gl` holds; 0 = distance from the projector to the point
  /// where the left optical axis meets the reference plane (or 550 mm).
  double reference_distance_mm = 0;
};

enum class CameraId { Left, Right };

/// Ground truth for each pixel centre of one camera (left-frame coordinates, mm).
struct CameraGroundTruth {
  cv::Mat point;             ///< CV_64FC3, NaN where the ray escapes
  cv::Mat depth;             ///< CV_64F, z in the left frame (NaN where no hit)
  cv::Mat surface;           ///< CV_32S, scene surface id, -1 where no hit
  cv::Mat lit;               ///< CV_8U, 1 where the projector lights the point
  cv::Mat projector_column;  ///< CV_64F, projector column at the point (NaN outside / behind)
};

/// A VirtualRig renders a fixed scene from a fixed rig: the noise-free image of each camera and
/// pattern step (rays, shadows, shading, blur, pixel integration) is computed once, on first use,
/// and every frame after that only draws its noise, so a static scene renders live. A moving rig
/// or scene is a new VirtualRig per pose (SimulatedSource does that). Copies share the cache;
/// render() may be called from several threads.
class VirtualRig {
 public:
  VirtualRig(const StereoMoireRig& rig, const Scene& scene, const ImagingParams& params = {});

  const StereoMoireRig& rig() const { return rig_; }
  const Scene& scene() const { return scene_; }
  const ImagingParams& params() const { return params_; }

  /// Renders one frame: one image per camera, or N per camera (pattern steps) for sinusoid
  /// patterns. `frame_index` selects the noise realisation and goes into `seq`.
  StereoFrame render(std::uint64_t frame_index = 0) const;
  /// Renders one camera for pattern step `step` (noise from `seed`).
  cv::Mat renderImage(CameraId camera, int step, std::uint64_t seed) const;
  /// Same, under uniform projector light (pattern value 1), e.g. for normalisation frames.
  cv::Mat renderUniform(CameraId camera, double pattern_value, std::uint64_t seed) const;

  CameraGroundTruth groundTruth(CameraId camera) const;

  /// First scene hit along the camera's pixel ray (sub-pixel positions allowed).
  bool castPixel(CameraId camera, const Eigen::Vector2d& pixel, Hit& hit) const;
  /// True when the projector lights `X` (inside its image, in front, not shadowed).
  bool isLit(const Eigen::Vector3d& X, double* column = nullptr) const;
  /// True when camera `camera` sees `X` (in its image and not occluded).
  bool isVisible(CameraId camera, const Eigen::Vector3d& X) const;

 private:
  cv::Mat renderFloat(CameraId camera, int step, double uniform) const;
  /// Camera blur and pixel integration of a supersampled radiance image: the noise-free image.
  cv::Mat integrate(const cv::Mat& radiance) const;
  /// Shot and read noise, quantisation: the image a frame with noise `seed` shows.
  cv::Mat quantize(const cv::Mat& noise_free, std::uint64_t seed) const;
  /// integrate(renderFloat(camera, step, -1)), computed once per camera and step.
  const cv::Mat& noiseFree(CameraId camera, int step) const;
  /// Radiance at a hit; `lit` (optional) tells whether the projector's light reaches it.
  double radiance(const Hit& hit, int object, int step, double uniform, bool* lit = nullptr) const;
  cv::Mat renderAdaptive(CameraId camera, int step, double uniform) const;

  StereoMoireRig rig_;
  Scene scene_;
  ImagingParams params_;
  double r_ref_ = 550;
  struct Cache {
    std::mutex mutex;
    std::map<std::pair<int, int>, cv::Mat> images;  // (camera, step) -> noise-free image
  };
  std::shared_ptr<Cache> cache_ = std::make_shared<Cache>();
};

}  // namespace moire_pcl
