# libFuzzer harnesses, one per parser and one for the HTTP request path.
# Built only with SWINGLAB_FUZZ=ON (clang++ and libc++); scripts/fuzz.sh runs them.
add_library(swinglab_fuzz_checks INTERFACE)
add_library(swinglab::fuzz_checks ALIAS swinglab_fuzz_checks)
target_include_directories(swinglab_fuzz_checks INTERFACE ${PROJECT_SOURCE_DIR})

set(SWINGLAB_FUZZERS)
function(swinglab_add_fuzzer name)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE swinglab::fuzz_checks ${ARGN})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  # Debian builds libFuzzer's own driver against libstdc++ (its std:: symbols
  # are std::__cxx11, not libc++'s std::__1), so that runtime is linked too;
  # the two live side by side in different namespaces. Named by file, because
  # clang++ -stdlib=libc++ rewrites a plain -lstdc++ into -lc++.
  target_link_libraries(fuzz_${name} PRIVATE -l:libstdc++.so.6)
  set(SWINGLAB_FUZZERS ${SWINGLAB_FUZZERS} fuzz_${name} PARENT_SCOPE)
endfunction()

swinglab_add_fuzzer(delimited swinglab::ingest)
swinglab_add_fuzzer(json swinglab::ingest)
swinglab_add_fuzzer(nmea swinglab::ingest)
swinglab_add_fuzzer(parse swinglab::ingest)
swinglab_add_fuzzer(ulog swinglab::ingest)
swinglab_add_fuzzer(dataflash swinglab::ingest)
swinglab_add_fuzzer(multipart swinglab::server)
swinglab_add_fuzzer(http swinglab::server swinglab::simulation nlohmann_json::nlohmann_json Boost::headers)

# Boost.Asio 1.74 still names std::result_of, which libc++ removes in C++20
# unless asked to keep it: for the sources that include Asio (the Beast
# session and the serve wiring, which the harnesses never call, and the HTTP
# harness through Beast's headers). Set here so that the server's own build
# stays untouched.
set(swinglab_asio_define _LIBCPP_ENABLE_CXX20_REMOVED_TYPE_TRAITS)
set_source_files_properties(${PROJECT_SOURCE_DIR}/server/http_server.cpp ${PROJECT_SOURCE_DIR}/server/serve.cpp
  DIRECTORY ${PROJECT_SOURCE_DIR}/server
  PROPERTIES COMPILE_DEFINITIONS ${swinglab_asio_define})
target_compile_definitions(fuzz_http PRIVATE ${swinglab_asio_define})

# `cmake --build build-fuzz --target fuzzers` builds the harnesses and only
# the libraries they need (not the swinglab executable).
add_custom_target(fuzzers DEPENDS ${SWINGLAB_FUZZERS})
