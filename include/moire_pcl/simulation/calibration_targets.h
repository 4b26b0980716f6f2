#pragma once
/// \file Calibration targets for the virtual rig: a printed chessboard in any pose (checker albedo
/// in the board's own frame, white margin), random board poses that both cameras see whole, and
/// flat planes lit by the stripe pattern. The truth of a calibration from these views is the rig
/// that rendered them.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/simulation/scene.h"
#include "moire_pcl/simulation/virtual_rig.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace moire_pcl {

/// A flat chessboard. Board frame: inner corner (i, j) at (i * square, j * square, 0), x along
/// the rows of corners, z = x cross y (away from a camera that sees the board upright).
struct ChessboardTarget {
  cv::Size inner_corners{9, 6};  ///< corners per row x per column (OpenCV's pattern size)
  double square_mm = 25.0;
  double margin_mm = 20.0;       ///< white border around the outer squares
  double white_albedo = 0.85;
  double black_albedo = 0.08;

  /// Inner corners in board coordinates, row by row (OpenCV's order), mm.
  std::vector<cv::Point3f> objectPoints() const;
  /// The four outer corners of the white margin, board coordinates.
  std::vector<Eigen::Vector3d> outline() const;
};

/// The board in pose `board_to_left` (X_left = pose * X_board): the checker on a rectangle and a
/// white backing rectangle 0.5 mm behind it that forms the margin.
Scene makeChessboardScene(const ChessboardTarget& board, const Eigen::Isometry3d& board_to_left);

struct BoardPoseParams {
  double min_distance_mm = 380.0;  ///< board centre z in the left frame
  double max_distance_mm = 650.0;
  double max_tilt_deg = 35.0;      ///< turn about the board's x and y axes, each uniform in +-this
  double max_roll_deg = 15.0;      ///< turn about the board normal
  double margin_px = 12.0;         ///< the whole board (with its margin) this far inside both images
  std::uint64_t seed = 7;
};

/// `count` random poses in which both cameras of `rig` see the whole board. Throws SceneError
/// when no such pose is found (board too large for the view).
std::vector<Eigen::Isometry3d> randomBoardPoses(const StereoMoireRig& rig, const ChessboardTarget& board, int count,
                                                const BoardPoseParams& params = {});

/// Both cameras' images of the board in each pose, the projector lighting uniformly
/// (VirtualRig::renderUniform); view i uses noise seeds imaging.seed + 2i and + 2i + 1.
std::vector<StereoFrame> renderChessboardViews(const StereoMoireRig& rig, const ChessboardTarget& board,
                                               const std::vector<Eigen::Isometry3d>& poses,
                                               const ImagingParams& imaging);

/// Both cameras' images of the flat plane `plane` (a x + b y + c z + d = 0, left frame, mm) of
/// uniform `albedo`, lit by the rig's stripe pattern.
StereoFrame renderPlaneView(const StereoMoireRig& rig, const Eigen::Vector4d& plane, const ImagingParams& imaging,
                            double albedo = 0.8);

}  // namespace moire_pcl
