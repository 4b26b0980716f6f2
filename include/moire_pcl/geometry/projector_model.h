#pragma once
/// \file The projector as an inverse pinhole camera with a vertical stripe or sinusoid pattern
/// (CONVENTIONS.md, "Patterns"). X_proj = R * X_left + T; u_p = fx * x/z + s * y/z + cx.
#include "moire_pcl/geometry/light_plane.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace moire_pcl {

enum class PatternType { Stripes, Sinusoid };

std::string toString(PatternType t);
/// Parses "stripes" / "sinusoid"; throws ParameterError otherwise.
PatternType patternTypeFromString(const std::string& s);

/// The projected pattern, in projector pixels.
struct FringePattern {
  PatternType type = PatternType::Stripes;
  double period_px = 100.0;  ///< period along the projector row
  double duty = 0.5;         ///< lit fraction of a period (stripes)
  double offset_px = 0.0;    ///< column of the first rising edge / zero phase
  int steps = 4;             ///< N for sinusoid phase shifting

  /// Ideal pattern value in [0, 1] at projector column u (step k of N for sinusoids),
  /// blurred by a Gaussian of `blur_sigma_px` projector pixels (0 = sharp). `gamma` is the
  /// projector's response: it emits value^gamma of the pattern before its optics blur it (1 =
  /// linear; stripes, being 0 or 1, are unchanged by it). For sinusoids the blurred result is
  /// the Fourier series of cos^(2 gamma)(theta / 2), each harmonic damped by the blur, to
  /// 1e-6 for gamma >= 1 (below 1 the series converges slowly).
  double value(double u, double blur_sigma_px = 0.0, int step = 0, double gamma = 1.0) const;
};

class ProjectorModel {
 public:
  ProjectorModel() = default;
  ProjectorModel(const Eigen::Matrix3d& K, const Eigen::Matrix3d& R, const Eigen::Vector3d& T,
                 int width, int height, const FringePattern& pattern);

  const Eigen::Matrix3d& K() const { return K_; }
  const Eigen::Matrix3d& R() const { return R_; }
  const Eigen::Vector3d& T() const { return T_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const FringePattern& pattern() const { return pattern_; }
  void setPattern(const FringePattern& p) { pattern_ = p; }

  /// Projector centre in the left-camera frame.
  Eigen::Vector3d centre() const { return -R_.transpose() * T_; }
  /// Optical axis (unit) in the left-camera frame.
  Eigen::Vector3d axis() const { return R_.transpose().col(2); }

  /// Left-frame point to projector pixel; false when the point is behind the projector.
  bool project(const Eigen::Vector3d& X_left, Eigen::Vector2d& uv) const;
  /// True when (u, v) lies on the projector's image, [-0.5, w-0.5] x [-0.5, h-0.5].
  bool contains(const Eigen::Vector2d& uv) const {
    return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() <= width_ - 0.5 && uv.y() <= height_ - 0.5;
  }

  /// Plane through the projector centre and projector column `u` (left frame, unit normal,
  /// positive side = larger columns).
  Eigen::Vector4d columnPlane(double u) const;

  /// Stripe edge columns inside the projector image, in increasing order, with their types.
  /// Empty for sinusoid patterns. Throws ParameterError when the pattern would have more than
  /// rig_limits::kMaxLightPlanes edges (a period far below one pixel).
  std::vector<std::pair<double, EdgeType>> edgeColumns() const;
  /// Light planes of all stripe edges, ordered by column.
  std::vector<LightPlane> lightPlanes() const;

 private:
  Eigen::Matrix3d K_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T_ = Eigen::Vector3d::Zero();
  int width_ = 0, height_ = 0;
  FringePattern pattern_;
};

}  // namespace moire_pcl
