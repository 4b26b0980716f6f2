#pragma once
/// \file Bounds on the numbers of a rig (rig file, projector model), shared by the checks.

namespace moire_pcl {

/// Physical bounds on the numbers of a rig, checked before anything is built from them (a typo
/// such as `pattern_period: 1e-9` would otherwise ask for billions of light planes).
namespace rig_limits {
constexpr int kMaxImageSize = 65536;       ///< camera and projector width and height, px
constexpr long long kMaxImagePixels = 1LL << 28;  ///< camera width x height (the rectification maps)
constexpr double kMinPeriodPx = 1.0;       ///< finer stripes than one projector pixel cannot be shown
constexpr int kMaxLightPlanes = 100000;    ///< pattern edges (two per period) or light_planes rows
constexpr double kMaxOffsetPx = 1e6;       ///< |pattern_offset|
constexpr int kMinSteps = 3, kMaxSteps = 64;  ///< pattern_steps (phase shifting)
constexpr double kMaxDistanceMm = 1e6;     ///< reference plane distance from the left camera (1 km)
constexpr long long kMaxRigFileBytes = 64LL << 20;  ///< a rig file (100 000 light planes take ~12 MB)
}  // namespace rig_limits

}  // namespace moire_pcl
