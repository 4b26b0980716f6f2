#include "moire_pcl/reconstruction/moire_profilometry.h"

#include "moire_pcl/common/exceptions.h"

#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace moire_pcl {


MoireProfilometry::MoireProfilometry(const StereoMoireRig& rig) : MoireProfilometry(rig, Params()) {}

MoireProfilometry::MoireProfilometry(const StereoMoireRig& rig, const Params& params) : rig_(rig), params_(params) {
  rig_.validate();
  if (rig_.lightPlanes().empty())
    throw RigError("light_planes", "plain moire needs a stripe projector (pinhole model or light_planes)");
  if (!rig_.referencePlane()) throw RigError("reference_plane", "plain moire needs the rig's reference plane");
  if (!(params.min_depth_mm > 0) || !(params.max_depth_mm > params.min_depth_mm))
    throw ParameterError("working range must satisfy 0 < min_depth_mm < max_depth_mm");
  rect_ = StereoRectification(rig_, params.rectification);
  reference_ = rect_.planeToRectified(*rig_.referencePlane());
  for (const LightPlane& lp : rig_.lightPlanes()) {
    const Eigen::Vector4d q = rect_.planeToRectified(lp.coefficients);
    planes_.push_back(q);
    image_type_.push_back((q[0] > 0) == (lp.edge == EdgeType::Rising) ? EdgeType::Rising : EdgeType::Falling);
  }
}

void MoireProfilometry::setReference(const cv::Mat& reference) {
  const cv::Size size = rect_.imageSize();
  rect_.checkImage(reference, "reference image");
  cv::Mat img;
  if (params_.use_right_camera) rect_.rectifyRight(reference, img);
  else rect_.rectifyLeft(reference, img);
  StripeEdges edges;
  StripeEdgeDetector(params_.edges).detect(img, edges);
  const double fx = rect_.fx(), fy = rect_.fy(), cy = rect_.cy();
  const double cx = params_.use_right_camera ? rect_.cxRight() : rect_.cxLeft();
  const Eigen::Vector3d o(params_.use_right_camera ? rect_.baseline() : 0.0, 0, 0);
  ref_rows_.assign(size.height, {});
  for (int v = 0; v < size.height; ++v) {
    for (int i = 0; i < edges.count(v); ++i) {
      const StripeEdge& e = edges.row(v)[i];
      const Eigen::Vector3d dir((e.x - cx) / fx, (v - cy) / fy, 1.0);
      const double den = reference_.head<3>().dot(dir);
      if (std::abs(den) < 1e-12) continue;
      const Eigen::Vector3d X = o + dir * (-(reference_.head<3>().dot(o) + reference_[3]) / den);
      // Label: the light plane of this edge's type nearest to the reference-plane point.
      int best = -1;
      double bd = 1e30;
      for (size_t k = 0; k < planes_.size(); ++k) {
        if (image_type_[k] != e.type) continue;
        const double dist = std::abs(planes_[k].head<3>().dot(X) + planes_[k][3]);
        if (dist < bd) {
          bd = dist;
          best = static_cast<int>(k);
        }
      }
      if (best >= 0) ref_rows_[v].push_back({e.x, static_cast<float>(best)});
    }
  }
}

void MoireProfilometry::match(const cv::Mat& image, Workspace& ws) const {
  if (!hasReference()) throw ParameterError("plain moire: setReference() must be called before match()");
  const cv::Size size = rect_.imageSize();
  rect_.checkImage(image, "image");
  if (params_.use_right_camera) rect_.rectifyRight(image, ws.image_);
  else rect_.rectifyLeft(image, ws.image_);
  StripeEdgeDetector(params_.edges).detect(ws.image_, ws.edges_);
  ws.matches_.clear();
  const double fx = rect_.fx(), fy = rect_.fy(), cy = rect_.cy();
  const double cx = params_.use_right_camera ? rect_.cxRight() : rect_.cxLeft();
  const Eigen::Vector3d o(params_.use_right_camera ? rect_.baseline() : 0.0, 0, 0);
  for (int v = 0; v < size.height; ++v) {
    const auto& ref = ref_rows_[v];
    if (ref.size() < 2) continue;
    for (int i = 0; i < ws.edges_.count(v); ++i) {
      const StripeEdge& e = ws.edges_.row(v)[i];
      // Reference fringe coordinate (fractional light-plane index) at this column.
      auto it = std::upper_bound(ref.begin(), ref.end(), e.x, [](float x, const RefEdge& r) { return x < r.x; });
      if (it == ref.begin() || it == ref.end()) continue;
      const RefEdge& a = *(it - 1);
      const RefEdge& b = *it;
      const double phi = a.label + (e.x - a.x) / (b.x - a.x) * (b.label - a.label);
      // N = 0: the plane of this edge's type with the smallest fringe shift.
      int best = -1;
      double bd = 1e30;
      for (size_t k = 0; k < planes_.size(); ++k) {
        if (image_type_[k] != e.type) continue;
        const double shift = std::abs(static_cast<double>(k) - phi);
        if (shift < bd) {
          bd = shift;
          best = static_cast<int>(k);
        }
      }
      if (best < 0) continue;
      const Eigen::Vector3d dir((e.x - cx) / fx, (v - cy) / fy, 1.0);
      const Eigen::Vector4d& P = planes_[best];
      const double den = P.head<3>().dot(dir);
      if (std::abs(den) < 1e-12) continue;
      const double t = -(P.head<3>().dot(o) + P[3]) / den;
      const Eigen::Vector3d X = o + t * dir;
      if (!(X.z() >= params_.min_depth_mm && X.z() <= params_.max_depth_mm)) continue;
      EdgeMatch m;
      m.x_left = e.x;
      m.x_right = std::numeric_limits<float>::quiet_NaN();
      m.row = v;
      m.plane = rig_.lightPlanes()[best].index;
      m.intensity = e.bright;
      m.point_mm = rect_.pointToLeft(X).cast<float>();
      ws.matches_.push_back(m);
    }
  }
}

template <typename PointT>
void MoireProfilometry::reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const {
  requireSingleShot(frame, "moire profilometry");
  match(params_.use_right_camera ? frame.right.front() : frame.left.front(), ws);
  matchesToCloud(ws.matches(), rect_.imageSize(), true, cloud);
  setCloudHeader(frame, params_.frame_id, cloud);
}

template void MoireProfilometry::reconstruct<pcl::PointXYZ>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZ>&, Workspace&) const;
template void MoireProfilometry::reconstruct<pcl::PointXYZI>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZI>&, Workspace&) const;

}  // namespace moire_pcl
