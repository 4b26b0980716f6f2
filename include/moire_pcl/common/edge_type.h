#pragma once
/// \file The type of a stripe edge. Shared by the image analysis (fringe/), which finds edges and
/// knows no geometry, and the rig (geometry/), whose light planes carry the type of their edge.

namespace moire_pcl {

/// Edge type of a stripe edge, seen along increasing projector column (or image x).
enum class EdgeType : signed char { Falling = -1, Rising = +1 };

inline EdgeType flip(EdgeType t) { return t == EdgeType::Rising ? EdgeType::Falling : EdgeType::Rising; }

}  // namespace moire_pcl
