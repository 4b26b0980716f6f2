#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cstdint>
#include <limits>
#include <cmath>
#include <sstream>
#include <string>

namespace moire_pcl {

StripeStereoReconstructor::StripeStereoReconstructor(const StereoMoireRig& rig) : StripeStereoReconstructor(rig, Params()) {}

void StripeStereoParams::validate(int max_candidates_limit) const {
  if (max_candidates < 1 || max_candidates > max_candidates_limit)
    throw ParameterError("max_candidates must be in 1.." + std::to_string(max_candidates_limit));
  if (!(min_margin_edges >= 0) || !(margin_fraction >= 0) || min_votes < 1 ||
      !(min_vote_share > 0.5 && min_vote_share <= 1) || propagation_passes < 0)
    throw ParameterError("curve decisions: min_margin_edges, margin_fraction >= 0, min_votes >= 1, "
                         "min_vote_share in (0.5, 1], propagation_passes >= 0");
  if (neighbourhood_edges < 0 || neighbourhood_edges > 16 || !(neighbourhood_tolerance >= 0 && neighbourhood_tolerance < 1) ||
      neighbourhood_margin < 1)
    throw ParameterError("neighbourhood check: neighbourhood_edges in 0..16, neighbourhood_tolerance in [0, 1), "
                         "neighbourhood_margin >= 1");
  if (appearance_half_width < 0 || appearance_half_width > 64 || appearance_half_height < 0 ||
      appearance_half_height > 16 || !(appearance_lone_ncc > 0 && appearance_lone_ncc <= 1) ||
      !(appearance_lone_contrast >= 1))
    throw ParameterError("lone candidates: appearance_half_width in 0..64, appearance_half_height in 0..16, "
                         "appearance_lone_ncc in (0, 1], appearance_lone_contrast >= 1");
  if (!(region_link_fraction > 0 && region_link_fraction <= 1) || !(region_margin_per_row >= 0))
    throw ParameterError("region test: region_link_fraction in (0, 1], region_margin_per_row >= 0");
  if (!(region_link_level_ratio == 0 || region_link_level_ratio >= 1) ||
      !(region_link_level_quantile >= 0 && region_link_level_quantile <= 1))
    throw ParameterError("region test: region_link_level_ratio 0 (off) or >= 1, region_link_level_quantile in [0, 1]");
}

void StripeStereoReconstructor::Params::validate() const {
  ReconstructionParams::validate();
  StripeStereoParams::validate(Workspace::kMax);
}

StripeStereoReconstructor::StripeStereoReconstructor(const StereoMoireRig& rig, const Params& params)
    : StereoReconstructor(rig, params), params_(params) {
  params.StripeStereoParams::validate(Workspace::kMax);
  d_min_ = tri_.depthDisparity(params.max_depth_mm);
  d_max_ = tri_.depthDisparity(params.min_depth_mm);
}

std::string StripeStereoReconstructor::methodName() const { return "stripe stereo (eq. 4 depth)"; }

std::string StripeStereoReconstructor::summary(const StereoReconstructor::Workspace& base) const {
  const Stats& s = dynamic_cast<const Workspace&>(base).stats();
  std::ostringstream o;
  o << "cameras only: edges " << s.left_edges << " left, " << s.right_edges << " right; matched " << s.matched
    << ", ambiguous " << s.ambiguous << ", no candidate " << s.no_candidate << ", conflicts " << s.conflicts
    << ", weak run ends " << s.weak_ends;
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
constexpr unsigned char kNoCandidate = 0, kAmbiguous = 1, kMatched = 2, kConflict = 3, kWeakEnd = 4;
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
  resetPerEdge(proposal, f, -1);
  lone.resize(N);  // set per edge by candidatesOfRow
  fate.resize(N);
  to_len.assign(tc.curveCount(), 0);
  for (int v = 0; v < t.rows(); ++v)
    for (int i = 0; i < t.count(v); ++i) ++to_len[tc.curve(static_cast<size_t>(v) * t.capacity() + i)];
  // Row span of each curve of this image (ownRows: pieces of one stripe never share a row).
  from_first_row.assign(fc.curveCount(), std::numeric_limits<int>::max());
  from_last_row.assign(fc.curveCount(), -1);
  for (int v = 0; v < f.rows(); ++v)
    for (int i = 0; i < f.count(v); ++i) {
      const int c = fc.curve(static_cast<size_t>(v) * f.capacity() + i);
      from_first_row[c] = std::min(from_first_row[c], v);
      from_last_row[c] = std::max(from_last_row[c], v);
    }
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

  const int H = size.height, cap = ws.right_edges_.capacity();
  const size_t N = static_cast<size_t>(H) * cap;
  // Both ways: right edges look for left partners in [x + d_min, x + d_max], left edges for
  // right ones in [x - d_max, x - d_min]; a pair stands only when each side chose the other.
  Side* sides[2] = {&ws.side_[0], &ws.side_[1]};
  ws.side_[0].setup(ws.right_edges_, ws.left_edges_, ws.right_curves_, ws.left_curves_, d_min_, d_max_);
  ws.side_[1].setup(ws.left_edges_, ws.right_edges_, ws.left_curves_, ws.right_curves_, -d_max_, -d_min_);
  if (ws.row_matches_.size() != N) ws.row_matches_.resize(N);
  ws.row_count_.assign(H, 0);
  ws.row_stats_.assign(H, Stats{});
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
  for (int pass = 0; pass < params_.propagation_passes; ++pass) {
    cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
      for (int v = r.start; v < r.end; ++v) proposeRow(v, ws);
    });
    if (acceptProposals(ws) == 0) break;
  }
  checkRegions(ws);
  // Weak run ends (EdgeCurveParams::min_end_slope_ratio): marked on the final partners, which are
  // only read here, and dropped by finishRow.
  ws.weak_.resize(N);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) markWeakEnds(v, ws);
  });
  // Lone candidates (appearance_lone_ncc): an open right edge and its lone candidate, each the
  // other's, confirmed by the images around them. Last, so that they neither vote for curves nor
  // anchor the row propagation, and exempt from the weak-end rule and the region test (both judge
  // a pair by its curve or region, and these are decided per edge; where the window holds no
  // alias the region test has no shifted copy to weigh anyway); finishRow's uniqueness and order
  // checks apply. The correlation is symmetric: one per pair.
  if (params_.appearance_half_width > 0)
    cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
      for (int v = r.start; v < r.end; ++v) confirmLoneCandidates(v, ws);
    });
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
    s.weak_ends += ws.row_stats_[v].weak_ends;
  }
  s.left_edges = ws.left_edges_.total();
  s.right_edges = ws.right_edges_.total();
  s.matched = ws.matches_.size();
  ws.stats_ = s;
}

namespace {
// Whether `row` (n edges, sorted by x) has an edge of `type` within t of x, searching from
// index `start` in direction `dir`.
bool hasEdgeNear(const StripeEdge* row, int n, int start, int dir, double x, double t, EdgeType type) {
  for (int q = start; q >= 0 && q < n; q += dir) {
    const double dx = row[q].x - x;
    if (dir > 0 ? dx > t : dx < -t) return false;
    if (std::abs(dx) <= t && row[q].type == type) return true;
  }
  return false;
}

// Edge j of `from` against candidate i of `to`: of the K next edges either side of j, how many
// have a same-type edge at the same distance from i (within max(1 px, tol * distance)), less how
// many of the K next edges either side of i have none at the same distance from j, where that
// distance stays inside the `from` image (width `from_width`).
int neighbourhoodScore(const StripeEdge* from, int nf, int j, const StripeEdge* to, int nt, int i, int K, double tol,
                       int from_width) {
  int m = 0;
  for (int dir = -1; dir <= 1; dir += 2)
    for (int k = 1; k <= K; ++k) {
      const int jj = j + dir * k;
      if (jj < 0 || jj >= nf) break;
      const double dist = from[jj].x - from[j].x, t = std::max(1.0, tol * std::abs(dist));
      m += hasEdgeNear(to, nt, i + dir, dir, to[i].x + dist, t, from[jj].type);
    }
  // The other way round: where `to` has edges beside i that `from` lacks beside j (the pattern or
  // the surface ends in `from`), i is an alias.
  for (int dir = -1; dir <= 1; dir += 2)
    for (int k = 1; k <= K; ++k) {
      const int ii = i + dir * k;
      if (ii < 0 || ii >= nt) break;
      const double dist = to[ii].x - to[i].x, t = std::max(1.0, tol * std::abs(dist));
      const double want = from[j].x + dist;
      if (want < 0 || want > from_width - 1) break;
      m -= !hasEdgeNear(from, nf, j + dir, dir, want, t, to[ii].type);
    }
  return m;
}

// Zero-mean normalised cross-correlation of `a` around column xa and `b` around xb (rows
// v-h..v+h; columns outside either image are skipped), over the columns -R..0 (out[0]) and 0..R
// (out[1]); -1 where a window is flat. T: the pixel type, Acc: an accumulator that holds
// (2h+1) (R+1) of its squares.
template <typename T, typename Acc>
void halfWindowNcc(const cv::Mat& a, const cv::Mat& b, int v, int xa, int xb, int R, int h, double out[2]) {
  const int r0 = std::max(0, v - h), r1 = std::min(a.rows - 1, v + h);
  const int k0 = std::max({-R, -xa, -xb}), k1 = std::min({R, a.cols - 1 - xa, b.cols - 1 - xb});
  Acc S[2][5] = {};  // columns k0..0 and 0..k1: sum a, sum b, sum aa, sum bb, sum ab
  for (int r = r0; r <= r1; ++r) {
    const T* pa = a.ptr<T>(r) + xa;
    const T* pb = b.ptr<T>(r) + xb;
    for (int w = 0; w < 2; ++w)
      for (int k = w == 0 ? k0 : 0; k <= (w == 0 ? 0 : k1); ++k) {
        const Acc x = pa[k], y = pb[k];
        S[w][0] += x;
        S[w][1] += y;
        S[w][2] += x * x;
        S[w][3] += y * y;
        S[w][4] += x * y;
      }
  }
  const int cols[2] = {1 - k0, k1 + 1};
  for (int w = 0; w < 2; ++w) {
    const double n = static_cast<double>(r1 - r0 + 1) * cols[w];
    const double sa = static_cast<double>(S[w][0]), sb = static_cast<double>(S[w][1]);
    const double va = static_cast<double>(S[w][2]) - sa * sa / n, vb = static_cast<double>(S[w][3]) - sb * sb / n;
    out[w] = cols[w] >= 3 && va > 0 && vb > 0 ? (static_cast<double>(S[w][4]) - sa * sb / n) / std::sqrt(va * vb) : -1;
  }
}

void halfWindowNcc(const cv::Mat& a, const cv::Mat& b, int v, int xa, int xb, int R, int h, double out[2]) {
  if (a.depth() == CV_8U) halfWindowNcc<std::uint8_t, std::int64_t>(a, b, v, xa, xb, R, h, out);
  else halfWindowNcc<std::uint16_t, double>(a, b, v, xa, xb, R, h, out);
}
}  // namespace

bool StripeStereoReconstructor::isAlike(const StripeEdge& from, const StripeEdge& to) const {
  return to.type == from.type && levelsAlike(to, from, static_cast<float>(params_.max_level_ratio));
}

void StripeStereoReconstructor::candidatesOfRow(int v, Side& sd) const {
  const StripeEdge* le = (*sd.to).row(v);
  const StripeEdge* re = (*sd.from).row(v);
  const int nl = (*sd.to).count(v), nr = (*sd.from).count(v);
  const size_t base = static_cast<size_t>(v) * (*sd.from).capacity();
  const int K = params_.neighbourhood_edges;
  const int width = rect_.imageSize().width;
  constexpr int kScan = 64;  // candidates examined per edge; a window holding more is ambiguous
  const int Rw = params_.appearance_half_width;
  const double span = sd.hi - sd.lo;
  const float lone_contrast = static_cast<float>(params_.appearance_lone_contrast * params_.edges.min_contrast_gl);
  int found[kScan], score[kScan];
  for (int j = 0; j < nr; ++j) {
    const size_t e = base + j;
    int n = 0;
    bool overflow = false;
    const StripeEdge& er = re[j];
    const double lo = er.x + sd.lo, hi = er.x + sd.hi;
    const StripeEdge* it = std::lower_bound(le, le + nl, lo, [](const StripeEdge& a, double x) { return a.x < x; });
    for (int i = static_cast<int>(it - le); i < nl && le[i].x <= hi; ++i) {
      if (!isAlike(er, le[i])) continue;  // the loop bounds hold the window
      if (n == kScan) {
        overflow = true;
        break;
      }
      found[n++] = i;
    }
    // Lone candidates: with no other same-type edge of this row within the window's width
    // (and that width inside the image), the window cannot hold an alias of this stripe. An
    // alias is as strong as the edge, so its absence says so only where the edge's contrast
    // is well above the detector's floor (faint stripes lose their neighbours to it).
    sd.lone[e] = -1;
    if (Rw > 0 && n == 1 && er.contrast >= lone_contrast && er.x - span >= 0 && er.x + span <= width - 1) {
      bool repeats = false;
      for (int q = j - 1; q >= 0 && !repeats && er.x - re[q].x <= span; --q) repeats = re[q].type == er.type;
      for (int q = j + 1; q < nr && !repeats && re[q].x - er.x <= span; ++q) repeats = re[q].type == er.type;
      if (!repeats) sd.lone[e] = found[0];
    }
    // The neighbourhood check: the row's next edges either side, at their distances from this
    // one, in the other image too. Random widths and texture make that a code; a periodic pattern
    // scores its aliases alike except where the pattern or the surface ends.
    if (n > 1 && K > 0) {
      int best = 0;
      for (int c = 0; c < n; ++c)
        best = std::max(best, score[c] = neighbourhoodScore(re, nr, j, le, nl, found[c], K, params_.neighbourhood_tolerance,
                                                            width));
      if (best >= K) {
        int kept = 0;
        for (int c = 0; c < n; ++c)
          if (score[c] > best - params_.neighbourhood_margin) found[kept++] = found[c];
        n = kept;
      }
    }
    int* cand = sd.cands.data() + e * Workspace::kMax;
    const int stored = std::min(n, Workspace::kMax);
    std::copy(found, found + stored, cand);
    sd.ncand[e] = overflow || n > params_.max_candidates ? -1 : stored;
    sd.partner[e] = -1;
    sd.fate[e] = stored > 0 ? kAmbiguous : kNoCandidate;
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

int StripeStereoReconstructor::ownRows(const Side& sd, const Workspace& ws, const Workspace::Vote& x,
                                       int run_curve) const {
  const int capT = sd.to->capacity(), capF = sd.from->capacity();
  const int run_first = sd.from_first_row[run_curve], run_last = sd.from_last_row[run_curve];
  // This curve's pairs: a contiguous range of run_pairs_ (sorted by curve, then row), one per row.
  const Workspace::RunPair* pb = ws.run_pairs_.data() + x.pairs_begin;
  const Workspace::RunPair* pe = pb + x.n;
  int own = 0;
  // Walk the curve from its first row down, alongside the pairs (both in row order).
  const EdgeCurves& tc = *sd.to_curves;
  int t = x.anchor;
  while (tc.up(static_cast<size_t>(t)) >= 0) t = (t / capT - 1) * capT + tc.up(static_cast<size_t>(t));
  const Workspace::RunPair* it = pb;
  for (;;) {
    const int row = t / capT, ti = t % capT;
    while (it != pe && it->row < row) ++it;
    if (!(it != pe && it->row == row && it->to == t)) {  // not explained by the run
      const Workspace::RunPair* p = it == pe ? pe - 1 : it;  // the nearest pair in rows
      if (it != pb && (it == pe || row - (it - 1)->row < it->row - row)) p = it - 1;
      // Where this image shows the partner the run's disparity predicts (the disparity may
      // drift along the rows: 1 px, and 0.05 px a row away from the pair).
      const StripeEdge& et = sd.to->row(row)[ti];
      const float want = et.x - p->d, tol = 1.0f + 0.05f * static_cast<float>(std::abs(p->row - row));
      const StripeEdge* fr = sd.from->row(row);
      const StripeEdge* fe = fr + sd.from->count(row);
      bool broken = false;
      for (const StripeEdge* q = std::lower_bound(fr, fe, want - tol, [](const StripeEdge& a, float v) { return a.x < v; });
           !broken && q != fe && q->x <= want + tol; ++q) {
        // A break, not the curve's own row, only where that edge has this one among its
        // candidates (where the window, the intensity or the neighbourhood check ruled the pair
        // out, the row is evidence against the curve, as before), and it is a piece of the
        // run's stripe: the run's curve itself, or one that shares no row with it (a curve
        // beside it over the same rows is a neighbouring stripe, where an alias lands).
        const size_t fq = static_cast<size_t>(row) * capF + static_cast<size_t>(q - fr);
        if (q->type != et.type) continue;
        const int* cq = sd.cands.data() + fq * Workspace::kMax;
        if (!std::any_of(cq, cq + std::max(0, sd.ncand[fq]), [&](int c) { return c == ti; })) continue;
        const int F = sd.from_curves->curve(fq);
        broken = F == run_curve || sd.from_last_row[F] < run_first || sd.from_first_row[F] > run_last;
      }
      own += !broken;
    }
    const int d = tc.down(static_cast<size_t>(t));
    if (d < 0) break;
    t = (row + 1) * capT + d;
  }
  return own;
}

void StripeStereoReconstructor::decideRun(Side& sd, Workspace& ws, const int* edges, int n, size_t& decided) const {
  const int capF = sd.from->capacity(), capT = sd.to->capacity();
  auto& votes = ws.votes_;
  auto& pairs = ws.run_pairs_;
  votes.clear();
  pairs.clear();
  for (int q = 0; q < n; ++q) {
    const int e = edges[q], v = e / capF;
    const int* cand = sd.cands.data() + static_cast<size_t>(e) * Workspace::kMax;
    for (int c = 0; c < sd.ncand[e]; ++c) {
      const int t = v * capT + cand[c];
      const int C = sd.to_curves->curve(static_cast<size_t>(t));
      auto it = std::find_if(votes.begin(), votes.end(), [&](const Workspace::Vote& x) { return x.curve == C; });
      if (it == votes.end()) votes.push_back({C, 1, t});
      else ++it->n;
      pairs.push_back({C, v, t, sd.to->row(v)[cand[c]].x - sd.from->row(v)[e % capF].x});
    }
  }
  if (votes.empty()) return;
  std::sort(pairs.begin(), pairs.end(), [](const Workspace::RunPair& a, const Workspace::RunPair& b) {
    return a.curve != b.curve ? a.curve < b.curve : a.row < b.row;
  });
  for (auto& x : votes)
    x.pairs_begin = static_cast<int>(
        std::lower_bound(pairs.begin(), pairs.end(), x.curve,
                         [](const Workspace::RunPair& p, int c) { return p.curve < c; }) - pairs.begin());
  // Rows a curve of the other image explains, less half the rows it has on its own (ownRows).
  // The true partner spans the rows this image's stripe does (it ends at the same object and
  // shadow boundaries); a neighbouring stripe's curve, shifted by a period, generally does not.
  // Rows where this image has the stripe but linked it into another piece (texture, a fold, a
  // weak stretch break curves differently in the two views) are not counted against it: on the
  // uncalibrated real pair (feiran, bits 6-8) counting them left 27-35 % of the visible edges
  // out; on the random family (seeds 1-120) not counting them gave 1.7 % more correct points
  // and 7 % fewer wrong ones (median coverage 59.3 -> 60.4 %, median wrong 1.37 -> 1.44 %).
  const int run_curve = sd.from_curves->curve(static_cast<size_t>(edges[0]));
  const double margin_needed = std::max(params_.min_margin_edges, params_.margin_fraction * votes[0].n);
  if (votes.size() == 1 && votes[0].n - 0.5 * (sd.to_len[votes[0].curve] - votes[0].n) >= margin_needed) {
    // One candidate curve that wins against "no partner" even with every row it does not
    // explain counted against it (own <= to_len - n): the walk cannot change the decision.
    votes[0].own = sd.to_len[votes[0].curve] - votes[0].n;
  } else {
    for (auto& x : votes) x.own = ownRows(sd, ws, x, run_curve);
  }
  auto gain = [&](const Workspace::Vote& x) { return x.n - 0.5 * x.own; };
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
  int ja = -1;
  for (int jb = 0; jb < nr; ++jb) {
    if (sd.partner[base + jb] < 0) continue;
    if (ja >= 0 && jb - ja > 1) {
      const int ia = sd.partner[base + ja], ib = sd.partner[base + jb];
      const int gap = jb - ja - 1;
      bool same = ib - ia - 1 == gap;
      for (int t = 1; same && t <= gap; ++t) same = re[ja + t].type == le[ia + t].type;
      for (int t = 1; same && t <= gap; ++t) {
        const size_t e = base + ja + t;
        const int* cand = sd.cands.data() + e * Workspace::kMax;
        for (int c = 0; c < std::max(0, sd.ncand[e]); ++c)
          if (cand[c] == ia + t) sd.proposal[e] = ia + t;
      }
    }
    ja = jb;
  }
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
        if (sd.partner[e] >= 0 || sd.proposal[e] < 0) continue;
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

namespace {
int findRoot(std::vector<int>& parent, int a) {
  while (parent[a] != a) a = parent[a] = parent[parent[a]];
  return a;
}
}  // namespace

size_t StripeStereoReconstructor::checkRegions(Workspace& ws) const {
  if (!(params_.region_margin_per_row > 0)) return 0;
  Side& sd = ws.side_[0];
  const StripeEdges& RE = *sd.from;
  const StripeEdges& LE = *sd.to;
  const int H = RE.rows(), cap = RE.capacity(), capL = LE.capacity();
  auto& parent = ws.region_;
  auto& slot = ws.region_slot_;  // per paired right edge: its region's row in `score`
  auto& claim = ws.claim_;       // left edge -> the right edge paired with it, -1 (all -1 between frames)
  auto& paired = ws.paired_;     // the paired right edges, row by row
  parent.resize(static_cast<size_t>(H) * cap);
  slot.resize(parent.size());
  if (claim.size() != static_cast<size_t>(H) * capL) claim.assign(static_cast<size_t>(H) * capL, -1);
  paired.clear();
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const int e = v * cap + j;
      if (sd.partner[e] < 0) continue;
      parent[e] = e;
      paired.push_back({e, v});
    }
  auto& score = ws.region_score_;
  score.reserve(paired.size() * 7);  // at most one region per pair: nothing below allocates
  for (const auto& [e, v] : paired) claim[static_cast<size_t>(v) * capL + sd.partner[e]] = e;
  auto unite = [&](int a, int b) {
    a = findRoot(parent, a);
    b = findRoot(parent, b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  // Regions: pairs linked along their curves (the same left curve) or across the row (adjacent
  // right edges paired with adjacent left edges), where the disparity is continuous: it changes by
  // less than region_link_fraction of the local left stripe period. A part a period off joins
  // no correct neighbour, so it is tested on its own. But an alias can continue a surface's
  // disparity across a depth edge; the two right edges of such a link then lie on different
  // surfaces, and their levels differ. So a link also needs the two right edges' bright level
  // and contrast alike: within region_link_level_ratio, or the frame's own spread of that ratio
  // over its links (region_link_level_quantile), when textured surfaces make it wider.
  auto& links = ws.region_links_;
  auto& level_ratios = ws.region_level_ratios_;
  links.clear();
  level_ratios.clear();
  links.reserve(2 * paired.size());  // a row and a curve link per pair at most: nothing below allocates
  level_ratios.reserve(2 * paired.size());
  for (const auto& [e, v] : paired) {
    const int j = e - v * cap, i = sd.partner[e], nl = LE.count(v);
    const StripeEdge* le = LE.row(v);
    const bool row_link = j + 1 < RE.count(v) && sd.partner[e + 1] == i + 1;
    const int d = sd.from_curves->down(e);
    const int e2 = d >= 0 ? (v + 1) * cap + d : -1;
    const bool curve_link = e2 >= 0 && sd.partner[e2] >= 0 &&
                            sd.to_curves->curve(static_cast<size_t>(v) * capL + i) ==
                                sd.to_curves->curve(static_cast<size_t>(v + 1) * capL + sd.partner[e2]);
    if (!row_link && !curve_link) continue;
    double period = std::numeric_limits<double>::infinity();  // to the nearest same-type left edge
    for (int q = i + 1; q < nl; ++q)
      if (le[q].type == le[i].type) {
        period = le[q].x - le[i].x;
        break;
      }
    for (int q = i - 1; q >= 0; --q)
      if (le[q].type == le[i].type) {
        period = std::min<double>(period, le[i].x - le[q].x);
        break;
      }
    const double disp = le[i].x - RE.row(v)[j].x, tol = params_.region_link_fraction * period;
    const StripeEdge& er = RE.row(v)[j];
    if (row_link && std::abs(le[i + 1].x - RE.row(v)[j + 1].x - disp) < tol) {
      links.push_back({e, e + 1, levelRatio(er, RE.row(v)[j + 1])});
      level_ratios.push_back(links.back().ratio);
    }
    if (curve_link && std::abs(LE.row(v + 1)[sd.partner[e2]].x - RE.row(v + 1)[d].x - disp) < tol) {
      links.push_back({e, e2, levelRatio(er, RE.row(v + 1)[d])});
      level_ratios.push_back(links.back().ratio);
    }
  }
  float max_ratio = std::numeric_limits<float>::infinity();
  if (params_.region_link_level_ratio > 0 && !level_ratios.empty()) {
    const size_t k = std::min(level_ratios.size() - 1,
                              static_cast<size_t>(params_.region_link_level_quantile * level_ratios.size()));
    std::nth_element(level_ratios.begin(), level_ratios.begin() + k, level_ratios.end());
    max_ratio = std::max(static_cast<float>(params_.region_link_level_ratio), level_ratios[k]);
  }
  for (const auto& l : links)
    if (!(l.ratio > max_ratio)) unite(l.a, l.b);
  // Each region against itself shifted by one and two stripe periods either way (the same edge
  // type one or two stripes over in the left row): the pairs that stay candidates and collide with
  // no pair of another region. A periodic pattern repeats, so a region a period off explains its
  // rows about as well as the truth, except where the surface ends; a region that its shifted copy
  // explains within the margin is not decided by what it holds and is left out.
  constexpr int kShifts = 4;
  static constexpr int kShift[kShifts] = {-2, -1, 1, 2};
  constexpr int kStride = kShifts + 3;  // per region: the shifts' counts, pairs, rows, last row
  static_assert(kStride == 7, "score.reserve above");
  score.clear();
  for (const auto& [e, v] : paired) {
    const int r = findRoot(parent, e);
    if (r == e) {  // a root comes before its region's other edges (the smaller index wins in unite)
      slot[e] = static_cast<int>(score.size() / kStride);
      score.resize(score.size() + kStride, 0);
      score.back() = -1;
    } else {
      slot[e] = slot[r];
    }
  }
  for (const auto& [e, v] : paired) {
    const StripeEdge* le = LE.row(v);
    const int nl = LE.count(v), i = sd.partner[e], own = slot[e];
    int* sc = score.data() + static_cast<size_t>(own) * kStride;
    ++sc[kShifts];
    if (sc[kShifts + 2] != v) {  // rows are visited in order
      sc[kShifts + 2] = v;
      ++sc[kShifts + 1];
    }
    const StripeEdge& er = RE.row(v)[e - v * cap];
    for (int k = 0; k < kShifts; ++k) {
      const int step = kShift[k] > 0 ? 1 : -1;
      int q = i;
      for (int left = std::abs(kShift[k]); left > 0;) {
        q += step;
        if (q < 0 || q >= nl) break;
        if (le[q].type == le[i].type) --left;
      }
      // A candidate by window and intensity (the neighbourhood check would judge the shifted
      // pair by the very row ends this test is about).
      if (q < 0 || q >= nl || !(le[q].x - er.x >= sd.lo && le[q].x - er.x <= sd.hi) || !isAlike(er, le[q])) continue;
      const int o = claim[static_cast<size_t>(v) * capL + q];
      if (o < 0 || slot[o] == own) ++sc[k];
    }
  }
  size_t dropped = 0;
  for (const auto& [e, v] : paired) {
    claim[static_cast<size_t>(v) * capL + sd.partner[e]] = -1;
    const int* sc = score.data() + static_cast<size_t>(slot[e]) * kStride;
    const int best_shift = *std::max_element(sc, sc + kShifts);
    if (sc[kShifts] - best_shift < std::max(params_.min_margin_edges, params_.region_margin_per_row * sc[kShifts + 1])) {
      sd.partner[e] = -1;
      sd.fate[e] = kAmbiguous;
      ++dropped;
    }
  }
  return dropped;
}

void StripeStereoReconstructor::markWeakEnds(int v, Workspace& ws) const {
  const Side& sd = ws.side_[0];
  const int cap = sd.from->capacity(), capL = sd.to->capacity();
  for (int j = 0; j < sd.from->count(v); ++j) {
    const size_t e = static_cast<size_t>(v) * cap + j;
    ws.weak_[e] = 0;
    if (sd.partner[e] < 0) continue;
    const int curve = sd.to_curves->curve(static_cast<size_t>(v) * capL + sd.partner[e]);
    ws.weak_[e] = sd.from_curves->isWeakRunEnd(*sd.from, v, j, params_.curves, [&](int row, int i) {
      const int q = sd.partner[static_cast<size_t>(row) * cap + i];
      return q >= 0 && sd.to_curves->curve(static_cast<size_t>(row) * capL + q) == curve;
    });
  }
}

void StripeStereoReconstructor::confirmLoneCandidates(int v, Workspace& ws) const {
  Side& R = ws.side_[0];
  const Side& L = ws.side_[1];
  const StripeEdge* re = ws.right_edges_.row(v);
  const StripeEdge* le = ws.left_edges_.row(v);
  const size_t base = static_cast<size_t>(v) * ws.right_edges_.capacity();
  const size_t baseL = static_cast<size_t>(v) * ws.left_edges_.capacity();
  const double min_ncc = params_.appearance_lone_ncc;
  for (int j = 0; j < ws.right_edges_.count(v); ++j) {
    const size_t e = base + j;
    const int i = R.lone[e];
    if (R.partner[e] >= 0 || i < 0 || L.lone[baseL + i] != j) continue;
    // A hidden partner (occlusion, shadow) leaves an unrelated edge alone in the window: the
    // images around the two then differ on one side at least.
    double ncc[2];
    halfWindowNcc(ws.right_, ws.left_, v, static_cast<int>(std::lround(re[j].x)), static_cast<int>(std::lround(le[i].x)),
                  params_.appearance_half_width, params_.appearance_half_height, ncc);
    if (!(ncc[0] >= min_ncc && ncc[1] >= min_ncc)) continue;
    R.partner[e] = i;
    R.fate[e] = kMatched;  // weak_[e] is 0: markWeakEnds saw the edge unpaired
  }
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
  for (int j = 0; j < nr; ++j)
    if (ws.weak_[base + j]) {
      partner[j] = -1;
      fate[j] = kWeakEnd;
    }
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
      case kWeakEnd: ++st.weak_ends; break;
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
