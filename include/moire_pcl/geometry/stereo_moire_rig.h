#pragma once
/// \file The rig: two cameras and (optionally) a projector, in the left-camera frame, mm.
/// Read and written as the rig file of CONVENTIONS.md (OpenCV FileStorage YAML).
#include "moire_pcl/geometry/camera_model.h"
#include "moire_pcl/geometry/light_plane.h"
#include "moire_pcl/geometry/projector_model.h"
#include "moire_pcl/common/rig_limits.h"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace moire_pcl {

/// Why `plane` (a, b, c, d with a x + b y + c z + d = 0, mm, left-camera frame, any scale) cannot
/// be a reference plane, or "" when it can: a finite non-zero normal, at most
/// rig_limits::kMaxDistanceMm from the left camera, and in front of it (the point of the plane
/// nearest to the camera has z > 0).
std::string referencePlaneProblem(const Eigen::Vector4d& plane);

/// Two cameras with X_right = R * X_left + T, a projector given as a pinhole model or by its light
/// planes (or not yet calibrated), and an optional reference plane.
class StereoMoireRig {
 public:
  StereoMoireRig() = default;
  StereoMoireRig(const CameraModel& left, const CameraModel& right, const Eigen::Matrix3d& R,
                 const Eigen::Vector3d& T);

  /// Reads a rig file; throws RigError naming the key on any problem (missing key, wrong matrix
  /// size, non-finite value, singular camera matrix, projector behind the cameras, zero period,
  /// a number outside rig_limits...). Every number is checked before anything is built from it.
  static StereoMoireRig load(const std::string& path);
  /// Reads a rig file's content from memory (YAML, or XML/JSON as OpenCV's FileStorage detects
  /// it); the same checks and errors as load(), IoError when the text does not parse.
  static StereoMoireRig loadFromString(const std::string& text);
  /// Writes a rig file (YAML). Throws IoError when the file cannot be written.
  void save(const std::string& path) const;

  /// Re-checks every invariant; throws RigError (the same checks `load` does).
  void validate() const;

  const CameraModel& left() const { return left_; }
  const CameraModel& right() const { return right_; }
  const Eigen::Matrix3d& R() const { return R_; }
  const Eigen::Vector3d& T() const { return T_; }
  void setCameras(const CameraModel& left, const CameraModel& right, const Eigen::Matrix3d& R,
                  const Eigen::Vector3d& T);

  /// Right camera centre in the left frame, and the baseline length |T| in mm.
  Eigen::Vector3d rightCentre() const { return -R_.transpose() * T_; }
  double baseline() const { return T_.norm(); }

  /// 3x4 projection matrices of the paper, M_L = K1 [I | 0] and M_R = K2 [R | T]
  /// (distortion-free part of the model).
  Eigen::Matrix<double, 3, 4> leftProjectionMatrix() const;
  Eigen::Matrix<double, 3, 4> rightProjectionMatrix() const;

  /// Left-frame point to the right camera frame.
  Eigen::Vector3d toRight(const Eigen::Vector3d& X_left) const { return R_ * X_left + T_; }

  bool hasProjector() const { return projector_.has_value(); }
  const ProjectorModel& projector() const;  ///< throws RigError("projector_matrix") when absent
  /// Sets a pinhole projector; the light planes are derived from its pattern. Throws RigError when
  /// its size or pattern is outside rig_limits (checked before the planes are built).
  void setProjector(const ProjectorModel& projector);
  /// Describes the projector by its light planes only (drops any pinhole model), given in any
  /// order. They are sorted by where they cross the working volume along the left camera's x
  /// axis, re-indexed in that order and oriented so that the next plane lies on the positive
  /// side; each edge type is read as seen along increasing left-image x. Throws RigError for a
  /// plane that is not finite.
  void setLightPlanes(const std::vector<LightPlane>& planes);
  /// Cameras only (projector not calibrated).
  void clearProjector();
  /// Ordered light planes (empty for cameras-only rigs and sinusoid patterns).
  const std::vector<LightPlane>& lightPlanes() const { return planes_; }

  const std::optional<Eigen::Vector4d>& referencePlane() const { return reference_plane_; }
  /// (a, b, c, d), a x + b y + c z + d = 0; normalised to a unit normal pointing at the cameras.
  /// Throws RigError("reference_plane") for a plane referencePlaneProblem() refuses.
  void setReferencePlane(const std::optional<Eigen::Vector4d>& plane);

  /// True when the images are already row-aligned (R = I, T along x, equal fy and cy, no
  /// distortion or skew): the reconstruction then needs no rectification.
  bool isRowAligned(double tolerance = 1e-9) const;

 private:
  CameraModel left_, right_;
  Eigen::Matrix3d R_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T_ = Eigen::Vector3d::Zero();
  std::optional<ProjectorModel> projector_;
  std::vector<LightPlane> planes_;
  bool planes_only_ = false;  // projector given by light planes, no pinhole model
  std::optional<Eigen::Vector4d> reference_plane_;
};

}  // namespace moire_pcl
