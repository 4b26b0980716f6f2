#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>

namespace moire_pcl {

StripeStereoReconstructor::StripeStereoReconstructor(const StereoMoireRig& rig) : StripeStereoReconstructor(rig, Params()) {}

StripeStereoReconstructor::StripeStereoReconstructor(const StereoMoireRig& rig, const Params& params)
    : rig_(rig), params_(params) {
  if (!(params.min_depth_mm > 0) || !(params.max_depth_mm > params.min_depth_mm))
    throw ParameterError("working range must satisfy 0 < min_depth_mm < max_depth_mm");
  if (params.max_candidates < 1 || params.max_candidates > 16) throw ParameterError("max_candidates must be in 1..16");
  if (!(params.max_level_ratio >= 1)) throw ParameterError("max_level_ratio must be >= 1");
  rig_.validate();
  rect_ = StereoRectification(rig_, params.rectification);
  dcx_ = rect_.cxRight() - rect_.cxLeft();
  // x_L - x_R = f B / z - dcx
  const double fb = rect_.fx() * rect_.baseline();
  d_min_ = fb / params.max_depth_mm - dcx_;
  d_max_ = fb / params.min_depth_mm - dcx_;
}

void StripeStereoReconstructor::match(const cv::Mat& left_in, const cv::Mat& right_in, Workspace& ws) const {
  const cv::Size size = rect_.imageSize();
  rect_.checkPair(left_in, right_in);
  rect_.rectifyLeft(left_in, ws.left_);
  rect_.rectifyRight(right_in, ws.right_);
  const StripeEdgeDetector detector(params_.edges);
  detector.detect(ws.left_, ws.left_edges_);
  detector.detect(ws.right_, ws.right_edges_);

  const int H = size.height, cap = ws.right_edges_.capacity();
  if (ws.row_matches_.size() != static_cast<size_t>(H) * cap) ws.row_matches_.resize(static_cast<size_t>(H) * cap);
  ws.row_count_.assign(H, 0);
  ws.row_stats_.assign(H, Stats{});
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) matchRow(v, ws);
  });
  ws.matches_.clear();
  Stats s;
  for (int v = 0; v < H; ++v) {
    const EdgeMatch* m = ws.row_matches_.data() + static_cast<size_t>(v) * cap;
    ws.matches_.insert(ws.matches_.end(), m, m + ws.row_count_[v]);
    s.ambiguous += ws.row_stats_[v].ambiguous;
    s.no_candidate += ws.row_stats_[v].no_candidate;
    s.conflicts += ws.row_stats_[v].conflicts;
  }
  if (params_.continuity_rows > 0) s.conflicts += enforceContinuity(ws);
  s.left_edges = ws.left_edges_.total();
  s.right_edges = ws.right_edges_.total();
  s.matched = ws.matches_.size();
  ws.stats_ = s;
}

void StripeStereoReconstructor::matchRow(int v, Workspace& ws) const {
  const StripeEdge* le = ws.left_edges_.row(v);
  const StripeEdge* re = ws.right_edges_.row(v);
  const int nl = ws.left_edges_.count(v), nr = ws.right_edges_.count(v);
  const int cap = ws.right_edges_.capacity();
  Stats& st = ws.row_stats_[v];
  ws.row_count_[v] = 0;
  if (nl == 0 || nr == 0) return;
  constexpr int kMax = 16;
  const int maxc = params_.max_candidates;
  const float ratio = static_cast<float>(params_.max_level_ratio);
  // Candidates per right edge (left indices), and the resolved partner (-1: none yet); per-thread
  // buffers that only grow, so rows allocate nothing once warm.
  thread_local std::vector<std::array<int, kMax>> cands;
  thread_local std::vector<int> ncand, partner;
  if (cands.size() < static_cast<size_t>(nr)) {
    cands.resize(nr);
    ncand.resize(nr);
    partner.resize(nr);
  }
  // Left-right check: how many right edges each left edge could pair with. A pair is an anchor
  // only when it is the one candidate both ways, counted on geometry alone (type and window):
  // the intensity check may veto a pair but must not make one unique by removing the true
  // partner (a stripe clipped differently in the two images, at the border of the lit area).
  thread_local std::vector<int> rcount;
  thread_local std::vector<int> ngeom;
  if (rcount.size() < static_cast<size_t>(nl)) rcount.resize(nl);
  if (ngeom.size() < static_cast<size_t>(nr)) ngeom.resize(nr);
  std::fill(rcount.begin(), rcount.begin() + nl, 0);
  for (int j = 0; j < nr; ++j) {
    ncand[j] = 0;
    ngeom[j] = 0;
    partner[j] = -1;
    const StripeEdge& er = re[j];
    const double lo = er.x + d_min_, hi = er.x + d_max_;
    const StripeEdge* it = std::lower_bound(le, le + nl, lo, [](const StripeEdge& e, double x) { return e.x < x; });
    for (int i = static_cast<int>(it - le); i < nl && le[i].x <= hi; ++i) {
      const StripeEdge& el = le[i];
      if (el.type != er.type) continue;
      ++ngeom[j];
      ++rcount[i];
      if (el.contrast > ratio * er.contrast || er.contrast > ratio * el.contrast || el.bright > ratio * er.bright ||
          er.bright > ratio * el.bright)
        continue;
      if (ncand[j] < kMax) cands[j][ncand[j]] = i;
      ++ncand[j];
    }
  }
  for (int j = 0; j < nr; ++j)
    if (ngeom[j] == 1 && ncand[j] == 1 && rcount[cands[j][0]] == 1) partner[j] = cands[j][0];
  // Neighbour evidence: an ambiguous edge takes the candidate whose disparity continues its
  // nearest resolved neighbours' along the row (a surface is continuous between neighbouring
  // stripes), when that candidate is within a quarter of the candidates' spacing (one stripe
  // period) of them and the neighbours on both sides agree; otherwise it stays open.
  auto disp = [&](int j, int i) { return le[i].x - re[j].x; };
  for (bool changed = true; changed;) {
    changed = false;
    for (int j = 0; j < nr; ++j) {
      if (partner[j] >= 0 || ncand[j] < 1 || ncand[j] > maxc) continue;
      const int nc = std::min(ncand[j], kMax);
      // One stripe period: the spacing of this edge's candidates, or with a single candidate the
      // distance from it to the nearest same-type edge of the left row.
      float spacing = 1e9f;
      for (int c = 1; c < nc; ++c) spacing = std::min(spacing, disp(j, cands[j][c]) - disp(j, cands[j][c - 1]));
      if (nc == 1) {
        const int i = cands[j][0];
        for (int k = std::max(0, i - 3); k < std::min(nl, i + 4); ++k)
          if (k != i && le[k].type == le[i].type) spacing = std::min(spacing, std::abs(le[k].x - le[i].x));
      }
      if (!(spacing < 1e8f)) continue;
      // Resolved neighbours along the row, no farther than 1.5 periods: beyond that the surface
      // between them is not known to be continuous.
      int kl = -1, kr = -1;
      for (int k = j - 1; k >= 0 && kl < 0; --k)
        if (partner[k] >= 0) kl = k;
      for (int k = j + 1; k < nr && kr < 0; ++k)
        if (partner[k] >= 0) kr = k;
      if (kl >= 0 && re[j].x - re[kl].x > 1.5f * spacing) kl = -1;
      if (kr >= 0 && re[kr].x - re[j].x > 1.5f * spacing) kr = -1;
      int pick = -2;  // -2: no evidence yet, -1: conflicting evidence
      for (int k : {kl, kr}) {
        if (k < 0) continue;
        const float dk = disp(k, partner[k]);
        int best = -1;
        float bd = 1e9f;
        for (int c = 0; c < nc; ++c) {
          const float e = std::abs(disp(j, cands[j][c]) - dk);
          if (e < bd) {
            bd = e;
            best = cands[j][c];
          }
        }
        const int vote = bd <= 0.25f * spacing ? best : -1;
        pick = pick == -2 ? vote : (pick == vote ? pick : -1);
      }
      if (pick >= 0) {
        partner[j] = pick;
        changed = true;
      }
    }
  }
  // Uniqueness, then order (C2): partners of increasing right edges increase.
  // (-1: unresolved, -2: dropped here; each dropped edge is counted once.)
  for (int j = 0; j < nr; ++j) {
    if (partner[j] == -1) {
      (ncand[j] == 0 ? st.no_candidate : st.ambiguous)++;
      continue;
    }
    if (partner[j] < 0) continue;
    const int p = partner[j];
    bool shared = false;
    for (int k = j + 1; k < nr; ++k)
      if (partner[k] == p) {
        partner[k] = -2;
        ++st.conflicts;
        shared = true;
      }
    if (shared) {
      partner[j] = -2;
      ++st.conflicts;
    }
  }
  int last = -1, last_j = -1;
  for (int j = 0; j < nr; ++j) {
    if (partner[j] < 0) continue;
    if (partner[j] <= last) {
      partner[j] = -2;
      if (last_j >= 0 && partner[last_j] >= 0) {
        partner[last_j] = -2;
        ++st.conflicts;
      }
      ++st.conflicts;
      continue;
    }
    last = partner[j];
    last_j = j;
  }
  EdgeMatch* out = ws.row_matches_.data() + static_cast<size_t>(v) * cap;
  int n = 0;
  const double fx = rect_.fx(), fy = rect_.fy(), B = rect_.baseline();
  for (int j = 0; j < nr && n < cap; ++j) {
    if (partner[j] < 0) continue;
    const StripeEdge& el = le[partner[j]];
    const double d = el.x - re[j].x + dcx_;
    if (!(d > 0)) continue;
    const double Z = fx * B / d;
    const Eigen::Vector3d P = rect_.pointToLeft(
        Eigen::Vector3d((el.x - rect_.cxLeft()) / fx * Z, (v - rect_.cy()) / fy * Z, Z));
    EdgeMatch& m = out[n++];
    m.x_left = el.x;
    m.x_right = re[j].x;
    m.row = v;
    m.plane = -1;
    m.intensity = el.bright;
    m.point_mm = P.cast<float>();
  }
  ws.row_count_[v] = n;
}

size_t StripeStereoReconstructor::enforceContinuity(Workspace& ws) const {
  std::vector<EdgeMatch>& m = ws.matches_;
  // Along an edge curve (same right-image column within 2 px in nearby rows) disparity changes
  // slowly; a match half a stripe period or more off its neighbours' median took a wrong stripe.
  const int H = rect_.imageSize().height, R = params_.continuity_rows;
  std::vector<size_t>& begin = ws.row_begin_;
  begin.assign(H + 1, m.size());
  for (size_t i = m.size(); i-- > 0;) begin[m[i].row] = i;
  for (int v = H - 1; v >= 0; --v)
    if (begin[v] == m.size() || begin[v] > begin[v + 1]) begin[v] = begin[v + 1];
  std::vector<char>& drop = ws.drop_;
  drop.assign(m.size(), 0);
  std::vector<float>& d = ws.disparities_;
  for (size_t i = 0; i < m.size(); ++i) {
    const int v = m[i].row;
    d.clear();
    for (int r = std::max(0, v - R); r <= std::min(H - 1, v + R); ++r) {
      if (r == v) continue;
      for (size_t k = begin[r]; k < begin[r + 1]; ++k)
        if (std::abs(m[k].x_right - m[i].x_right) <= 2.0f) d.push_back(m[k].x_left - m[k].x_right);
    }
    if (d.size() < 2) continue;
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    // The stripe period here: the distance to the nearest other same-type edge in the left row.
    const StripeEdge* le = ws.left_edges_.row(v);
    const int nl = ws.left_edges_.count(v);
    const int self = static_cast<int>(
        std::lower_bound(le, le + nl, m[i].x_left, [](const StripeEdge& e, float x) { return e.x < x; }) - le);
    float period = 1e9f;
    for (int k = std::max(0, self - 3); k < std::min(nl, self + 4); ++k)
      if (k != self && self < nl && le[k].type == le[self].type) period = std::min(period, std::abs(le[k].x - m[i].x_left));
    const float di = m[i].x_left - m[i].x_right;
    if (period < 1e8f && std::abs(di - d[d.size() / 2]) > 0.5f * period) drop[i] = 1;
  }
  size_t kept = 0, dropped = 0;
  for (size_t i = 0; i < m.size(); ++i) {
    if (drop[i]) {
      ++dropped;
      continue;
    }
    m[kept++] = m[i];
  }
  m.resize(kept);
  return dropped;
}

template <typename PointT>
void StripeStereoReconstructor::reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const {
  requireSingleShot(frame, "the stripe stereo reconstruction");
  match(frame.left.front(), frame.right.front(), ws);
  matchesToCloud(ws.matches(), outputSize(), params_.organized, cloud);
  setCloudHeader(frame, params_.frame_id, cloud);
}

template void StripeStereoReconstructor::reconstruct<pcl::PointXYZ>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZ>&, Workspace&) const;
template void StripeStereoReconstructor::reconstruct<pcl::PointXYZI>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZI>&, Workspace&) const;

}  // namespace moire_pcl
