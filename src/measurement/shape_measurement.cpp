#include "moire_pcl/measurement/shape_measurement.h"

#include "moire_pcl/measurement/impl/shape_measurement.hpp"

#include <pcl/point_types.h>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace moire_pcl {

template class ShapeMeasurement<pcl::PointXYZ>;
template class ShapeMeasurement<pcl::PointXYZI>;

namespace {

constexpr double kMm = 1e3;
constexpr double kDeg = 180.0 / M_PI;

std::string num(double v, int decimals = 3) {
  if (!std::isfinite(v)) return "nan";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

std::string vec(const Eigen::Vector3f& v, double scale, int decimals) {
  return "(" + num(v.x() * scale, decimals) + ", " + num(v.y() * scale, decimals) + ", " + num(v.z() * scale, decimals) + ")";
}

std::string pct(double r) { return num(100.0 * r, 1) + " %"; }

std::string planeText(const PlaneResult& p) {
  if (!p.success) return "not found (" + p.reason + ")";
  std::ostringstream s;
  s << "normal " << vec(p.coefficients.head<3>(), 1.0, 5) << ", d " << num(p.coefficients[3] * kMm) << " mm; " << p.inliers.size()
    << " inliers of " << p.candidates << " (" << pct(p.inlier_ratio) << "), RMS " << num(p.rms_m * kMm) << " mm, peak-to-valley "
    << num(p.peak_to_valley_m * kMm) << " mm, centroid " << vec(p.centroid, kMm, 1) << " mm";
  return s.str();
}

// ---- a minimal JSON writer (numbers in mm; NaN as null)
class Json {
 public:
  Json& open(const std::string& key = "") { return raw(key, "{"), push('}'); }
  Json& openArray(const std::string& key = "") { return raw(key, "["), push(']'); }
  Json& close() {
    const char c = stack_.back();
    stack_.pop_back();
    first_ = false;
    out_ << "\n" << indent() << c;
    return *this;
  }
  Json& value(const std::string& key, double v, int decimals = 4) { return raw(key, std::isfinite(v) ? num(v, decimals) : "null"); }
  Json& integer(const std::string& key, std::size_t v) { return raw(key, std::to_string(v)); }
  Json& boolean(const std::string& key, bool v) { return raw(key, v ? "true" : "false"); }
  Json& string(const std::string& key, const std::string& v) { return raw(key, quote(v)); }
  Json& nullable(const std::string& key, const std::string& v) { return raw(key, v.empty() ? "null" : quote(v)); }
  Json& vector(const std::string& key, const Eigen::Vector3f& v, double scale, int decimals) {
    auto f = [&](float x) { return std::isfinite(x) ? num(x * scale, decimals) : std::string("null"); };
    return raw(key, "[" + f(v.x()) + ", " + f(v.y()) + ", " + f(v.z()) + "]");
  }
  std::string str() const { return out_.str() + "\n"; }

 private:
  Json& push(char c) {
    stack_.push_back(c);
    first_ = true;
    return *this;
  }
  Json& raw(const std::string& key, const std::string& v) {
    if (!stack_.empty()) out_ << (first_ ? "\n" : ",\n") << indent();
    first_ = false;
    if (!key.empty()) out_ << quote(key) << ": ";
    out_ << v;
    return *this;
  }
  std::string indent() const { return std::string(2 * stack_.size(), ' '); }
  static std::string quote(const std::string& s) {
    std::string q = "\"";
    for (char c : s) {
      switch (c) {
        case '"': q += "\\\""; break;
        case '\\': q += "\\\\"; break;
        case '\n': q += "\\n"; break;
        case '\t': q += "\\t"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            char b[8];
            std::snprintf(b, sizeof b, "\\u%04x", c);
            q += b;
          } else {
            q += c;
          }
      }
    }
    return q + "\"";
  }
  std::ostringstream out_;
  std::string stack_;
  bool first_ = true;
};

void planeJson(Json& j, const std::string& key, const PlaneResult& p) {
  j.open(key).boolean("found", p.success).nullable("reason", p.reason);
  j.vector("normal", p.coefficients.head<3>(), 1.0, 6).value("d_mm", p.coefficients[3] * kMm);
  j.integer("inliers", p.inliers.size()).integer("candidates", p.candidates).value("inlier_ratio", p.inlier_ratio, 4);
  j.value("rms_mm", p.rms_m * kMm).value("peak_to_valley_mm", p.peak_to_valley_m * kMm);
  j.vector("centroid_mm", p.centroid, kMm, 3);
  j.close();
}

}  // namespace

std::string formatText(const ShapeReport& r) {
  std::ostringstream s;
  s << "cloud: " << (r.source.empty() ? std::string("(in memory)") : r.source) << ": " << r.points << " points, "
    << r.finite_points << " finite\n";
  s << "reference plane (" << r.reference_source << "): " << planeText(r.reference) << "\n";
  s << "object: " << r.object_points << " points off the reference plane by more than " << num(r.object_margin_m * kMm, 2)
    << " mm\n";
  if (r.planes_requested) {
    if (r.faces.empty() || !r.faces.front().success)
      s << "faces: not found (" << (r.faces.empty() ? std::string("no object points") : r.faces.front().reason) << ")\n";
    for (std::size_t k = 0; k < r.faces.size(); ++k)
      if (r.faces[k].success) s << "face " << k + 1 << ": " << planeText(r.faces[k]) << "\n";
  }
  if (r.thickness) {
    const PlaneDistanceResult& t = *r.thickness;
    if (!t.success) {
      s << "thickness: not found (" << t.reason << ")\n";
    } else {
      s << "thickness (face to reference plane): " << num(t.distance_m * kMm) << " mm; face " << t.face.inliers.size()
        << " inliers, RMS " << num(t.face.rms_m * kMm) << " mm, " << num(t.angle_rad * kDeg, 2)
        << " deg from parallel, spread of the face's distances " << num(t.distance_std_m * kMm) << " mm\n";
    }
  }
  if (r.cylinder) {
    const CylinderResult& c = *r.cylinder;
    if (!c.success) {
      s << "cylinder: not found (" << c.reason << ")\n";
    } else {
      s << "cylinder: radius " << num(c.radius_m * kMm) << " mm (diameter " << num(2 * c.radius_m * kMm) << " mm), axis "
        << vec(c.axis_direction, 1.0, 4) << " through " << vec(c.point_on_axis, kMm, 1) << " mm, length " << num(c.length_m * kMm, 1)
        << " mm; RMS " << num(c.rms_m * kMm) << " mm, " << c.inliers.size() << " inliers (" << pct(c.inlier_ratio) << "), arc "
        << num(c.arc_rad * kDeg, 1) << " deg; PCL's radius " << num(c.pcl_radius_m * kMm) << " mm; " << toString(c.normals)
        << " normals\n";
    }
  }
  if (r.width) {
    const WidthResult& w = *r.width;
    if (!w.success) {
      s << "width: not found (" << w.reason << ")\n";
    } else {
      s << "width across " << vec(w.direction, 1.0, 3) << ": " << num(w.width_m * kMm, 2) << " mm (median span over " << w.slices
        << " slices, " << num(w.samples_per_slice, 0) << " samples each";
      if (w.outlier_samples) s << "; " << w.outlier_samples << " samples apart from the object left out";
      s << ")";
      if (w.dense)
        s << "; dense, a pixel every " << num(w.sampling_interval_m * kMm, 2) << " mm: the true width is at least "
          << num((w.width_m + w.sampling_interval_m) * kMm, 1)
          << (std::isfinite(w.width_max_m) ? " and at most " + num(w.width_max_m * kMm, 1) : std::string()) << " mm, estimate "
          << num(w.width_estimate_m * kMm, 1) << " mm (ends half way to the next point"
          << (std::isfinite(w.boundary_gap_px) ? ", median gap " + num(w.boundary_gap_px, 1) + " px" : std::string()) << ")";
      else if (std::isfinite(w.sampling_interval_m))
        s << "; stripe sampling every " << num(w.sampling_interval_m * kMm, 2) << " mm: the true width lies in ["
          << num(w.width_m * kMm, 1) << ", " << num(w.width_max_m * kMm, 1) << "] mm, estimate " << num(w.width_estimate_m * kMm, 1)
          << " mm";
      else
        s << "; " << w.reason;
      s << "\n";
    }
  }
  return s.str();
}

std::string formatJson(const ShapeReport& r) {
  Json j;
  j.open();
  j.string("source", r.source).string("units", "mm").integer("points", r.points).integer("finite_points", r.finite_points);
  planeJson(j, "reference_plane", r.reference);
  j.string("reference_source", r.reference_source);
  j.integer("object_points", r.object_points).value("object_margin_mm", r.object_margin_m * kMm);
  if (r.planes_requested) {
    j.openArray("faces");
    for (const PlaneResult& f : r.faces) planeJson(j, "", f);
    j.close();
  }
  if (r.thickness) {
    const PlaneDistanceResult& t = *r.thickness;
    j.open("thickness").boolean("found", t.success).nullable("reason", t.reason);
    j.value("distance_mm", t.distance_m * kMm).value("distance_std_mm", t.distance_std_m * kMm).value("angle_deg", t.angle_rad * kDeg);
    planeJson(j, "face", t.face);
    j.close();
  }
  if (r.cylinder) {
    const CylinderResult& c = *r.cylinder;
    j.open("cylinder").boolean("found", c.success).nullable("reason", c.reason);
    j.value("radius_mm", c.radius_m * kMm).value("diameter_mm", 2 * c.radius_m * kMm).value("pcl_radius_mm", c.pcl_radius_m * kMm);
    j.vector("axis_direction", c.axis_direction, 1.0, 6).vector("point_on_axis_mm", c.point_on_axis, kMm, 3);
    j.vector("axis_start_mm", c.axis_start, kMm, 3).vector("axis_end_mm", c.axis_end, kMm, 3).value("length_mm", c.length_m * kMm);
    j.value("rms_mm", c.rms_m * kMm).integer("inliers", c.inliers.size()).integer("candidates", c.candidates);
    j.value("inlier_ratio", c.inlier_ratio, 4).value("arc_deg", c.arc_rad * kDeg, 2).string("normals", toString(c.normals));
    j.close();
  }
  if (r.width) {
    const WidthResult& w = *r.width;
    j.open("width").boolean("found", w.success).nullable("reason", w.reason);
    j.vector("direction", w.direction, 1.0, 6).value("width_mm", w.width_m * kMm).value("sampling_interval_mm", w.sampling_interval_m * kMm);
    j.value("width_estimate_mm", w.width_estimate_m * kMm).value("width_max_mm", w.width_max_m * kMm);
    j.value("span_min_mm", w.span_min_m * kMm).value("span_max_mm", w.span_max_m * kMm);
    j.value("samples_per_slice", w.samples_per_slice, 1).integer("slices", w.slices).integer("points", w.points);
    j.integer("outlier_samples", w.outlier_samples).boolean("dense", w.dense).value("boundary_gap_px", w.boundary_gap_px, 1);
    j.close();
  }
  j.close();
  return j.str();
}

}  // namespace moire_pcl
