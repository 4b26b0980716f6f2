#include "moire_pcl/reconstruction/triangulation.h"

#include "moire_pcl/common/exceptions.h"

#include <cmath>
#include <string>

namespace moire_pcl {

Triangulation::Triangulation(const StereoRectification& rect)
    : rect_(rect), dcx_(rect.cxRight() - rect.cxLeft()), fb_(rect.fx() * rect.baseline()) {}

RectifiedLightPlane Triangulation::rectify(const LightPlane& lp, EdgeType& image_type) const {
  const Eigen::Vector4d q = rect_.planeToRectified(lp.coefficients);
  RectifiedLightPlane c;
  c.nx = q[0];
  c.ny = q[1];
  c.nz = q[2];
  c.d = q[3];
  // A plane containing the x direction cannot be triangulated against a horizontal baseline.
  if (std::abs(c.nx) < 0.05)
    throw RigError("light_planes", "light plane " + std::to_string(lp.index) +
                                       " is nearly parallel to the baseline (stripes must cross the image rows)");
  if (std::abs(c.d) < 1e-6)
    throw RigError("light_planes", "light plane " + std::to_string(lp.index) + " passes through the left camera centre");
  // On the plane, X/Z = -(ny Y/Z + nz + d w) / nx with Y/Z = (v - cy) / fy, so
  // x_L = cxL + fx X/Z = pL(v) + qL w and x_R = x_L + dcx - fx B w.
  const double fx = rect_.fx(), fy = rect_.fy(), cxL = rect_.cxLeft(), cy = rect_.cy();
  const double pL_a = cxL - fx * (c.nz - c.ny * cy / fy) / c.nx;
  const double pL_b = -fx * c.ny / (fy * c.nx);
  c.a = pL_a + dcx_;
  c.b = pL_b;
  c.qL = -fx * c.d / c.nx;
  c.qR = c.qL - fb_;
  if (std::abs(c.qR) < 1e-9)
    throw RigError("light_planes", "light plane " + std::to_string(lp.index) + " contains the right camera centre");
  c.inv_qR = 1.0 / c.qR;
  c.index = lp.index;
  // Edge type as the images see it: columns grow with image x when nx > 0.
  image_type = (c.nx > 0) == (lp.edge == EdgeType::Rising) ? EdgeType::Rising : EdgeType::Falling;
  return c;
}

double Triangulation::fusedInverseDepth(const RectifiedLightPlane& c, double x_left, double x_right, int v,
                                        double sigma_left, double sigma_right) const {
  const double pR = c.a + c.b * v, pL = pR - dcx_;
  const double il = 1.0 / (sigma_left * sigma_left), ir = 1.0 / (sigma_right * sigma_right);
  return (c.qL * (x_left - pL) * il + c.qR * (x_right - pR) * ir) / (c.qL * c.qL * il + c.qR * c.qR * ir);
}

Eigen::Vector3d Triangulation::pointOnLeftRay(double x_left, int v, double w) const {
  const double Z = 1.0 / w, Y = (v - rect_.cy()) / rect_.fy() * Z;
  const double X = (x_left - rect_.cxLeft()) / rect_.fx() * Z;
  return rect_.pointToLeft(Eigen::Vector3d(X, Y, Z));
}

Eigen::Vector3d Triangulation::pointOnPlane(const RectifiedLightPlane& c, int v, double w) const {
  const double Z = 1.0 / w, Y = (v - rect_.cy()) / rect_.fy() * Z;
  const double X = -(c.ny * Y + c.nz * Z + c.d) / c.nx;
  return rect_.pointToLeft(Eigen::Vector3d(X, Y, Z));
}

}  // namespace moire_pcl
