# Google Benchmark programs; the peers (OpenCV StereoBM / StereoSGBM) run in the same binary.
add_executable(bench_reconstruction bench_reconstruction.cpp)
target_link_libraries(bench_reconstruction PRIVATE moire_pcl benchmark::benchmark)
