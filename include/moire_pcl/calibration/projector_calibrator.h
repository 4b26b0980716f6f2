#pragma once
/// \file Projector calibration from stripe images of flat planes whose pose is known (a plane at
/// a measured distance, or a plane whose pose a chessboard on it gives).
///
/// Per plane view and camera: stripe edges (StripeEdgeDetector), linked across rows into edge
/// curves; each edge's camera ray meets the known plane, so a curve is a 3D line: the light plane
/// of that stripe edge cut by the view's plane. Lines of the left and right camera that coincide
/// in 3D are one light plane; the lines of a view are ordered across the plane and numbered
/// (rising and falling edges alternate; a missing edge leaves a gap of its spacing).
///
/// Stripe correspondence between views (which line at 420 mm is the same light plane as which
/// at 500 mm: an integer index shift per view, the 2-pi ambiguity again) is chosen by geometric
/// consistency: every light plane contains the projector centre and, stripes being vertical in
/// the projector, all of them contain one common line through it (a pencil of planes, whose
/// axis is the projector's vertical direction). For each hypothesis the planes are fitted with
/// that constraint and the RMS distance of all points to them is its score; the search keeps
/// the best hypotheses view by view (a beam) and the winner must beat the runner-up clearly.
/// Note: two parallel planes cannot decide it when the projector's axis is parallel to their
/// normal (a shifted index gives another perfect pencil, with a centre ~1/2 m away); the same
/// holds for some distance triples in simple ratios (400/500/600 mm). Use three or more
/// distances not in simple ratios (e.g. 420, 500, 610 mm), tilt a plane, or give a rough
/// projector position (Params::centre_hint_mm); an ambiguous set is reported, never guessed.
///
/// The light planes of stripe edges seen in two or more views are fitted one by one (the
/// residuals are the "plane fit" figures). Then the pinhole projector model is fitted to all
/// points (Levenberg-Marquardt over the projector pose, period, duty and offset): light plane of
/// column u = offset + (k + duty [falling]) period. Stripe planes fix neither the projector's
/// focal length and principal point apart from the pattern's period and offset (only their
/// ratios), nor the centre's position along the pencil axis: the focal length is given (or
/// follows from a known period), the principal point is chosen so that the observed stripes sit
/// in the middle of the projector image, and the centre is the point of the axis nearest the
/// left camera. When that model fits (RMS within max_model_rms_mm) the rig gets the pinhole
/// projector (all its stripe edges, seen or not); otherwise it gets the fitted light planes.
#include "moire_pcl/calibration/stereo_calibrator.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <limits>
#include <string>
#include <vector>

namespace moire_pcl {

/// Stripe images of one flat plane of known pose.
struct PlaneObservation {
  std::string name;
  Eigen::Vector4d plane = Eigen::Vector4d(0, 0, -1, 550);  ///< a x + b y + c z + d = 0, left frame, mm
  cv::Mat left, right;  ///< stripe images, 8/16-bit gray, of the rig's size; either may be empty
};

/// The plane z = distance in the left-camera frame (perpendicular to its optical axis, as the
/// seed's reference plane).
Eigen::Vector4d planeAtDistance(double distance_mm);

/// Pose of a chessboard seen by `camera` (the left camera: the plane is then in the rig frame).
struct BoardPlane {
  Eigen::Vector4d plane = Eigen::Vector4d::Zero();  ///< unit normal towards the camera, mm
  Eigen::Isometry3d board_to_camera = Eigen::Isometry3d::Identity();
  double rms_px = 0;  ///< reprojection RMS of the corners
};
/// Throws CalibrationError when no board is found.
BoardPlane planeFromBoard(const CameraModel& camera, const cv::Mat& image, const ChessboardDetector::Params& board,
                          double square_mm);

/// What one plane view contributed.
struct PlaneViewReport {
  std::string name;
  size_t edges_left = 0, edges_right = 0;  ///< stripe edges detected per image
  int lines = 0;                           ///< stripe lines (one light plane each) kept
  int lines_both = 0;                      ///< ... of which both cameras saw
  /// RMS distance between the left and the right camera's line of one light plane, mm: how well
  /// the camera calibration and the plane pose agree (0 for a perfect rig).
  double stereo_offset_mm = std::numeric_limits<double>::quiet_NaN();
  int first_plane = 0;  ///< global index of the view's first line (the correspondence chosen)
  double model_rms_mm = std::numeric_limits<double>::quiet_NaN();  ///< its points to the final planes
};

/// One light plane.
struct LightPlaneFit {
  int index = 0;  ///< global order, increasing projector column
  EdgeType edge = EdgeType::Rising;
  Eigen::Vector4d plane = Eigen::Vector4d::Zero();  ///< individual fit (views >= 2), left frame
  int views = 0;        ///< plane views that saw it
  size_t points = 0;
  double rms_mm = std::numeric_limits<double>::quiet_NaN();        ///< individual fit residual
  double model_rms_mm = std::numeric_limits<double>::quiet_NaN();  ///< residual to the pinhole model's plane
};

struct ProjectorCalibrationResult {
  std::vector<PlaneViewReport> views;
  std::vector<LightPlaneFit> planes;  ///< every stripe edge seen, in global order
  double plane_fit_rms_mm = 0;      ///< all points of planes seen in >= 2 views, to their own fits
  double plane_fit_worst_rms_mm = 0;
  double pencil_rms_mm = 0;         ///< all points, planes constrained to one common axis
  /// Score of the runner-up stripe correspondence over the chosen one's (RMS ratio; infinite
  /// when there was no other candidate).
  double correspondence_margin = std::numeric_limits<double>::infinity();
  Eigen::Vector3d axis_point = Eigen::Vector3d::Zero();  ///< pencil axis: point nearest the left camera
  Eigen::Vector3d axis_direction = Eigen::Vector3d::UnitY();
  bool pinhole = false;             ///< the pinhole model fits and went into the rig
  ProjectorModel projector;         ///< the fitted pinhole model (also when it does not fit)
  double model_rms_mm = 0;          ///< all points to the pinhole model's planes
  bool focal_given = false;         ///< projector focal length given (or from a known period)
  StereoMoireRig rig;               ///< the input cameras with the projector
  std::string report() const;
};

class ProjectorCalibrator {
 public:
  struct Params {
    StripeEdgeDetector::Params edges;
    int min_line_rows = 40;          ///< edge curves over fewer rows are dropped
    /// Edges link into curves with EdgeCurves (max_link_px = this); a curve piece continues one
    /// that ended up to `max_link_gap_rows` rows above when within this many px per row.
    double max_link_step_px = 1.5;
    int max_link_gap_rows = 3;       ///< rows a curve may skip
    double outlier_sigmas = 4.0;     ///< points farther from their line (robust sigmas) are dropped
    double merge_distance_mm = 3.0;  ///< left and right lines closer than this are one light plane
    int beam_width = 48;             ///< correspondence hypotheses kept per view
    int min_common_lines = 2;        ///< lines a view must share with the views before it
    /// The chosen correspondence must fit this many times better (RMS) than the runner-up.
    double min_correspondence_margin = 2.0;
    double max_pencil_rms_mm = 1.0;  ///< a correspondence worse than this is no correspondence
    /// Optional rough projector position (left frame, mm; e.g. measured with a tape): stripe
    /// correspondences whose projector axis passes farther than centre_hint_tolerance_mm from it
    /// are not considered. Decides sets that geometry alone cannot (two parallel planes at z1, z2:
    /// the alternatives' centres lie z1 z2 b / (z2 - z1) apart, b = stripe period / projector
    /// focal length; 454 mm for 550/650 mm on the seed rig, 171 mm for 420/610 mm). The
    /// tolerance must stay below half that spacing.
    bool use_centre_hint = false;
    Eigen::Vector3d centre_hint_mm = Eigen::Vector3d::Zero();
    double centre_hint_tolerance_mm = 150.0;
    // The pinhole model.
    int projector_width = 1024, projector_height = 768;  ///< projector resolution, px
    /// Projector focal length, px; 0 = from pattern_period_px when that is given, else
    /// projector_width (only the pattern's period and offset in projector pixels depend on it).
    double projector_focal_px = 0;
    double pattern_period_px = 0;    ///< known stripe period, px (0 = estimate)
    double max_model_rms_mm = 0.1;   ///< the pinhole model is used when it fits this well
    /// What goes into the rig: Auto = the pinhole model when it fits, else the light planes.
    enum class Output { Auto, Pinhole, LightPlanes } output = Output::Auto;
  };

  ProjectorCalibrator();
  explicit ProjectorCalibrator(const Params& params);
  const Params& params() const { return params_; }

  /// Calibrates the projector of `cameras` (its projector, if any, is replaced) from at least two
  /// plane views. Throws CalibrationError (too few views or stripe lines, ambiguous or
  /// inconsistent correspondence), ImageError (image of the wrong size or type).
  ProjectorCalibrationResult calibrate(const StereoMoireRig& cameras, const std::vector<PlaneObservation>& views) const;

 private:
  Params params_;
};

}  // namespace moire_pcl
