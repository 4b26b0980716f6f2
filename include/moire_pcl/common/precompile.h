#pragma once
/// \file Header-only instantiation of the templates over PointT, as PCL's `PCL_NO_PRECOMPILE`.
///
/// The library is compiled for pcl::PointXYZ and pcl::PointXYZI. For any other point type
/// (pcl::PointXYZRGB, a custom PCL_ADD_POINT4D struct, ...) define `PCL_NO_PRECOMPILE` (PCL's
/// own switch, which also makes PCL's templates header-only) or `MOIRE_PCL_NO_PRECOMPILE` (only
/// moire_pcl's) before including any moire_pcl header, or for the whole target:
///     target_compile_definitions(my_app PRIVATE PCL_NO_PRECOMPILE)
/// Each templated header (filters, measurement, the file grabber, StereoReconstructor::toCloud)
/// then includes its impl/*.hpp, so any point type with the fields the template reads compiles.
/// Translation units with and without the define can be mixed in one program; the library
/// always contains the pcl::PointXYZ and pcl::PointXYZI instantiations, whatever it was built with.
#if defined(PCL_NO_PRECOMPILE) && !defined(MOIRE_PCL_NO_PRECOMPILE)
#define MOIRE_PCL_NO_PRECOMPILE
#endif
