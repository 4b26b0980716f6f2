# Finds the PCL components moire_pcl uses, and nothing more. Included by moire_pcl's own
# CMakeLists.txt and, installed, by moire_pclConfig.cmake, so that the library and its users link
# the same PCL libraries.
#
# Why not a plain find_package(PCL COMPONENTS ...): PCLConfig looks for pcl_io's optional
# back-ends (VTK, OpenNI, OpenNI2, libusb) whenever `io` is asked for, and puts every one it finds
# on pcl_io's link interface. A program linking pcl_io then links VTK (and through it Qt), and
# VTK's config needs the C language (its MPI target wants MPI::MPI_C), so that a project declared
# `project(X CXX)` fails to configure. moire_pcl includes none of those back-ends' headers
# (pcl/io/pcd_io.h, ply_io.h, obj_io.h, grabber.h, file_grabber.h only), so they are not looked
# for here; libpcl_io.so still loads them itself at run time, as its own dependencies. A project
# that found one of them before keeps it (its result is reused, not disabled).
#
# Sets MOIRE_PCL_PCL_COMPONENTS and MOIRE_PCL_PCL_TARGETS (the imported pcl_<component> targets
# to link), and PCL_FOUND. Arguments are passed on to find_package(PCL), e.g. REQUIRED or QUIET.
set(MOIRE_PCL_PCL_COMPONENTS common io filters sample_consensus segmentation features search kdtree)
set(MOIRE_PCL_PCL_TARGETS)
foreach(_moire_pcl_c IN LISTS MOIRE_PCL_PCL_COMPONENTS)
  list(APPEND MOIRE_PCL_PCL_TARGETS pcl_${_moire_pcl_c})
endforeach()

macro(moire_pcl_find_pcl)
  # PCLConfig creates its pcl_<component> targets without checking whether they exist: a second
  # find_package(PCL) in the same directory fails. Reuse them when the project found them all.
  set(_moire_pcl_have_all TRUE)
  foreach(_moire_pcl_t IN LISTS MOIRE_PCL_PCL_TARGETS)
    if(NOT TARGET ${_moire_pcl_t})
      set(_moire_pcl_have_all FALSE)
    endif()
  endforeach()
  if(_moire_pcl_have_all)
    set(PCL_FOUND TRUE)
  else()
    set(_moire_pcl_skipped)
    foreach(_moire_pcl_p VTK OpenNI OpenNI2 libusb)
      string(TOUPPER "${_moire_pcl_p}" _moire_pcl_P)
      if(NOT ${_moire_pcl_p}_FOUND AND NOT ${_moire_pcl_P}_FOUND AND NOT CMAKE_DISABLE_FIND_PACKAGE_${_moire_pcl_p})
        list(APPEND _moire_pcl_skipped ${_moire_pcl_p})
        set(CMAKE_DISABLE_FIND_PACKAGE_${_moire_pcl_p} TRUE)
      endif()
    endforeach()
    find_package(PCL 1.12 ${ARGN} COMPONENTS ${MOIRE_PCL_PCL_COMPONENTS})
    foreach(_moire_pcl_p IN LISTS _moire_pcl_skipped)
      unset(CMAKE_DISABLE_FIND_PACKAGE_${_moire_pcl_p})
    endforeach()
    unset(_moire_pcl_skipped)
  endif()
  unset(_moire_pcl_have_all)
endmacro()
