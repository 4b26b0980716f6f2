#pragma once
/// \file A projector light plane: the plane through the projector centre and one stripe edge.
#include "moire_pcl/common/edge_type.h"

#include <Eigen/Core>

#include <cmath>
#include <limits>

namespace moire_pcl {

/// One light plane, in the left-camera frame, millimetres.
/// `coefficients` = (a, b, c, d) with a unit normal; the normal is oriented so that points on the
/// side of the next plane in `StereoMoireRig::lightPlanes()` have positive signed distance. With
/// a pinhole projector the list follows increasing projector column; a rig given by planes only
/// lists them by increasing left-camera x across the working volume (edge types then read along
/// that direction).
struct LightPlane {
  Eigen::Vector4d coefficients = Eigen::Vector4d::Zero();
  EdgeType edge = EdgeType::Rising;
  /// Projector column of the edge, NaN when the rig is given by planes only.
  double column = std::numeric_limits<double>::quiet_NaN();
  /// Position in the rig's ordered plane list (0..K-1).
  int index = 0;

  Eigen::Vector3d normal() const { return coefficients.head<3>(); }
  double signedDistance(const Eigen::Vector3d& X) const {
    return coefficients.head<3>().dot(X) + coefficients[3];
  }
  /// Depth parameter t of the intersection with the ray X = origin + t * dir; NaN if parallel.
  double intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const {
    const double den = coefficients.head<3>().dot(dir);
    if (std::abs(den) < 1e-12) return std::numeric_limits<double>::quiet_NaN();
    return -(coefficients.head<3>().dot(origin) + coefficients[3]) / den;
  }
};

}  // namespace moire_pcl
