#include "moire_pcl/simulation/random_scenes.h"

#include "moire_pcl/common/exceptions.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <sstream>

namespace moire_pcl {

namespace {

constexpr double kDeg = M_PI / 180.0;

// splitmix64: turns (seed, stream) into well-spread generator seeds; integer-only, so the same
// on every machine.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Uniform draws from std::mt19937_64, whose output the standard fixes; the mapping to [0, 1) is
// ours (53 high bits), unlike std::uniform_real_distribution's, which is implementation-defined.
class Draws {
 public:
  Draws(std::uint64_t seed, std::uint64_t stream) : g_(splitmix64(seed ^ splitmix64(stream))) {}
  double unit() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * unit(); }
  double logUniform(double lo, double hi) { return lo * std::exp(unit() * std::log(hi / lo)); }
  int index(int n) { return std::min(n - 1, static_cast<int>(unit() * n)); }
  bool chance(double p) { return unit() < p; }
  std::uint64_t raw() { return g_(); }

 private:
  std::mt19937_64 g_;
};

// Uniformly distributed rotation from three uniforms (Shoemake, "Uniform random rotations").
Eigen::Matrix3d randomRotation(double u1, double u2, double u3) {
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(b * std::cos(2 * M_PI * u3), a * std::sin(2 * M_PI * u2), a * std::cos(2 * M_PI * u2),
                             b * std::sin(2 * M_PI * u3));
  return q.normalized().toRotationMatrix();
}

Eigen::Vector3d randomDirection(double u1, double u2) {
  const double z = 2 * u1 - 1, r = std::sqrt(std::max(0.0, 1 - z * z)), phi = 2 * M_PI * u2;
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// Disparity window of `width_px` (at least the true span) holding the true depths
// [z_near, z_far]; `place` in [0, 1) slides the true span inside it. The window never reaches
// below half the farthest true disparity, so its far end stays finite.
WorkingRange disparityWindow(double fb, double z_near, double z_far, double width_px, double place) {
  const double d_near = fb / z_near, d_far = fb / z_far, span = d_near - d_far;
  const double w = std::max(width_px, span);
  double lo = d_far - place * (w - span);
  if (lo < 0.5 * d_far) lo = 0.5 * d_far;
  return {fb / (lo + w), fb / lo};
}

void checkRange(double lo, double hi, const char* what, bool positive = true) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi || (positive && !(lo > 0)))
    throw ParameterError(std::string("random family: ") + what + " range is empty, inverted or " +
                         (positive ? "not positive" : "not finite"));
}

std::string fixed(double v, int decimals) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(decimals) << v;
  return s.str();
}

}  // namespace

RandomFamilyParams RandomFamilyParams::quick() {
  RandomFamilyParams p;
  p.image_sizes = {{640, 480}};
  return p;
}

void RandomFamilyParams::validate() const {
  if (image_sizes.empty() || projector_sizes.empty())
    throw ParameterError("random family: image_sizes and projector_sizes must not be empty");
  for (const cv::Size& s : image_sizes)
    if (s.width < 16 || s.height < 16) throw ParameterError("random family: image sizes must be at least 16x16");
  for (const cv::Size& s : projector_sizes)
    if (s.width < 16 || s.height < 16) throw ParameterError("random family: projector sizes must be at least 16x16");
  if (steps < 3) throw ParameterError("random family: steps must be >= 3");
  checkRange(min_focal_px, max_focal_px, "focal");
  checkRange(min_baseline_mm, max_baseline_mm, "baseline");
  checkRange(min_projector_offset_mm, max_projector_offset_mm, "projector offset");
  checkRange(0, max_projector_depth_mm, "projector depth", false);
  checkRange(0, max_aim_error_deg, "aim error", false);
  checkRange(min_period_image_px, max_period_image_px, "period");
  checkRange(min_duty, max_duty, "duty");
  if (!(max_duty < 1)) throw ParameterError("random family: duty must stay below 1");
  if (min_objects < 1 || min_objects > max_objects || max_objects > 64)
    throw ParameterError("random family: object count must satisfy 1 <= min_objects <= max_objects <= 64");
  checkRange(min_depth_mm, max_depth_mm, "depth");
  if (!(depth_spread >= 0 && depth_spread < 1)) throw ParameterError("random family: depth_spread must be in [0, 1)");
  if (!(max_plane_tilt_deg >= 0 && max_plane_tilt_deg < 85))
    throw ParameterError("random family: max_plane_tilt_deg must be in [0, 85)");
  if (!(background_probability >= 0 && background_probability <= 1))
    throw ParameterError("random family: background_probability must be in [0, 1]");
  if (!(max_background_tilt_deg >= 0 && max_background_tilt_deg < 85))
    throw ParameterError("random family: max_background_tilt_deg must be in [0, 85)");
  checkRange(min_albedo, max_albedo, "albedo");
  if (max_albedo > 1) throw ParameterError("random family: albedo must not exceed 1");
  checkRange(min_ambient_gl, max_ambient_gl, "ambient", false);
  checkRange(min_camera_blur_px, max_camera_blur_px, "camera blur", false);
  checkRange(min_projector_blur_px, max_projector_blur_px, "projector blur", false);
  checkRange(min_read_noise_gl, max_read_noise_gl, "read noise", false);
  checkRange(min_projector_level_gl, max_projector_level_gl, "projector level");
  if (min_ambient_gl < 0 || min_camera_blur_px < 0 || min_projector_blur_px < 0 || min_read_noise_gl < 0)
    throw ParameterError("random family: ambient, blur and noise must be non-negative");
  if (supersampling < 1 || supersampling > 16) throw ParameterError("random family: supersampling must be in 1..16");
  if (!(cameras_only_window_periods > 0) || !(stereo_moire_window_periods > 0))
    throw ParameterError("random family: window widths (periods) must be positive");
}

std::string describeFamily(const RandomFamilyParams& p) {
  auto range = [](double lo, double hi, int decimals) {
    return lo == hi ? fixed(lo, decimals) : fixed(lo, decimals) + "–" + fixed(hi, decimals);
  };
  std::ostringstream o;
  o << "images ";
  for (std::size_t i = 0; i < p.image_sizes.size(); ++i)
    o << (i ? ", " : "") << p.image_sizes[i].width << "x" << p.image_sizes[i].height;
  o << " (focal " << range(p.min_focal_px, p.max_focal_px, 0) << " px), two parallel cameras "
    << range(p.min_baseline_mm, p.max_baseline_mm, 0) << " mm apart, a stripe projector "
    << range(p.min_projector_offset_mm, p.max_projector_offset_mm, 0)
    << " mm to one side aimed at the scene centre (+-" << fixed(p.max_aim_error_deg, 0) << " deg), stripes "
    << range(p.min_period_image_px, p.max_period_image_px, 0) << " px apart in the image (duty "
    << range(p.min_duty, p.max_duty, 2) << "); " << range(p.min_objects, p.max_objects, 0)
    << " planes (tilted up to " << fixed(p.max_plane_tilt_deg, 0) << " deg), boxes, cylinders and spheres at "
    << range(p.min_depth_mm, p.max_depth_mm, 0) << " mm, a background plane behind them in "
    << fixed(100 * p.background_probability, 0) << " % of the scenes; albedo " << range(p.min_albedo, p.max_albedo, 1)
    << ", ambient " << range(p.min_ambient_gl, p.max_ambient_gl, 0) << " gl, camera blur "
    << range(p.min_camera_blur_px, p.max_camera_blur_px, 1) << " px, read noise "
    << range(p.min_read_noise_gl, p.max_read_noise_gl, 1) << " gl, projector level "
    << range(p.min_projector_level_gl, p.max_projector_level_gl, 0) << " gl, " << p.supersampling << "x"
    << p.supersampling << " rays per pixel; working range: a disparity window of "
    << fixed(p.cameras_only_window_periods, 1) << " (cameras only) / " << fixed(p.stereo_moire_window_periods, 1)
    << " (stereo-moire) stripe periods holding every depth the camera sees";
  return o.str();
}

StereoMoireRig camerasOnly(const StereoMoireRig& rig) {
  StereoMoireRig r = rig;
  r.clearProjector();
  return r;
}

double orderSpacingAt(const StereoMoireRig& rig, const Eigen::Vector3d& point) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!rig.hasProjector()) return kNaN;
  const Eigen::Vector3d o = rig.rightCentre(), dir = (point - o).normalized();
  const double t = (point - o).norm(), h = 1e-3 * t;  // central difference, 0.1 % of the range
  Eigen::Vector2d ua, ub, xa, xb;
  if (!rig.projector().project(o + (t - h) * dir, ua) || !rig.projector().project(o + (t + h) * dir, ub) ||
      !rig.left().project(o + (t - h) * dir, xa) || !rig.left().project(o + (t + h) * dir, xb))
    return kNaN;
  const double dcol = std::abs(ub.x() - ua.x());
  if (!(dcol > 0)) return kNaN;
  return rig.projector().pattern().period_px * std::abs(xb.x() - xa.x()) / dcol;
}

SimulatedSetup makeRandomScene(std::uint64_t seed, const RandomFamilyParams& p, RandomSceneInfo* info_out) {
  p.validate();
  Draws rig_draws(seed, 1), scene_draws(seed, 2), imaging_draws(seed, 3), window_draws(seed, 4);
  RandomSceneInfo info;
  info.seed = seed;

  // ------------------------------------------------------------------------------------ rig
  SeedRigParams sp;
  const cv::Size size = p.image_sizes[rig_draws.index(static_cast<int>(p.image_sizes.size()))];
  sp.image_width = size.width;
  sp.image_height = size.height;
  sp.focal_px = rig_draws.uniform(p.min_focal_px, p.max_focal_px);
  sp.baseline_mm = rig_draws.uniform(p.min_baseline_mm, p.max_baseline_mm);
  const double side = rig_draws.chance(0.5) ? 1.0 : -1.0;
  sp.projector_offset_mm = side * rig_draws.uniform(p.min_projector_offset_mm, p.max_projector_offset_mm);
  sp.projector_depth_mm = rig_draws.uniform(-p.max_projector_depth_mm, p.max_projector_depth_mm);
  const double z0 = rig_draws.uniform(p.min_depth_mm, p.max_depth_mm);
  const double aim_error_deg = rig_draws.uniform(-p.max_aim_error_deg, p.max_aim_error_deg);
  info.period_image_px = rig_draws.logUniform(p.min_period_image_px, p.max_period_image_px);
  sp.duty = rig_draws.uniform(p.min_duty, p.max_duty);
  sp.pattern_phase = rig_draws.unit();
  const cv::Size psize = p.projector_sizes[rig_draws.index(static_cast<int>(p.projector_sizes.size()))];
  sp.projector_width = psize.width;
  sp.projector_height = psize.height;
  // makeSeedRig aims the projector's image at A = (b/2, 0, z0), the scene centre, and sets the
  // period from the fringe width on a plane facing the cameras there: the left-image period is
  // then fringe_width * f / z0.
  sp.reference_distance_mm = z0;
  sp.fringe_width_mm = info.period_image_px * z0 / sp.focal_px;
  const Eigen::Vector3d A(0.5 * sp.baseline_mm, 0, z0);
  sp.projector_yaw_deg =
      std::atan2(A.x() - sp.projector_offset_mm, A.z() - sp.projector_depth_mm) / kDeg + aim_error_deg;
  sp.projector_focal_px = 1000;  // probe; the final focal covers the view (below)
  info.scene_depth_mm = z0;
  info.aim_point = A;
  const StereoMoireRig probe = makeSeedRig(sp);
  const CameraModel& cam = probe.left();
  const double W = cam.width(), H = cam.height(), f = cam.fx();

  // ---------------------------------------------------------------------------------- scene
  SimulatedSetup s;
  s.name = "random-" + std::to_string(seed);
  const int n_objects = p.min_objects + scene_draws.index(p.max_objects - p.min_objects + 1);
  const bool background = scene_draws.chance(p.background_probability);
  const double bg_tilt_u = scene_draws.unit(), bg_azimuth_u = scene_draws.unit(), bg_gap_u = scene_draws.unit();
  const double bg_albedo = scene_draws.uniform(p.min_albedo, p.max_albedo);
  std::ostringstream objects_text;
  double z_obj_lo = std::numeric_limits<double>::infinity(), z_obj_hi = 0;
  for (int i = 0; i < n_objects; ++i) {
    // A fixed number of draws per object whatever its kind, so objects keep their values when
    // an earlier object's kind changes.
    const int kind = scene_draws.index(4);
    const double u = scene_draws.uniform(0.2, 0.8) * (W - 1), v = scene_draws.uniform(0.2, 0.8) * (H - 1);
    const double z = std::clamp(z0 * (1 + scene_draws.uniform(-p.depth_spread, p.depth_spread)), p.min_depth_mm,
                                p.max_depth_mm);
    const double albedo = scene_draws.uniform(p.min_albedo, p.max_albedo);
    double a[6];
    for (double& x : a) x = scene_draws.unit();
    const Eigen::Vector3d ray = cam.backproject(Eigen::Vector2d(u, v));
    const Eigen::Vector3d c = z * ray;  // ray has z = 1
    const double view = z * H / f;      // view height at the object's depth
    RandomObjectInfo o;
    o.centre = c;
    o.albedo = albedo;
    const std::string name = "object" + std::to_string(i);
    if (kind == 0) {
      const double hu = (0.15 + 0.25 * a[0]) * view, hv = (0.15 + 0.25 * a[1]) * view;
      const double tilt = a[2] * p.max_plane_tilt_deg * kDeg, azimuth = 2 * M_PI * a[3], spin = 2 * M_PI * a[4];
      const Eigen::Vector3d n0 = -ray.normalized();  // facing the camera
      const Eigen::Vector3d e1 = Eigen::Vector3d::UnitY().cross(n0).normalized(), e2 = n0.cross(e1);
      const Eigen::AngleAxisd T(tilt, std::cos(azimuth) * e1 + std::sin(azimuth) * e2);
      const Eigen::Vector3d t1 = T * e1, t2 = T * e2;
      const Eigen::Vector3d pu = std::cos(spin) * t1 + std::sin(spin) * t2;
      const Eigen::Vector3d pv = -std::sin(spin) * t1 + std::cos(spin) * t2;
      s.scene.add(name, std::make_shared<PlaneShape>(c, pu, pv, hu, hv), albedo);
      o.kind = "plane";
      o.radius_mm = std::hypot(hu, hv);
      o.tilt_deg = tilt / kDeg;
    } else if (kind == 1) {
      const Eigen::Vector3d sz = (0.1 + 0.25 * Eigen::Vector3d(a[0], a[1], a[2]).array()).matrix() * view;
      s.scene.add(name, std::make_shared<BoxShape>(c, sz, randomRotation(a[3], a[4], a[5])), albedo);
      o.kind = "box";
      o.radius_mm = 0.5 * sz.norm();
    } else if (kind == 2) {
      const double r = (0.05 + 0.1 * a[0]) * view, len = (0.3 + 0.4 * a[1]) * view;
      const Eigen::Vector3d axis = randomDirection(a[2], a[3]);
      s.scene.add(name, std::make_shared<CylinderShape>(c - 0.5 * len * axis, axis, r, len), albedo);
      o.kind = "cylinder";
      o.radius_mm = std::hypot(r, 0.5 * len);
    } else {
      const double r = (0.06 + 0.14 * a[0]) * view;
      s.scene.add(name, std::make_shared<SphereShape>(c, r), albedo);
      o.kind = "sphere";
      o.radius_mm = r;
    }
    z_obj_lo = std::min(z_obj_lo, c.z());
    z_obj_hi = std::max(z_obj_hi, c.z());
    objects_text << (i ? ", " : "") << o.kind;
    if (o.kind == "plane") objects_text << " " << fixed(o.tilt_deg, 0) << " deg";
    info.objects.push_back(o);
  }
  std::optional<Eigen::Vector4d> background_plane;
  if (background) {
    // Behind every object's bounding sphere by a gap; tilted, but not so much that its depth
    // across the view leaves [0.74, 1.54] x its depth on the axis (1 / (1 -+ 0.35)).
    const double azimuth = 2 * M_PI * bg_azimuth_u;
    const double cx = cam.cx(), cy = cam.cy();
    double m = 0;
    for (const Eigen::Vector2d& corner : {Eigen::Vector2d(0, 0), Eigen::Vector2d(W - 1, 0), Eigen::Vector2d(0, H - 1),
                                         Eigen::Vector2d(W - 1, H - 1)})
      m = std::max(m, std::abs(std::cos(azimuth) * (corner.x() - cx) / f + std::sin(azimuth) * (corner.y() - cy) / f));
    const double tilt = std::min(bg_tilt_u * p.max_background_tilt_deg * kDeg, std::atan(0.35 / std::max(m, 1e-9)));
    const Eigen::Vector3d n(std::sin(tilt) * std::cos(azimuth), std::sin(tilt) * std::sin(azimuth), -std::cos(tilt));
    const double gap = (0.03 + 0.22 * bg_gap_u) * z0;
    double d = -std::numeric_limits<double>::infinity();
    for (const RandomObjectInfo& o : info.objects) d = std::max(d, o.radius_mm + gap - n.dot(o.centre));
    background_plane = Eigen::Vector4d(n.x(), n.y(), n.z(), d);
    const auto shape = std::make_shared<PlaneShape>(*background_plane);
    s.scene.add("background", shape, bg_albedo);
    s.reference_scene.add("background", shape, bg_albedo);
    RandomObjectInfo o;
    o.kind = "background";
    o.centre = Eigen::Vector3d(0, 0, d / std::cos(tilt));  // on the left optical axis
    o.tilt_deg = tilt / kDeg;
    o.albedo = bg_albedo;
    info.objects.push_back(o);
  }
  const int background_object = background ? n_objects : -1;

  // What the left camera sees, on a 4-px grid: the true depth range (for the working ranges)
  // and the surface points the projector must cover.
  std::vector<Eigen::Vector3d> seen;
  size_t cells = 0, object_cells = 0;
  double z_lo = std::numeric_limits<double>::infinity(), z_hi = 0;
  for (int v = 2; v < H; v += 4)
    for (int u = 2; u < W; u += 4) {
      ++cells;
      Hit hit;
      int object = -1;
      if (!s.scene.intersect(Ray{Eigen::Vector3d::Zero(), cam.backproject(Eigen::Vector2d(u, v))}, 1e-6,
                             std::numeric_limits<double>::infinity(), hit, &object))
        continue;
      seen.push_back(hit.point);
      z_lo = std::min(z_lo, hit.point.z());
      z_hi = std::max(z_hi, hit.point.z());
      if (object != background_object) ++object_cells;
    }
  if (seen.empty()) throw SceneError("random scene " + std::to_string(seed) + ": the camera sees no object");
  info.true_min_depth_mm = 0.98 * z_lo;
  info.true_max_depth_mm = 1.02 * z_hi;
  info.object_pixel_fraction = cells ? static_cast<double>(object_cells) / cells : 0.0;

  // Projector focal length: its image (centred on A by makeSeedRig, whatever the focal) spans
  // every seen point with 2 % margin, up to a half-angle of atan(2.5).
  {
    const ProjectorModel& pr = probe.projector();
    const Eigen::Vector3d a = pr.R() * A + pr.T();
    double ex = 1e-3, ey = 1e-3;
    for (const Eigen::Vector3d& X : seen) {
      const Eigen::Vector3d q = pr.R() * X + pr.T();
      if (!(q.z() > 1e-6)) continue;
      ex = std::max(ex, std::abs(q.x() / q.z() - a.x() / a.z()));
      ey = std::max(ey, std::abs(q.y() / q.z() - a.y() / a.z()));
    }
    const double hw = 0.5 * (psize.width - 1), hh = 0.5 * (psize.height - 1);
    sp.projector_focal_px = std::max(std::min(hw / ex, hh / ey) / 1.02, hw / 2.5);
  }
  // The pattern is not drawn: the stripe and sinusoid forms of a seed are the same scene.
  sp.pattern = p.pattern;
  sp.steps = p.steps;
  s.rig = makeSeedRig(sp);
  s.rig.setReferencePlane(background_plane);
  s.rig.validate();
  info.projector_period_px = s.rig.projector().pattern().period_px;
  info.order_spacing_px = orderSpacingAt(s.rig, A);

  // -------------------------------------------------------------------------------- imaging
  ImagingParams& im = s.imaging;
  im.supersampling = p.supersampling;
  im.ambient_level_gl = imaging_draws.uniform(p.min_ambient_gl, p.max_ambient_gl);
  im.camera_blur_px = imaging_draws.uniform(p.min_camera_blur_px, p.max_camera_blur_px);
  im.projector_blur_px = std::min(imaging_draws.uniform(p.min_projector_blur_px, p.max_projector_blur_px),
                                  0.1 * info.projector_period_px);
  im.read_noise_gl = imaging_draws.uniform(p.min_read_noise_gl, p.max_read_noise_gl);
  im.projector_level_gl = imaging_draws.uniform(p.min_projector_level_gl, p.max_projector_level_gl);
  im.electrons_per_gl = 0;
  im.seed = imaging_draws.raw() >> 1;  // noise realisation
  im.reference_distance_mm = (A - s.rig.projector().centre()).norm();

  // ------------------------------------------------------------------------- working ranges
  // One placement for both: the user gives the sensor one working range whatever the method,
  // so with equal widths the two methods are compared on the same window.
  const double fb = f * sp.baseline_mm, place = window_draws.unit();
  info.cameras_only = disparityWindow(fb, info.true_min_depth_mm, info.true_max_depth_mm,
                                      p.cameras_only_window_periods * info.period_image_px, place);
  info.stereo_moire = disparityWindow(fb, info.true_min_depth_mm, info.true_max_depth_mm,
                                      p.stereo_moire_window_periods * info.period_image_px, place);

  std::ostringstream d;
  d << size.width << "x" << size.height << " f " << fixed(f, 0) << " px, b " << fixed(sp.baseline_mm, 1)
    << " mm, projector x " << (sp.projector_offset_mm > 0 ? "+" : "") << fixed(sp.projector_offset_mm, 0) << " z "
    << (sp.projector_depth_mm > 0 ? "+" : "") << fixed(sp.projector_depth_mm, 0) << " mm yaw "
    << fixed(sp.projector_yaw_deg, 1) << " deg, period " << fixed(info.period_image_px, 1) << " px (duty "
    << fixed(sp.duty, 2) << "); " << n_objects << (n_objects == 1 ? " object" : " objects") << " at "
    << (n_objects == 1 ? fixed(z_obj_lo, 0) : fixed(z_obj_lo, 0) + "-" + fixed(z_obj_hi, 0)) << " mm ("
    << objects_text.str() << ")"
    << (background ? ", background tilted " + fixed(info.objects.back().tilt_deg, 0) + " deg" : std::string())
    << "; ambient " << fixed(im.ambient_level_gl, 0) << " gl, level " << fixed(im.projector_level_gl, 0)
    << " gl, blur " << fixed(im.camera_blur_px, 2) << " px, noise " << fixed(im.read_noise_gl, 1) << " gl";
  s.description = d.str();
  if (info_out) *info_out = std::move(info);
  return s;
}

}  // namespace moire_pcl
