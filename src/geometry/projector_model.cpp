#include "moire_pcl/geometry/projector_model.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/rig_limits.h"

#include <cmath>

namespace moire_pcl {

std::string toString(PatternType t) { return t == PatternType::Stripes ? "stripes" : "sinusoid"; }

PatternType patternTypeFromString(const std::string& s) {
  if (s == "stripes") return PatternType::Stripes;
  if (s == "sinusoid") return PatternType::Sinusoid;
  throw ParameterError("pattern type must be 'stripes' or 'sinusoid', got '" + s + "'");
}

namespace {
// Gaussian CDF, the blurred unit step.
inline double smoothStep(double x, double sigma) {
  if (sigma <= 0) return x >= 0 ? 1.0 : 0.0;
  // Beyond 8.5 sigma erfc is 2 to double precision on one side and below 1e-17 on the other;
  // most samples lie that far from every edge, and erfc was the renderer's costliest call.
  if (x > 8.5 * sigma) return 1.0;
  if (x < -8.5 * sigma) return 0.0;
  return 0.5 * std::erfc(-x / (sigma * M_SQRT2));
}
}  // namespace

double FringePattern::value(double u, double blur_sigma_px, int step, double gamma) const {
  const double t = (u - offset_px) / period_px;
  if (type == PatternType::Sinusoid) {
    // Gaussian blur scales harmonic n of the pattern by exp(-2 pi^2 n^2 sigma^2 / P^2).
    const double b = 2.0 * M_PI * M_PI * blur_sigma_px * blur_sigma_px / (period_px * period_px);
    const double theta = 2.0 * M_PI * t - 2.0 * M_PI * step / steps;
    if (gamma == 1.0) return 0.5 + 0.5 * std::exp(-b) * std::cos(theta);
    // ((1 + cos theta) / 2)^g = cos^(2g)(theta / 2) = a0 (1 + 2 sum_n r_n cos(n theta)) with
    // a0 = Gamma(2g + 1) / (4^g Gamma(g + 1)^2), r_0 = 1, r_n = r_(n-1) (g + 1 - n) / (g + n).
    // The r_n fall as n^-(2g+1) (below 1e-6, a thousandth of a grey level, by n ~ 13 for 2.2);
    // cos(n theta) by the Chebyshev recurrence, the blur factors exp(-b n^2) by products.
    thread_local double last_gamma = 0, a0 = 0;
    if (gamma != last_gamma) {
      a0 = std::exp(std::lgamma(2.0 * gamma + 1.0) - gamma * std::log(4.0) - 2.0 * std::lgamma(gamma + 1.0));
      last_gamma = gamma;
    }
    const double c1 = std::cos(theta), g = std::exp(-b), g2 = g * g;
    double r = 1.0, sum = 0.0, c_prev = 1.0, c = c1, damp = g, step_damp = g;
    for (int n = 1; n <= 64; ++n) {
      r *= (gamma + 1.0 - n) / (gamma + n);
      sum += r * damp * c;
      if (std::abs(r) < 1e-6) break;
      const double c_next = 2.0 * c1 * c - c_prev;
      c_prev = c;
      c = c_next;
      step_damp *= g2;  // g^(2n + 1)
      damp *= step_damp;  // g^((n + 1)^2)
    }
    return std::min(1.0, std::max(0.0, a0 * (1.0 + 2.0 * sum)));
  }
  // Sum of the nearest lit intervals [k, k + duty) (in periods), each a difference of two steps.
  const double k0 = std::floor(t);
  double v = 0.0;
  for (double k = k0 - 1; k <= k0 + 1; k += 1.0)
    v += smoothStep((t - k) * period_px, blur_sigma_px) - smoothStep((t - k - duty) * period_px, blur_sigma_px);
  return std::min(1.0, std::max(0.0, v));
}

ProjectorModel::ProjectorModel(const Eigen::Matrix3d& K, const Eigen::Matrix3d& R,
                               const Eigen::Vector3d& T, int width, int height,
                               const FringePattern& pattern)
    : K_(K), R_(R), T_(T), width_(width), height_(height), pattern_(pattern) {}

bool ProjectorModel::project(const Eigen::Vector3d& X_left, Eigen::Vector2d& uv) const {
  const Eigen::Vector3d Xp = R_ * X_left + T_;
  if (!(Xp.z() > 0)) return false;
  const Eigen::Vector3d h = K_ * Xp;
  uv = {h.x() / h.z(), h.y() / h.z()};
  return true;
}

Eigen::Vector4d ProjectorModel::columnPlane(double u) const {
  // In the projector frame: u = (fx x + s y)/z + cx  <=>  fx x + s y + (cx - u) z = 0;
  // that expression is z (u(X) - u), so its positive side holds the larger columns.
  const Eigen::Vector3d np(K_(0, 0), K_(0, 1), K_(0, 2) - u);
  Eigen::Vector3d n = R_.transpose() * np;  // X_p = R X + T
  double d = np.dot(T_);
  const double s = n.norm();
  return Eigen::Vector4d(n.x() / s, n.y() / s, n.z() / s, d / s);
}

std::vector<std::pair<double, EdgeType>> ProjectorModel::edgeColumns() const {
  std::vector<std::pair<double, EdgeType>> out;
  if (pattern_.type != PatternType::Stripes || !(pattern_.period_px > 0)) return out;
  const double lo = -0.5, hi = width_ - 0.5;
  const double P = pattern_.period_px;
  // A model built in code is not checked by the rig; bound the loop (and the casts to long) here.
  const double offset = pattern_.offset_px;
  if (!std::isfinite(P) || !std::isfinite(offset) || std::abs(offset) > rig_limits::kMaxOffsetPx ||
      width_ > rig_limits::kMaxImageSize || 2.0 * width_ / P > rig_limits::kMaxLightPlanes)
    throw ParameterError("projector pattern: period " + std::to_string(P) + " px over " + std::to_string(width_) +
                         " columns (offset " + std::to_string(offset) + ") gives more than " +
                         std::to_string(rig_limits::kMaxLightPlanes) + " stripe edges");
  const long k0 = static_cast<long>(std::floor((lo - pattern_.offset_px) / P)) - 1;
  const long k1 = static_cast<long>(std::ceil((hi - pattern_.offset_px) / P)) + 1;
  for (long k = k0; k <= k1; ++k) {
    const double r = pattern_.offset_px + k * P;
    const double f = r + pattern_.duty * P;
    if (r > lo && r < hi) out.emplace_back(r, EdgeType::Rising);
    if (f > lo && f < hi) out.emplace_back(f, EdgeType::Falling);
  }
  return out;
}

std::vector<LightPlane> ProjectorModel::lightPlanes() const {
  std::vector<LightPlane> planes;
  for (const auto& [u, type] : edgeColumns()) {
    LightPlane p;
    p.coefficients = columnPlane(u);
    p.edge = type;
    p.column = u;
    p.index = static_cast<int>(planes.size());
    planes.push_back(p);
  }
  return planes;
}

}  // namespace moire_pcl
