#pragma once
/// \file A randomized, seeded, reproducible family of rigs and scenes for the virtual rig: the
/// instrument for tuning the reconstruction's correspondence (the fringe-order problem) on
/// distributions of scenes rather than on the paper's five.
///
/// Scene `seed` is a pure function of (seed, RandomFamilyParams): the draws come from
/// std::mt19937_64 (its output sequence is fixed by the C++ standard) through our own
/// uniform mapping, never through std::*_distribution (implementation-defined output); what is
/// left to the platform is the last bit of the C library's sin/cos/exp/log, which the printed
/// and rig-file values do not show (test_random_scenes pins seed 1). The rig,
/// the objects, the imaging and the working ranges each draw from their own stream, always in
/// the same order, so narrowing one range (RandomFamilyParams::quick()'s image size, a smaller
/// period range) changes the values drawn from it and what follows from them, not the rest.
///
/// Each scene: two parallel cameras (R = I, T = (-b, 0, 0)), a stripe projector to the side,
/// turned towards the scene centre (built by makeSeedRig(), so the projector model is the one
/// of the paper scenes), 1-6 objects (tilted finite planes, rotated boxes, cylinders, spheres)
/// placed along rays inside the left camera's view, optionally a large background plane behind
/// them, and randomized imaging (ambient, blur, noise, projector level).
#include "moire_pcl/simulation/paper_scenes.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace moire_pcl {

/// Ranges of the family. Every draw is uniform in [min, max] unless said otherwise; a caller may
/// narrow any range (min == max fixes the value).
struct RandomFamilyParams {
  // --- Rig
  /// Camera image sizes, one drawn with equal probability.
  std::vector<cv::Size> image_sizes = {{640, 480}, {800, 600}, {1024, 768}, {1280, 1024}};
  double min_focal_px = 500, max_focal_px = 1500;
  double min_baseline_mm = 7, max_baseline_mm = 50;
  /// |x| of the projector centre; the side (left or right of the cameras) is drawn too.
  double min_projector_offset_mm = 120, max_projector_offset_mm = 350;
  double max_projector_depth_mm = 40;   ///< projector centre z in [-max, +max] (behind / ahead)
  double max_aim_error_deg = 4;         ///< projector yaw = aim at the scene centre +- this
  /// Stripe period in the left image at the scene centre (the aim point, a surface facing the
  /// cameras), drawn log-uniformly so that narrow stripes, the hard case, are not rare.
  double min_period_image_px = 8, max_period_image_px = 100;
  double min_duty = 0.3, max_duty = 0.7;
  /// Stripes (single shot) or the sinusoid form of the same scene (N-step phase shifting; its
  /// period is the stripe period drawn above). Not drawn: it changes no other value.
  PatternType pattern = PatternType::Stripes;
  int steps = 4;
  /// Projector resolutions, one drawn; its focal length is then chosen so that the projector
  /// image covers every surface point the left camera sees (with 2 % margin).
  std::vector<cv::Size> projector_sizes = {{1024, 768}, {1280, 800}, {1920, 1080}};

  // --- Scene (depths are z in the left-camera frame)
  int min_objects = 1, max_objects = 6;
  double min_depth_mm = 300, max_depth_mm = 1500;  ///< object centres stay in this range
  /// Scene centre z drawn in [min_depth_mm, max_depth_mm]; object centres at
  /// centre * (1 +- depth_spread), clipped to the range.
  double depth_spread = 0.25;
  double max_plane_tilt_deg = 60;       ///< finite planes, tilt from facing the camera
  double background_probability = 0.5; ///< a large plane behind the objects
  double max_background_tilt_deg = 30;  ///< (less when needed to keep it within +-35 % in depth)
  double min_albedo = 0.2, max_albedo = 1.0;

  // --- Imaging (grey levels on the 8-bit scale)
  double min_ambient_gl = 0, max_ambient_gl = 40;
  double min_camera_blur_px = 0.4, max_camera_blur_px = 1.2;
  /// Projector defocus sigma in projector pixels, at most 10 % of the projector's period.
  double min_projector_blur_px = 0.3, max_projector_blur_px = 1.0;
  double min_read_noise_gl = 0.5, max_read_noise_gl = 3.0;
  /// White surface facing the projector at the scene centre; nearer, brighter objects then
  /// saturate a little in some scenes.
  double min_projector_level_gl = 130, max_projector_level_gl = 270;
  int supersampling = 4;  ///< rays per pixel side (ImagingParams::supersampling)

  // --- Working ranges (what a user would give the reconstruction)
  /// Width of the disparity window, in stripe periods of the left image (the figure:
  /// three), for the cameras-only variant and for stereo-moire; widened to hold every true depth.
  double cameras_only_window_periods = 3;
  double stereo_moire_window_periods = 3;

  /// The CI preset: 640x480 only, everything else as the full family.
  static RandomFamilyParams quick();
  /// Throws ParameterError for an empty or inverted range.
  void validate() const;
};

/// A working range (z in the left-camera frame, mm), e.g. StereoMoireReconstructor::Params'.
struct WorkingRange {
  double min_depth_mm = 0, max_depth_mm = 0;
};

/// One object of a random scene, as drawn.
struct RandomObjectInfo {
  std::string kind;        ///< "plane" | "box" | "cylinder" | "sphere" | "background"
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< left frame, mm
  double radius_mm = 0;    ///< bounding-sphere radius (0 for the unbounded background)
  double tilt_deg = 0;     ///< planes and background
  double albedo = 0;
};

/// What a random scene is, beyond the SimulatedSetup: the drawn values and the working ranges.
struct RandomSceneInfo {
  std::uint64_t seed = 0;
  double period_image_px = 0;    ///< left-image stripe period at the scene centre
  double scene_depth_mm = 0;     ///< z of the scene centre (the projector's aim point)
  Eigen::Vector3d aim_point = Eigen::Vector3d::Zero();
  double projector_period_px = 0;
  /// Left-image distance between the predictions of two adjacent fringe orders of one edge type
  /// for the right camera's ray through the scene centre, px: how well the cameras can tell the
  /// orders apart there (the stereo baseline's share of the projector's, times the period).
  double order_spacing_px = 0;
  /// Depth range of every surface point the left camera sees (a 4-px grid, widened by 2 %).
  double true_min_depth_mm = 0, true_max_depth_mm = 0;
  /// Share of the left image's pixels (same grid) showing an object other than the background.
  double object_pixel_fraction = 0;
  /// Working ranges to give the reconstruction: a disparity window of the configured number
  /// of periods holding every true depth, placed at random around them.
  WorkingRange stereo_moire, cameras_only;
  std::vector<RandomObjectInfo> objects;
};

/// Builds scene `seed` of the family. The setup's rig has the projector; the reference plane
/// is the background plane when there is one (none otherwise); `reference_scene` holds only the
/// background. Throws ParameterError for invalid params.
SimulatedSetup makeRandomScene(std::uint64_t seed, const RandomFamilyParams& params = {},
                               RandomSceneInfo* info = nullptr);

/// One paragraph saying what the family holds, from its ranges (for reports and --help).
std::string describeFamily(const RandomFamilyParams& params);

/// Left-image distance between adjacent fringe orders' predictions along the right camera's ray
/// through `point` (left frame, mm): the depth step along the ray that moves the projector column
/// by one pattern period, seen from the left camera. NaN where the point projects into neither.
double orderSpacingAt(const StereoMoireRig& rig, const Eigen::Vector3d& point);

/// The cameras-only variant: the same rig without its projector (the images are still rendered
/// with the projector; the reconstruction must then match the cameras alone).
StereoMoireRig camerasOnly(const StereoMoireRig& rig);

}  // namespace moire_pcl
