# HTTP server (Boost.Beast), REST API, JSON DTOs and the job engine: HTTP
# adaptation of the use cases in pipeline/.
file(GLOB_RECURSE swinglab_server_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(swinglab_server ${swinglab_server_sources})
add_library(swinglab::server ALIAS swinglab_server)
target_include_directories(swinglab_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_server
  PUBLIC swinglab::pipeline swinglab::io Boost::headers Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB)
# The web UI is served from this folder unless --web-root says otherwise.
# PUBLIC: ServerConfig's default is compiled into every target that builds a
# config (the CLI's serve command too), so they must all see the same path.
target_compile_definitions(swinglab_server PUBLIC SWINGLAB_DEFAULT_WEB_ROOT="${PROJECT_SOURCE_DIR}/web")
