#pragma once
/// \file What a shape measurement of one cloud found (ShapeMeasurement fills it), and its text
/// and JSON forms. The report holds cloud units (metres); the text and JSON are in millimetres
/// (CONVENTIONS.md: measurement reports are in mm). A number that was not measured is printed as
/// "not found" with its reason in text, and as null with a "reason" in JSON.
#include "moire_pcl/measurement/cylinder_measurement.h"
#include "moire_pcl/measurement/plane_measurement.h"
#include "moire_pcl/measurement/width_measurement.h"

#include <optional>
#include <string>
#include <vector>

namespace moire_pcl {

struct ShapeReport {
  std::string source;              ///< what was measured (file name), set by the caller
  std::size_t points = 0;          ///< points in the cloud (with NaN holes)
  std::size_t finite_points = 0;
  /// Where the reference plane came from: "given", "given, refined on the cloud" or
  /// "dominant plane" (none given).
  std::string reference_source;
  std::optional<Eigen::Vector4f> reference_given;  ///< the plane the caller gave, if any
  PlaneResult reference;           ///< the reference plane used (success = false: none)
  double object_margin_m = 0;      ///< the margin used (see ShapeMeasurementParams)
  std::size_t object_points = 0;   ///< finite points in front of the reference plane (beyond the margin)
  pcl::Indices object;             ///< their indices
  bool planes_requested = false;
  std::vector<PlaneResult> faces;  ///< planes among the object points (largest first)
  std::optional<PlaneDistanceResult> thickness;
  std::optional<CylinderResult> cylinder;
  std::optional<WidthResult> width;
};

/// Human-readable report, mm.
std::string formatText(const ShapeReport& report);
/// JSON report (one object, mm; NaN as null).
std::string formatJson(const ShapeReport& report);

}  // namespace moire_pcl
