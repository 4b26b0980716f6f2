#include "moire_pcl/simulation/calibration_targets.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <cmath>
#include <memory>
#include <random>

namespace moire_pcl {

std::vector<cv::Point3f> ChessboardTarget::objectPoints() const {
  std::vector<cv::Point3f> pts;
  for (int j = 0; j < inner_corners.height; ++j)
    for (int i = 0; i < inner_corners.width; ++i)
      pts.emplace_back(static_cast<float>(i * square_mm), static_cast<float>(j * square_mm), 0.0f);
  return pts;
}

std::vector<Eigen::Vector3d> ChessboardTarget::outline() const {
  const double x0 = -square_mm - margin_mm, y0 = -square_mm - margin_mm;
  const double x1 = inner_corners.width * square_mm + margin_mm, y1 = inner_corners.height * square_mm + margin_mm;
  return {{x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0}};
}

Scene makeChessboardScene(const ChessboardTarget& b, const Eigen::Isometry3d& pose) {
  if (b.inner_corners.width < 2 || b.inner_corners.height < 2 || !(b.square_mm > 0) || b.margin_mm < 0)
    throw SceneError("chessboard: at least 2x2 inner corners, positive square size, non-negative margin");
  const double s = b.square_mm;
  const Eigen::Matrix3d R = pose.linear();
  const Eigen::Vector3d u = R.col(0), v = R.col(1), n = R.col(2);
  // Squares span [-s, nx s] x [-s, ny s] in board coordinates.
  const Eigen::Vector3d centre_b(0.5 * (b.inner_corners.width - 1) * s, 0.5 * (b.inner_corners.height - 1) * s, 0);
  const Eigen::Vector3d centre = pose * centre_b;
  const double hu = 0.5 * (b.inner_corners.width + 1) * s, hv = 0.5 * (b.inner_corners.height + 1) * s;
  AlbedoTexture checker;
  checker.kind = AlbedoTexture::Kind::Checker;
  checker.period_mm = 2 * s;
  checker.albedo = b.white_albedo;   // square (-1, -1), a corner square, is white
  checker.albedo2 = b.black_albedo;
  checker.local_frame = true;
  checker.origin = pose.translation();
  checker.axis_u = u;
  checker.axis_v = v;
  Scene scene;
  scene.add("board", std::make_shared<PlaneShape>(centre, u, v, hu, hv), checker);
  // White backing, behind the board as the cameras see it.
  const Eigen::Vector3d back = (n.dot(centre) > 0 ? n : Eigen::Vector3d(-n)) * 0.5;
  scene.add("margin", std::make_shared<PlaneShape>(centre + back, u, v, hu + b.margin_mm, hv + b.margin_mm),
            b.white_albedo);
  return scene;
}

namespace {
Eigen::Matrix3d rotXYZ(double ax, double ay, double az) {
  return (Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}
}  // namespace

std::vector<Eigen::Isometry3d> randomBoardPoses(const StereoMoireRig& rig, const ChessboardTarget& b, int count,
                                                const BoardPoseParams& p) {
  if (count < 0 || !(p.min_distance_mm > 0) || !(p.max_distance_mm >= p.min_distance_mm))
    throw SceneError("board poses: count >= 0 and 0 < min_distance_mm <= max_distance_mm");
  std::mt19937_64 rng(p.seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0), unit(0.0, 1.0);
  const double deg = M_PI / 180.0;
  const Eigen::Vector3d centre_b(0.5 * (b.inner_corners.width - 1) * b.square_mm,
                                 0.5 * (b.inner_corners.height - 1) * b.square_mm, 0);
  const auto outline = b.outline();
  std::vector<Eigen::Isometry3d> poses;
  int tries = 0;
  while (static_cast<int>(poses.size()) < count) {
    if (++tries > 20000 + 2000 * count) throw SceneError("board poses: the board does not fit both views; use a smaller board or a larger distance");
    const double z = p.min_distance_mm + unit(rng) * (p.max_distance_mm - p.min_distance_mm);
    const Eigen::Matrix3d R = rotXYZ(uni(rng) * p.max_tilt_deg * deg, uni(rng) * p.max_tilt_deg * deg,
                                     uni(rng) * p.max_roll_deg * deg);
    // Board centre on the ray through a random point of the central part of the left image.
    const CameraModel& L = rig.left();
    const Eigen::Vector2d px(L.cx() + 0.3 * uni(rng) * L.width(), L.cy() + 0.3 * uni(rng) * L.height());
    const Eigen::Vector3d C = L.backproject(px) * z;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = R;
    pose.translation() = C - R * centre_b;
    bool ok = true;
    for (const auto& q : outline) {
      const Eigen::Vector3d X = pose * q;
      Eigen::Vector2d a, c;
      if (!L.project(X, a) || !rig.right().project(rig.toRight(X), c)) {
        ok = false;
        break;
      }
      for (const auto& [pix, cam] : {std::pair{a, &L}, std::pair{c, &rig.right()}})
        if (pix.x() < p.margin_px || pix.y() < p.margin_px || pix.x() > cam->width() - 1 - p.margin_px ||
            pix.y() > cam->height() - 1 - p.margin_px)
          ok = false;
      if (!ok) break;
    }
    if (ok) poses.push_back(pose);
  }
  return poses;
}

std::vector<StereoFrame> renderChessboardViews(const StereoMoireRig& rig, const ChessboardTarget& board,
                                               const std::vector<Eigen::Isometry3d>& poses,
                                               const ImagingParams& imaging) {
  std::vector<StereoFrame> out(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    const VirtualRig vr(rig, makeChessboardScene(board, poses[i]), imaging);
    out[i].left.push_back(vr.renderUniform(CameraId::Left, 1.0, imaging.seed + 2 * i));
    out[i].right.push_back(vr.renderUniform(CameraId::Right, 1.0, imaging.seed + 2 * i + 1));
    out[i].seq = static_cast<std::uint32_t>(i);
  }
  return out;
}

StereoFrame renderPlaneView(const StereoMoireRig& rig, const Eigen::Vector4d& plane, const ImagingParams& imaging,
                            double albedo) {
  Scene scene;
  scene.add("plane", std::make_shared<PlaneShape>(plane), albedo);
  const VirtualRig vr(rig, scene, imaging);
  return vr.render(0);
}

}  // namespace moire_pcl
