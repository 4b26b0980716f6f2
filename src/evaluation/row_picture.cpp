#include "moire_pcl/evaluation/row_picture.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

namespace moire_pcl {

namespace {

const cv::Scalar kCandidate(230, 170, 40), kRight(60, 190, 60), kWrong(40, 40, 230), kLeftOut(150, 150, 150),
    kEdge(255, 255, 255), kBackground(255, 255, 255), kText(30, 30, 30);
constexpr int kTitle = 24, kGap = 80;

// The band of `img` around `row`, columns [x0, x1), magnified, in colour.
cv::Mat band(const cv::Mat& img, int row, int x0, int x1, const RowPictureParams& p) {
  const int h = std::max(1, p.band_rows);
  const int y0 = std::clamp(row - h / 2, 0, std::max(0, img.rows - h));
  cv::Mat crop = img(cv::Rect(x0, y0, x1 - x0, std::min(h, img.rows - y0)));
  cv::Mat grey;
  if (crop.depth() == CV_16U) crop.convertTo(grey, CV_8U, 1.0 / 257.0);
  else grey = crop;
  cv::Mat big, bgr;
  cv::resize(grey, big, cv::Size(), p.scale, p.scale, cv::INTER_NEAREST);
  cv::cvtColor(big, bgr, cv::COLOR_GRAY2BGR);
  const int yr = (row - y0) * p.scale;  // the row itself, outlined
  cv::rectangle(bgr, cv::Point(0, yr), cv::Point(bgr.cols - 1, yr + p.scale - 1), cv::Scalar(0, 200, 255), 1);
  return bgr;
}

}  // namespace

cv::Mat drawRowAssignment(const StereoMoireReconstructor& rec, const StereoMoireReconstructor::Workspace& ws,
                          const RowPictureParams& p, const GroundTruthEvaluator* truth) {
  const cv::Mat& L = ws.rectifiedLeft();
  const cv::Mat& R = ws.rectifiedRight();
  if (L.empty() || R.empty()) throw ParameterError("row picture: the workspace holds no frame (call compute first)");
  if (p.row < 0 || p.row >= R.rows) throw ParameterError("row picture: row " + std::to_string(p.row) + " is outside the image");
  const int x0 = p.x_begin, x1 = p.x_end > 0 ? p.x_end : R.cols;
  if (x0 < 0 || x1 > R.cols || x0 >= x1) throw ParameterError("row picture: columns [" + std::to_string(x0) + ", " +
                                                             std::to_string(x1) + ") are outside the image");
  if (p.scale < 1 || p.band_rows < 1) throw ParameterError("row picture: scale and band_rows must be at least 1");

  const StripeEdges& RE = ws.rightEdges();
  const int v = p.row;
  auto inside = [&](double x) { return x >= x0 - 0.5 && x < x1 - 0.5; };
  std::vector<const EdgeMatch*> kept;
  for (const EdgeMatch& m : ws.matches())
    if (m.row == v && inside(m.x_right)) kept.push_back(&m);
  // The left band is shifted by the kept matches' median disparity (lines then run nearly
  // straight down), within the image.
  int shift = p.left_shift;
  if (p.auto_left_shift) {
    std::vector<double> d;
    for (const EdgeMatch* m : kept) d.push_back(m->x_left - m->x_right);
    shift = 0;
    if (!d.empty()) {
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      shift = static_cast<int>(std::lround(d[d.size() / 2]));
    }
  }
  shift = std::clamp(shift, -x0, L.cols - x1);
  const cv::Mat rb = band(R, p.row, x0, x1, p), lb = band(L, p.row, x0 + shift, x1 + shift, p);
  const int panel_h = kTitle + rb.rows + kGap + lb.rows;
  cv::Mat out(2 * panel_h + kTitle / 2, rb.cols, CV_8UC3, kBackground);
  auto X = [&](double x) { return (x - x0 + 0.5) * p.scale; };  // pixel centres at integers
  auto XL = [&](double x) { return X(x - shift); };
  auto insideLeft = [&](double x) { return inside(x - shift); };

  // The right edges of the range, and how many candidates they weighed.
  std::vector<int> js;
  size_t n_cand = 0;
  for (int j = 0; j < RE.count(v); ++j)
    if (inside(RE.row(v)[j].x)) js.push_back(j);

  for (int panel = 0; panel < 2; ++panel) {
    const int top = panel * (panel_h + kTitle / 2);
    rb.copyTo(out(cv::Rect(0, top + kTitle, rb.cols, rb.rows)));
    const int y_gap0 = top + kTitle + rb.rows, y_gap1 = y_gap0 + kGap;
    lb.copyTo(out(cv::Rect(0, y_gap1, lb.cols, lb.rows)));
    auto line = [&](double xr, double xl, const cv::Scalar& c, int thick) {
      cv::line(out, cv::Point2d(X(xr), y_gap0), cv::Point2d(XL(xl), y_gap1), c, thick, cv::LINE_AA);
    };
    auto tick = [&](double xr, const cv::Scalar& c) {
      cv::line(out, cv::Point2d(X(xr), y_gap0), cv::Point2d(X(xr), y_gap0 + 10), c, 2, cv::LINE_AA);
    };
    std::ostringstream title;
    title << (panel == 0 ? "before: " : "after: ");
    if (panel == 0) {
      for (int j : js) {
        const double xr = RE.row(v)[j].x;
        for (const auto& c : rec.candidates(ws, v, j)) {
          ++n_cand;
          if (std::isfinite(c.x_left) && insideLeft(c.x_left)) line(xr, c.x_left, kCandidate, 1);
        }
        tick(xr, kEdge);
      }
      title << js.size() << " right edges in row " << v << ", " << n_cand << " candidate planes ("
            << (js.empty() ? 0.0 : std::round(10.0 * n_cand / js.size()) / 10.0) << " an edge)";
    } else {
      size_t wrong = 0;
      std::vector<char> has(js.size(), 0);
      for (const EdgeMatch* m : kept) {
        bool bad = false;
        if (truth) {
          bad = truth->correspondenceOf(*m).wrong;
          if (!bad && p.period_px > 0) bad = std::abs(truth->truthOf(*m).column_error_px) > 0.25 * p.period_px;
        }
        wrong += bad;
        line(m->x_right, m->x_left, bad ? kWrong : kRight, 2);
        for (size_t k = 0; k < js.size(); ++k) has[k] |= RE.row(v)[js[k]].x == m->x_right;
      }
      size_t left_out = 0;
      for (size_t k = 0; k < js.size(); ++k)
        if (!has[k]) {
          ++left_out;
          tick(RE.row(v)[js[k]].x, kLeftOut);
        }
      title << kept.size() << " kept" << (truth ? " (" + std::to_string(wrong) + " wrong)" : std::string()) << ", "
            << left_out << " left out";
    }
    cv::putText(out, title.str(), cv::Point(6, top + kTitle - 7), cv::FONT_HERSHEY_SIMPLEX, 0.5, kText, 1, cv::LINE_AA);
    cv::putText(out, "right", cv::Point(4, top + kTitle + 12), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 200, 255), 1,
                cv::LINE_AA);
    cv::putText(out, "left" + (shift ? " (" + std::to_string(shift) + " px on)" : std::string()), cv::Point(4, y_gap1 + 12), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 200, 255), 1,
                cv::LINE_AA);
  }
  return out;
}

}  // namespace moire_pcl
