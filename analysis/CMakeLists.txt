# Pure analysis library: ellipse and ellipsoid fitting, compensation, deviation.
# Links only Eigen; no I/O, JSON, SQL, clocks or globals.
file(GLOB swinglab_analysis_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(swinglab_analysis ${swinglab_analysis_sources})
add_library(swinglab::analysis ALIAS swinglab_analysis)
target_include_directories(swinglab_analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_analysis PUBLIC Eigen3::Eigen)
# The per-sample loops of the fits are written for `#pragma omp simd`: vector
# reductions without -ffast-math, and no OpenMP runtime.
target_compile_options(swinglab_analysis PRIVATE -fopenmp-simd)
