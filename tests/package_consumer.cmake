# The package.consumer test (issue 13, packaging): what a downstream project sees.
#   cmake -DBUILD_DIR=<moire_pcl build> -DSOURCE_DIR=<tests/package_consumer> -DWORK_DIR=<scratch>
#         -DCXX_COMPILER=<c++> -DGENERATOR=<generator> -DVERSION=<x.y.z>
#         -DINCLUDEDIR=include -DLIBDIR=lib -DDATADIR=share -DDOCDIR=share/doc/moire_pcl
#         -P package_consumer.cmake
# 1. installs the build tree into WORK_DIR/prefix (cmake --install), and checks the data and docs
#    are there;
# 2. configures tests/package_consumer (project(consumer CXX), C++14 of its own) against it, with
#    a C compiler that does not exist, so that anything enabling C fails;
# 3. builds it and checks that its link line has none of VTK, Qt, OpenNI or libusb;
# 4. runs it: one grabber frame, a filter, a measurement (the program checks the figures).
# Each step's time is printed; any failure is a FATAL_ERROR with the step's output.
foreach(v BUILD_DIR SOURCE_DIR WORK_DIR CXX_COMPILER GENERATOR VERSION INCLUDEDIR LIBDIR DATADIR DOCDIR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "package_consumer.cmake: -D${v}=... is required")
  endif()
endforeach()
set(prefix ${WORK_DIR}/prefix)
set(consumer_build ${WORK_DIR}/build)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

string(TIMESTAMP t_start "%s")
function(step name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "COMMAND")
  string(TIMESTAMP t0 "%s")
  execute_process(COMMAND ${arg_COMMAND} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  string(TIMESTAMP t1 "%s")
  math(EXPR dt "${t1} - ${t0}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${name} failed (${rc}) after ${dt} s:\n${out}")
  endif()
  message(STATUS "${name}: ${dt} s")
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

# 1. Install.
step("install" COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(f ${INCLUDEDIR}/moire_pcl/version.h
          ${INCLUDEDIR}/moire_pcl/common/precompile.h
          ${LIBDIR}/cmake/moire_pcl/moire_pclConfig.cmake
          ${LIBDIR}/cmake/moire_pcl/moire_pclFindPCL.cmake
          ${DATADIR}/moire_pcl/layouts/zzk-graycode-plane.yml
          ${DOCDIR}/rig-file.md
          ${DOCDIR}/README.md
          ${DOCDIR}/examples/CMakeLists.txt
          ${DOCDIR}/examples/grabber_lambda.cpp)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${prefix}/${f}")
  endif()
endforeach()
file(READ ${prefix}/${INCLUDEDIR}/moire_pcl/version.h version_h)
if(NOT version_h MATCHES "#define MOIRE_PCL_VERSION_STRING \"${VERSION}\"")
  message(FATAL_ERROR "the installed version.h does not say ${VERSION}:\n${version_h}")
endif()

# 2. Configure: a CXX-only project; no C compiler exists for it.
step("configure the consumer" COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${consumer_build} -G ${GENERATOR}
     -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
     -DCMAKE_C_COMPILER=${WORK_DIR}/no-such-c-compiler
     # Every library on the link line becomes a NEEDED entry (the toolchain's default
     # --as-needed would hide the VTK/Qt/OpenNI libraries an over-wide link interface adds).
     -DCMAKE_EXE_LINKER_FLAGS=-Wl,--no-as-needed)
set(configure_output "${step_output}")
# (CMAKE_C_COMPILER is reported unused: nothing enabled C.)
if(configure_output MATCHES "VTK|[( ]MPI[ :)]")
  message(FATAL_ERROR "configuring the consumer looked for VTK or MPI:\n${configure_output}")
endif()

# 3. Build, and look at what the program links (= its link line, see --no-as-needed above).
step("build the consumer" COMMAND ${CMAKE_COMMAND} --build ${consumer_build} --parallel 2)
set(exe ${consumer_build}/consumer)
find_program(READELF NAMES readelf)
if(READELF)
  execute_process(COMMAND ${READELF} -d ${exe} OUTPUT_VARIABLE dyn RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "readelf -d ${exe} failed")
  endif()
  string(REGEX MATCHALL "\\(NEEDED\\)[^\n]*\\[[^]]+\\]" needed "${dyn}")
  list(LENGTH needed n_needed)
  set(names)
  foreach(n ${needed})
    string(REGEX REPLACE ".*\\[([^]]+)\\].*" "\\1" n "${n}")
    list(APPEND names ${n})
  endforeach()
  string(REPLACE ";" " " names_str "${names}")
  message(STATUS "the consumer's link line has ${n_needed} shared libraries: ${names_str}")
  foreach(n ${names})
    if(n MATCHES "vtk|Qt|OpenNI|usb")
      message(FATAL_ERROR "the consumer links ${n}: the package exports more than the PCL components it uses")
    endif()
  endforeach()
else()
  message(STATUS "readelf not found: the consumer's libraries are not checked")
endif()

# 4. Run.
step("run the consumer" COMMAND ${exe})
message(STATUS "consumer output:\n${step_output}")
if(NOT step_output MATCHES "consumer: all checks passed")
  message(FATAL_ERROR "the consumer did not report success")
endif()
string(TIMESTAMP t_end "%s")
math(EXPR total "${t_end} - ${t_start}")
message(STATUS "package.consumer: ${total} s in all")
