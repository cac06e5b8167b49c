// Helpers of the tests that drive batches through a real server's job API:
// a simulated upload, the job counts and one job's document.
#pragma once

#include <chrono>
#include <cstdint>
#include <expected>
#include <stdexcept>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "ingest/parse.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "test/server/server_process.hpp"

namespace swinglab::server::testing {

// The CSV of an 'original' swing of `samples` samples.
inline std::string simulated_csv(std::uint64_t seed, std::size_t samples) {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset("original");
  if (!spec) throw std::runtime_error(spec.error().message);
  spec->sample_count = samples;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, seed);
  if (!log) throw std::runtime_error(log.error().message);
  return ingest::write_csv(log->table, "counts");
}

inline std::int64_t jobs_in_state(const ServerProcess& server, const std::string& state) {
  return server.get("/api/v1/jobs?limit=1&state=" + state).parsed().at("total").get<std::int64_t>();
}

inline nlohmann::json get_job(const ServerProcess& server, std::int64_t id) {
  return server.get("/api/v1/jobs/" + std::to_string(id)).parsed();
}

// Waits until no job is queued or running (the uploads' analyses are done).
inline bool wait_until_idle(const ServerProcess& server, std::chrono::seconds deadline_after,
                            std::chrono::milliseconds poll) {
  const auto deadline = std::chrono::steady_clock::now() + deadline_after;
  while (std::chrono::steady_clock::now() < deadline) {
    if (jobs_in_state(server, "queued") == 0 && jobs_in_state(server, "running") == 0) return true;
    std::this_thread::sleep_for(poll);
  }
  return false;
}

}  // namespace swinglab::server::testing
