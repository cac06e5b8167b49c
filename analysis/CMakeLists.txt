# Pure analysis library: ellipse and ellipsoid fitting, compensation, deviation.
# Links only Eigen; no I/O, JSON, SQL, clocks or globals.
file(GLOB swinglab_analysis_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(swinglab_analysis ${swinglab_analysis_sources})
add_library(swinglab::analysis ALIAS swinglab_analysis)
target_include_directories(swinglab_analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_analysis PUBLIC Eigen3::Eigen)
# The per-sample loops of the fits are written for `#pragma omp simd`: vector
# reductions without -ffast-math, and no OpenMP runtime. -fno-math-errno: sqrt
# need not set errno (nothing here reads it), which otherwise keeps a branch in
# every loop that takes one and stops the vectoriser; -fno-trapping-math: no
# floating-point exception is ever enabled, so a comparison may be computed on
# every lane and selected (values and rounding are unchanged by either flag).
target_compile_options(swinglab_analysis PRIVATE -fopenmp-simd -fno-math-errno -fno-trapping-math)
# clang reports an `omp simd` loop it leaves scalar (at -O1, the fuzz build) as
# a warning; the loop is still correct, only slower there.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  target_compile_options(swinglab_analysis PRIVATE -Wno-pass-failed)
endif()
