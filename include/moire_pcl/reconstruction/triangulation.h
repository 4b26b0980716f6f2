#pragma once
/// \file Triangulation on a rectified rig, one copy of each for every method:
///   - eq. (4), z = T f / d: the two camera rays alone (stripe stereo, Gray code, stereo-moire's
///     paper-faithful `DepthMode::Stereo`);
///   - ray-plane: the right camera ray intersected with a light plane;
///   - fused: the point on a light plane that best explains both camera observations, weighted
///     by their position uncertainties (least squares over the three rays).
/// And the light-plane fan in the rectified frame: on a row-aligned rig a plane's predicted
/// columns and its inverse depth are affine in (x_R, row), so a candidate costs two
/// multiply-adds and the fused depth has a closed form.
/// Depths are computed as inverse depths w = 1/z (mm^-1); points are returned in the
/// left-camera frame, mm.
#include "moire_pcl/geometry/light_plane.h"
#include "moire_pcl/geometry/rectification.h"

#include <Eigen/Core>

namespace moire_pcl {

/// A light plane in the rectified frame with its affine image forms. On the plane, at inverse
/// depth w and rectified row v: x_R = p_R(v) + qR w and x_L = p_L(v) + qL w, p_L = p_R - dcx.
struct RectifiedLightPlane {
  double a = 0, b = 0;    ///< p_R(v) = a + b v : right-image column of the plane at w = 0
  double qL = 0, qR = 0;  ///< d x_L / d w, d x_R / d w
  double inv_qR = 0;
  double nx = 0, ny = 0, nz = 0, d = 0;  ///< the plane, rectified frame, unit normal, mm
  int index = -1;         ///< index into StereoMoireRig::lightPlanes()
};

class Triangulation {
 public:
  Triangulation() = default;
  explicit Triangulation(const StereoRectification& rect);

  double dcx() const { return dcx_; }  ///< cx_R - cx_L, px
  double fb() const { return fb_; }    ///< f B, px mm

  /// `plane` (left-camera frame) in the rectified frame, and the edge type the images see it
  /// as. Throws RigError (key light_planes) for a plane that cannot be triangulated against the
  /// horizontal baseline (nearly parallel to it, or through a camera centre).
  RectifiedLightPlane rectify(const LightPlane& plane, EdgeType& image_type) const;

  /// Eq. (4) as an inverse depth, from the rectified columns of the two edges (floats, as the
  /// edges carry them) or from a rectified disparity x_L - x_R.
  double stereoInverseDepth(float x_left, float x_right) const { return disparityInverseDepth(x_left - x_right); }
  double disparityInverseDepth(double disparity_px) const { return (disparity_px + dcx_) / fb_; }
  /// Its inverse: the rectified disparity x_L - x_R of a point at depth z (a working range's window).
  double depthDisparity(double z_mm) const { return fb_ / z_mm - dcx_; }
  /// The right camera ray of column `x_right` in row `v` meets the plane at this inverse depth.
  static double planeInverseDepth(const RectifiedLightPlane& c, double x_right, int v) {
    const double pR = c.a + c.b * v;
    return (x_right - pR) * c.inv_qR;
  }
  /// The inverse depth on the plane whose projections best fit both edges, each weighted by
  /// the inverse variance of its position (sigma_left, sigma_right in px).
  double fusedInverseDepth(const RectifiedLightPlane& c, double x_left, double x_right, int v, double sigma_left,
                           double sigma_right) const;

  /// The point at inverse depth w on the left camera ray of (x_left, v) (eq. 4's point).
  Eigen::Vector3d pointOnLeftRay(double x_left, int v, double w) const;
  /// The point at inverse depth w on plane c in row v.
  Eigen::Vector3d pointOnPlane(const RectifiedLightPlane& c, int v, double w) const;

 private:
  StereoRectification rect_;  // a shallow copy: its remap tables are shared
  double dcx_ = 0, fb_ = 1;
};

}  // namespace moire_pcl
