# Simulator of rotation logs with known truth (deterministic for a given seed).
file(GLOB swinglab_simulation_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(swinglab_simulation ${swinglab_simulation_sources})
add_library(swinglab::simulation ALIAS swinglab_simulation)
target_include_directories(swinglab_simulation PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_simulation PUBLIC swinglab::analysis swinglab::core)
