#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cstdlib>
#include <cmath>
#include <sstream>
#include <string>

namespace moire_pcl {

StripeStereoReconstructor::StripeStereoReconstructor(const StereoMoireRig& rig) : StripeStereoReconstructor(rig, Params()) {}

void StripeStereoParams::validate(int max_candidates_limit) const {
  if (max_candidates < 1 || max_candidates > max_candidates_limit)
    throw ParameterError("max_candidates must be in 1.." + std::to_string(max_candidates_limit));
  if (!(min_margin_edges >= 0) || !(margin_fraction >= 0) || min_votes < 1 ||
      !(min_vote_share > 0.5 && min_vote_share <= 1) || propagation_passes < 0 || !(max_gap_ratio >= 1) ||
      !(window_tolerance_px >= 0))
    throw ParameterError("curve decisions: min_margin_edges, margin_fraction >= 0, min_votes >= 1, "
                         "min_vote_share in (0.5, 1], propagation_passes >= 0, max_gap_ratio >= 1, "
                         "window_tolerance_px >= 0");
}

void StripeStereoReconstructor::Params::validate() const {
  ReconstructionParams::validate();
  StripeStereoParams::validate(Workspace::kMax);
}

StripeStereoReconstructor::StripeStereoReconstructor(const StereoMoireRig& rig, const Params& params)
    : StereoReconstructor(rig, params), params_(params) {
  params.StripeStereoParams::validate(Workspace::kMax);
  dcx_ = tri_.dcx();
  // x_L - x_R = f B / z - dcx
  const double fb = tri_.fb();
  d_min_ = fb / params.max_depth_mm - dcx_;
  d_max_ = fb / params.min_depth_mm - dcx_;
}

std::string StripeStereoReconstructor::methodName() const { return "stripe stereo (eq. 4 depth)"; }

std::string StripeStereoReconstructor::summary(const StereoReconstructor::Workspace& base) const {
  const Stats& s = dynamic_cast<const Workspace&>(base).stats();
  std::ostringstream o;
  o << "cameras only: edges " << s.left_edges << " left, " << s.right_edges << " right; matched " << s.matched
    << ", ambiguous " << s.ambiguous << ", no candidate " << s.no_candidate << ", conflicts " << s.conflicts;
  return o.str();
}

std::string StripeStereoReconstructor::searchSummary() const {
  std::ostringstream o;
  o << "disparity window [" << d_min_ << ", " << d_max_ << "] px";
  return o.str();
}

void StripeStereoReconstructor::computeFrame(const StereoFrame& frame, StereoReconstructor::Workspace& ws) const {
  requireSingleShot(frame, "the stripe stereo reconstruction");
  match(frame.left.front(), frame.right.front(), own<Workspace>(ws, "stripe stereo reconstruction"));
}

namespace {
constexpr unsigned char kNoCandidate = 0, kAmbiguous = 1, kMatched = 2, kConflict = 3;
}  // namespace

void StripeStereoReconstructor::Side::setup(const StripeEdges& f, const StripeEdges& t, const EdgeCurves& fc,
                                            const EdgeCurves& tc, double lo_px, double hi_px) {
  from = &f;
  to = &t;
  from_curves = &fc;
  to_curves = &tc;
  lo = lo_px;
  hi = hi_px;
  const size_t N = static_cast<size_t>(f.rows()) * f.capacity();
  cands.resize(N * Workspace::kMax);
  ncand.resize(N);
  partner.resize(N);
  proposal.assign(N, -1);
  fate.resize(N);
  to_len.assign(tc.curveCount(), 0);
  for (int v = 0; v < t.rows(); ++v)
    for (int i = 0; i < t.count(v); ++i) ++to_len[tc.curve(static_cast<size_t>(v) * t.capacity() + i)];
}

void StripeStereoReconstructor::match(const cv::Mat& left_in, const cv::Mat& right_in, Workspace& ws) const {
  const cv::Size size = rect_.imageSize();
  rect_.checkPair(left_in, right_in);
  rect_.rectifyLeft(left_in, ws.left_);
  rect_.rectifyRight(right_in, ws.right_);
  const StripeEdgeDetector detector(params_.edges);
  detector.detect(ws.left_, ws.left_edges_);
  detector.detect(ws.right_, ws.right_edges_);
  ws.left_curves_.link(ws.left_edges_, params_.curves);
  ws.right_curves_.link(ws.right_edges_, params_.curves);
  ws.left_runs_.find(ws.left_edges_, params_.max_gap_ratio);
  ws.right_runs_.find(ws.right_edges_, params_.max_gap_ratio);

  const int H = size.height, cap = ws.right_edges_.capacity();
  const size_t N = static_cast<size_t>(H) * cap;
  // Both ways: right edges look for left partners in [x + d_min, x + d_max], left edges for
  // right ones in [x - d_max, x - d_min]; a pair stands only when each side chose the other.
  Side* sides[2] = {&ws.side_[0], &ws.side_[1]};
  ws.side_[0].setup(ws.right_edges_, ws.left_edges_, ws.right_curves_, ws.left_curves_, d_min_, d_max_);
  ws.side_[1].setup(ws.left_edges_, ws.right_edges_, ws.left_curves_, ws.right_curves_, -d_max_, -d_min_);
  ws.side_[0].from_runs = &ws.right_runs_;
  ws.side_[0].to_runs = &ws.left_runs_;
  ws.side_[1].from_runs = &ws.left_runs_;
  ws.side_[1].to_runs = &ws.right_runs_;
  if (ws.row_matches_.size() != N) ws.row_matches_.resize(N);
  ws.row_count_.assign(H, 0);
  ws.row_stats_.assign(H, Stats{});
  const bool sheets = std::getenv("SHEETS") != nullptr;
  if (sheets) {
    cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
      for (int v = r.start; v < r.end; ++v) candidatesOfRow(v, ws.side_[0]);
    });
    decideSheets(ws);
  } else
  for (Side* sd : sides) {
    cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
      for (int v = r.start; v < r.end; ++v) candidatesOfRow(v, *sd);
    });
    decideCurves(*sd, ws);
  }
  // Mutual choices only: a right curve that took a left curve the left side would not give it
  // (its true partner undetected or occluded, and a neighbouring stripe left alone in the
  // window) stays open.
  Side& R = ws.side_[0];
  const Side& L = ws.side_[1];
  const int capL = ws.left_edges_.capacity();
  if (!sheets)
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < ws.right_edges_.count(v); ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      if (R.partner[e] < 0) continue;
      if (L.partner[static_cast<size_t>(v) * capL + R.partner[e]] != j) {
        R.partner[e] = -1;
        R.fate[e] = kAmbiguous;
      }
    }
  // Rows then carry mutual pairs into their undecided neighbours, and every newly decided curve
  // is an anchor for the next pass.
  for (int pass = 0; !sheets && pass < params_.propagation_passes; ++pass) {
    cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
      for (int v = r.start; v < r.end; ++v) proposeRow(v, ws);
    });
    if (acceptProposals(ws) == 0) break;
  }
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) finishRow(v, ws);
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
  s.left_edges = ws.left_edges_.total();
  s.right_edges = ws.right_edges_.total();
  s.matched = ws.matches_.size();
  ws.stats_ = s;
}

void StripeStereoReconstructor::candidatesOfRow(int v, Side& sd) const {
  const StripeEdge* le = (*sd.to).row(v);
  const StripeEdge* re = (*sd.from).row(v);
  const int nl = (*sd.to).count(v), nr = (*sd.from).count(v);
  const size_t base = static_cast<size_t>(v) * (*sd.from).capacity();
  const float ratio = static_cast<float>(params_.max_level_ratio);
  for (int j = 0; j < nr; ++j) {
    const size_t e = base + j;
    int* cand = sd.cands.data() + e * Workspace::kMax;
    int n = 0, geometric = 0;
    const StripeEdge& er = re[j];
    const double lo = er.x + sd.lo, hi = er.x + sd.hi;
    const StripeEdge* it = std::lower_bound(le, le + nl, lo, [](const StripeEdge& a, double x) { return a.x < x; });
    for (int i = static_cast<int>(it - le); i < nl && le[i].x <= hi; ++i) {
      const StripeEdge& el = le[i];
      static const bool no_prune = std::getenv("NOPRUNE") != nullptr;
      if (el.type != er.type || (!no_prune && !rowConsistent(v, j, i, sd))) continue;
      ++geometric;
      // The paper's intensity check: a Lambertian point looks alike from both cameras.
      if (el.contrast > ratio * er.contrast || er.contrast > ratio * el.contrast || el.bright > ratio * er.bright ||
          er.bright > ratio * el.bright)
        continue;
      if (n < Workspace::kMax) cand[n++] = i;
    }
    sd.ncand[e] = geometric > params_.max_candidates ? -1 : n;
    sd.partner[e] = -1;
    sd.fate[e] = n > 0 ? kAmbiguous : kNoCandidate;
  }
}

bool StripeStereoReconstructor::rowConsistent(int v, int j, int i, const Side& sd) const {
  // Pairing j with i pairs the rest of their regular runs in order (j+t with i+t: no stripe can
  // hide between edges of a regular run, in either image); every such pair must lie inside the
  // working range. Periodic stripes make j's aliases fit locally; along the row they reach the
  // window's ends where the true pairing does not.
  const StripeEdge* fe = sd.from->row(v);
  const StripeEdge* te = sd.to->row(v);
  const int* fl = sd.from_runs->first(v);
  const int* fh = sd.from_runs->last(v);
  const int* tl = sd.to_runs->first(v);
  const int* th = sd.to_runs->last(v);
  const double tol = params_.window_tolerance_px;
  const double lo = sd.lo - tol, hi = sd.hi + tol;
  auto inside = [&](int t) {
    const double d = te[i + t].x - fe[j + t].x;
    return d >= lo && d <= hi;
  };
  // Outwards from the pair, while both runs go on and their gaps agree (the same stripes).
  const int t0 = std::max(fl[j] - j, tl[i] - i), t1 = std::min(fh[j] - j, th[i] - i);
  for (int t = 0; t < t1 && similarGaps(v, j + t, i + t, sd); ++t)
    if (!inside(t + 1)) return false;
  for (int t = 0; t > t0 && similarGaps(v, j + t - 1, i + t - 1, sd); --t)
    if (!inside(t - 1)) return false;
  return true;
}

bool StripeStereoReconstructor::similarGaps(int v, int j, int i, const Side& sd) const {
  // The gaps after edge j (from image) and edge i (to image) span the same stripes only if
  // they agree within the run ratio; a stripe hidden in one view makes one of them a period
  // longer.
  const StripeEdge* fe = sd.from->row(v);
  const StripeEdge* te = sd.to->row(v);
  const float a = fe[j + 1].x - fe[j].x, b = te[i + 1].x - te[i].x;
  const float r = static_cast<float>(params_.max_gap_ratio);
  return a <= r * b && b <= r * a;
}

void EdgeRuns::find(const StripeEdges& edges, double max_gap_ratio) {
  rows_ = edges.rows();
  cap_ = edges.capacity();
  first_.resize(static_cast<size_t>(rows_) * cap_);
  last_.resize(first_.size());
  const float r = static_cast<float>(max_gap_ratio);
  cv::parallel_for_(cv::Range(0, rows_), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      const StripeEdge* e = edges.row(v);
      const int n = edges.count(v);
      int* f = first_.data() + static_cast<size_t>(v) * cap_;
      int* l = last_.data() + static_cast<size_t>(v) * cap_;
      // A run breaks where the types do not alternate (an edge missed) or where a gap differs
      // from both same-parity neighbours (dark and bright bands alternate, so gaps two apart
      // compare) by more than the ratio: a stripe cut by an occlusion or a depth step.
      auto gap = [&](int k) { return e[k + 1].x - e[k].x; };
      auto regular = [&](int k) {
        if (e[k + 1].type == e[k].type) return false;
        const float g = gap(k);
        bool any = false, near = false;
        for (int m : {k - 2, k + 2}) {
          if (m < 0 || m + 1 >= n) continue;
          any = true;
          const float h = gap(m);
          near = near || (g <= r * h && h <= r * g);
        }
        return !any || near;
      };
      int start = 0;
      for (int k = 0; k < n; ++k) {
        if (k + 1 < n && regular(k)) continue;
        for (int m = start; m <= k; ++m) {
          f[m] = start;
          l[m] = k;
        }
        start = k + 1;
      }
    }
  });
}

namespace {
int findRoot(std::vector<int>& parent, int a) {
  while (parent[a] != a) {
    parent[a] = parent[parent[a]];
    a = parent[a];
  }
  return a;
}
}  // namespace

void StripeStereoReconstructor::decideSheets(Workspace& ws) const {
  // A sheet is a set of candidate pairs that imply each other: pair (j, i) implies (j+1, i+1)
  // when both images' runs continue (no stripe can hide inside a run), and (down(j), down(i))
  // when both images' curves continue. The true correspondence of a surface is one sheet over
  // all of it; an alias sheet (one stripe over) ends where the alias leaves the working range or
  // where the two images' curves end at different rows. An edge takes the pair of the largest
  // sheet when it clearly beats every other sheet of that edge, and of its partner.
  Side& sd = ws.side_[0];
  const StripeEdges& RE = *sd.from;
  const StripeEdges& LE = *sd.to;
  const int H = RE.rows(), cap = RE.capacity(), capL = LE.capacity();
  constexpr int K = Workspace::kMax;
  const size_t N = static_cast<size_t>(H) * cap;
  auto& parent = ws.sheet_parent_;
  auto& size = ws.sheet_size_;
  parent.resize(N * K);
  size.assign(N * K, 0);
  for (size_t q = 0; q < N * K; ++q) parent[q] = static_cast<int>(q);
  auto pairOf = [&](size_t e, int i) -> int {
    const int* cand = sd.cands.data() + e * K;
    for (int c = 0; c < std::max(0, sd.ncand[e]); ++c)
      if (cand[c] == i) return static_cast<int>(e * K + c);
    return -1;
  };
  auto unite = [&](int a, int b) {
    a = findRoot(parent, a);
    b = findRoot(parent, b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  for (int v = 0; v < H; ++v) {
    const int* fl = sd.from_runs->last(v);
    const int* tl = sd.to_runs->last(v);
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      const int* cand = sd.cands.data() + e * K;
      const int dj = sd.from_curves->down(e);
      for (int c = 0; c < std::max(0, sd.ncand[e]); ++c) {
        const int i = cand[c], q = static_cast<int>(e * K + c);
        if (fl[j] > j && tl[i] > i && similarGaps(v, j, i, sd)) {
          const int r = pairOf(e + 1, i + 1);
          if (r >= 0) unite(q, r);
        }
        if (dj >= 0 && v + 1 < H) {
          const size_t el = static_cast<size_t>(v) * capL + i;
          const int di = sd.to_curves->down(el);
          // Only where both images' lattices are locally square: the run neighbour links down
          // to the run neighbour of the linked edge (no stripe begins or ends between them).
          bool square = di >= 0;
          if (square && fl[j] > j && tl[i] > i)
            square = sd.from_curves->down(e + 1) == dj + 1 && sd.to_curves->down(el + 1) == di + 1;
          else if (square && sd.from_runs->first(v)[j] < j && sd.to_runs->first(v)[i] < i)
            square = sd.from_curves->down(e - 1) == dj - 1 && sd.to_curves->down(el - 1) == di - 1;
          else square = false;
          if (square) {
            const int r = pairOf(static_cast<size_t>(v + 1) * cap + dj, di);
            if (r >= 0) unite(q, r);
          }
        }
      }
    }
  }
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      for (int c = 0; c < std::max(0, sd.ncand[e]); ++c) ++size[findRoot(parent, static_cast<int>(e * K + c))];
    }
  const double ratio = params_.sheet_ratio;
  const int min_size = params_.min_sheet_pairs;
  auto& bestL = ws.sheet_best_left_;
  for (int v = 0; v < H; ++v) {
    const int nr = RE.count(v), nl = LE.count(v);
    bestL.assign(2 * static_cast<size_t>(nl), 0);  // per left edge: best and second sheet size
    for (int j = 0; j < nr; ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      for (int c = 0; c < std::max(0, sd.ncand[e]); ++c) {
        const int S = size[findRoot(parent, static_cast<int>(e * K + c))], i = sd.cands[e * K + c];
        int& b = bestL[2 * i];
        int& b2 = bestL[2 * i + 1];
        if (S > b) {
          b2 = b;
          b = S;
        } else b2 = std::max(b2, S);
      }
    }
    for (int j = 0; j < nr; ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      int best = -1, S1 = 0, S2 = 0;
      for (int c = 0; c < std::max(0, sd.ncand[e]); ++c) {
        const int S = size[findRoot(parent, static_cast<int>(e * K + c))];
        if (S > S1) {
          S2 = S1;
          S1 = S;
          best = c;
        } else S2 = std::max(S2, S);
      }
      if (best < 0 || S1 < min_size || S1 < ratio * S2) continue;
      const int i = sd.cands[e * K + best];
      if (bestL[2 * i] != S1 || S1 < ratio * bestL[2 * i + 1]) continue;
      sd.partner[e] = i;
      sd.fate[e] = kMatched;
    }
  }
}

size_t StripeStereoReconstructor::decideCurves(Side& sd, Workspace& ws) const {
  const StripeEdges& RE = (*sd.from);
  const int H = RE.rows(), cap = RE.capacity();
  size_t decided = 0;
  auto open = [&](int e) { return sd.ncand[e] > 0 && sd.partner[e] < 0; };
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t head = static_cast<size_t>(v) * cap + j;
      if ((*sd.from_curves).up(head) >= 0) continue;
      (*sd.from_curves).curveFrom(head, ws.chain_);
      const int n = static_cast<int>(ws.chain_.size());
      // Runs of open edges along the curve, decided one by one; a decided run's unexplained
      // edges form new runs, decided in a second round.
      for (int round = 0; round < 2; ++round) {
        const size_t before = decided;
        for (int a = 0; a < n;) {
          if (!open(ws.chain_[a])) {
            ++a;
            continue;
          }
          int b = a;
          while (b < n && open(ws.chain_[b])) ++b;
          decideRun(sd, ws, ws.chain_.data() + a, b - a, decided);
          a = b;
        }
        if (decided == before) break;
      }
    }
  return decided;
}

void StripeStereoReconstructor::decideRun(Side& sd, Workspace& ws, const int* edges, int n, size_t& decided) const {
  const int capF = sd.from->capacity(), capT = sd.to->capacity();
  auto& votes = ws.votes_;
  votes.clear();
  for (int q = 0; q < n; ++q) {
    const int e = edges[q], v = e / capF;
    const int* cand = sd.cands.data() + static_cast<size_t>(e) * Workspace::kMax;
    for (int c = 0; c < sd.ncand[e]; ++c) {
      const int C = sd.to_curves->curve(static_cast<size_t>(v) * capT + cand[c]);
      auto it = std::find_if(votes.begin(), votes.end(), [&](const Workspace::Vote& x) { return x.curve == C; });
      if (it == votes.end()) votes.push_back({C, 1});
      else ++it->n;
    }
  }
  if (votes.empty()) return;
  // Rows a curve of the other image explains, less half the rows it has that this run does not
  // explain: the true partner spans the same rows (it ends at the same object and shadow
  // boundaries), a neighbouring stripe's curve generally does not.
  auto gain = [&](const Workspace::Vote& x) { return x.n - 0.5 * std::max(0, sd.to_len[x.curve] - x.n); };
  int best = 0;
  for (int k = 1; k < static_cast<int>(votes.size()); ++k)
    if (gain(votes[k]) > gain(votes[best])) best = k;
  double second = 0.0;  // "no partner" is always a runner-up
  for (int k = 0; k < static_cast<int>(votes.size()); ++k)
    if (k != best) second = std::max(second, gain(votes[k]));
  const auto B = votes[best];
  if (B.n < 2 || gain(B) - second < std::max(params_.min_margin_edges, params_.margin_fraction * B.n)) return;
  for (int q = 0; q < n; ++q) {
    const int e = edges[q], v = e / capF;
    const int* cand = sd.cands.data() + static_cast<size_t>(e) * Workspace::kMax;
    for (int c = 0; c < sd.ncand[e]; ++c)
      if (sd.to_curves->curve(static_cast<size_t>(v) * capT + cand[c]) == B.curve) {
        sd.partner[e] = cand[c];
        sd.fate[e] = kMatched;
        break;
      }
  }
  ++decided;
}

void StripeStereoReconstructor::proposeRow(int v, Workspace& ws) const {
  Side& sd = ws.side_[0];
  // Between two decided pairs (ja -> ia, jb -> ib) of the row, with the same number and type
  // sequence of edges between them in both images, the undecided ones pair in order.
  const StripeEdge* le = (*sd.to).row(v);
  const StripeEdge* re = (*sd.from).row(v);
  const int nr = (*sd.from).count(v);
  const size_t base = static_cast<size_t>(v) * (*sd.from).capacity();
  // Two anchors that name different partners for an edge leave it unproposed (-2).
  auto propose = [&](size_t e, int i) {
    const int* cand = sd.cands.data() + e * Workspace::kMax;
    bool listed = false;
    for (int c = 0; c < std::max(0, sd.ncand[e]); ++c) listed = listed || cand[c] == i;
    int& p = sd.proposal[e];
    if (!listed || p == -2) return;
    p = p == -1 || p == i ? i : -2;
  };
  int ja = -1;
  for (int jb = 0; jb < nr; ++jb) {
    if (sd.partner[base + jb] < 0) continue;
    if (ja >= 0 && jb - ja > 1) {
      const int ia = sd.partner[base + ja], ib = sd.partner[base + jb];
      const int gap = jb - ja - 1;
      bool same = ib - ia - 1 == gap;
      for (int t = 1; same && t <= gap; ++t) same = re[ja + t].type == le[ia + t].type;
      for (int t = 1; same && t <= gap; ++t) propose(base + ja + t, ia + t);
    }
    ja = jb;
  }
  // A decided pair also names the partners of the rest of its joint regular run (EdgeRuns: no
  // stripe hides inside a run in either image), beyond the outermost anchors too.
  const int* fl = sd.from_runs->first(v);
  const int* fh = sd.from_runs->last(v);
  const int* tl = sd.to_runs->first(v);
  const int* th = sd.to_runs->last(v);
  static const bool no_runs = std::getenv("NORUNPROP") != nullptr;
  for (int j = 0; j < nr && !no_runs; ++j) {
    const int i = sd.partner[base + j];
    if (i < 0) continue;
    const int t0 = std::max(fl[j] - j, tl[i] - i), t1 = std::min(fh[j] - j, th[i] - i);
    for (int t = 0; t < t1 && similarGaps(v, j + t, i + t, sd); ++t)
      if (sd.partner[base + j + t + 1] < 0) propose(base + j + t + 1, i + t + 1);
    for (int t = 0; t > t0 && similarGaps(v, j + t - 1, i + t - 1, sd); --t)
      if (sd.partner[base + j + t - 1] < 0) propose(base + j + t - 1, i + t - 1);
  }
  (void)le;
}

size_t StripeStereoReconstructor::acceptProposals(Workspace& ws) const {
  Side& sd = ws.side_[0];
  const StripeEdges& RE = (*sd.from);
  const int H = RE.rows(), cap = RE.capacity(), capL = (*sd.to).capacity();
  size_t decided = 0;
  auto& votes = ws.votes_;
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t head = static_cast<size_t>(v) * cap + j;
      if ((*sd.from_curves).up(head) >= 0) continue;
      (*sd.from_curves).curveFrom(head, ws.chain_);
      votes.clear();
      int total = 0;
      for (int e : ws.chain_) {
        if (sd.partner[e] >= 0 || sd.proposal[e] < 0) continue;  // -2: anchors disagree
        const int L = (*sd.to_curves).curve(static_cast<size_t>(e / cap) * capL + sd.proposal[e]);
        auto it = std::find_if(votes.begin(), votes.end(), [&](const Workspace::Vote& x) { return x.curve == L; });
        if (it == votes.end()) votes.push_back({L, 1});
        else ++it->n;
        ++total;
      }
      for (int e : ws.chain_) sd.proposal[e] = -1;
      if (votes.empty()) continue;
      const auto B = *std::max_element(votes.begin(), votes.end(),
                                       [](const Workspace::Vote& a, const Workspace::Vote& b) { return a.n < b.n; });
      if (B.n < params_.min_votes || B.n < params_.min_vote_share * total) continue;
      for (int e : ws.chain_) {
        if (sd.partner[e] >= 0) continue;
        const int* cand = sd.cands.data() + static_cast<size_t>(e) * Workspace::kMax;
        for (int c = 0; c < std::max(0, sd.ncand[e]); ++c)
          if ((*sd.to_curves).curve(static_cast<size_t>(e / cap) * capL + cand[c]) == B.curve) {
            sd.partner[e] = cand[c];
            sd.fate[e] = kMatched;
            break;
          }
      }
      ++decided;
    }
  return decided;
}

void StripeStereoReconstructor::finishRow(int v, Workspace& ws) const {
  Side& sd = ws.side_[0];
  const StripeEdge* le = (*sd.to).row(v);
  const StripeEdge* re = (*sd.from).row(v);
  const int nr = (*sd.from).count(v), cap = (*sd.from).capacity();
  const size_t base = static_cast<size_t>(v) * cap;
  int* partner = sd.partner.data() + base;
  unsigned char* fate = sd.fate.data() + base;
  Stats& st = ws.row_stats_[v];
  // Uniqueness: a left edge claimed by two right edges is trusted for neither.
  for (int j = 0; j < nr; ++j) {
    if (partner[j] < 0) continue;
    bool shared = false;
    for (int k = j + 1; k < nr; ++k)
      if (partner[k] == partner[j]) {
        partner[k] = -1;
        fate[k] = kConflict;
        shared = true;
      }
    if (shared) {
      partner[j] = -1;
      fate[j] = kConflict;
    }
  }
  // Order (C2): partners of increasing right edges increase; both of a crossing pair go.
  int last_j = -1;
  for (int j = 0; j < nr; ++j) {
    if (partner[j] < 0) continue;
    if (last_j >= 0 && partner[j] <= partner[last_j]) {
      partner[j] = partner[last_j] = -1;
      fate[j] = fate[last_j] = kConflict;
      last_j = -1;
      continue;
    }
    last_j = j;
  }
  EdgeMatch* out = ws.row_matches_.data() + base;
  int n = 0;
  for (int j = 0; j < nr; ++j) {
    switch (fate[j]) {
      case kNoCandidate: ++st.no_candidate; break;
      case kAmbiguous: ++st.ambiguous; break;
      case kConflict: ++st.conflicts; break;
      default: break;
    }
    if (partner[j] < 0) continue;
    const StripeEdge& el = le[partner[j]];
    const double w = tri_.stereoInverseDepth(el.x, re[j].x);  // eq. (4)
    if (!(w > 0)) continue;
    const Eigen::Vector3d P = tri_.pointOnLeftRay(el.x, v, w);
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

}  // namespace moire_pcl
