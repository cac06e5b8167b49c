// Wiring of `swinglab serve`: opens the archive, starts the job workers and the
// HTTP server, and runs until SIGINT/SIGTERM.
#pragma once

#include <expected>
#include <string>

#include "server/config.hpp"

namespace swinglab::server {

// Runs the server until SIGINT or SIGTERM, then stops accepting, finishes the
// requests in flight and stops the job workers. Prints
// "listening on http://ADDR:PORT" (flushed) once the socket is bound.
// Returns a message when the database cannot be opened or the address bound.
std::expected<void, std::string> serve(const ServerConfig& config);

}  // namespace swinglab::server
