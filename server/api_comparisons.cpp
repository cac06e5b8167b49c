// POST /api/v1/comparisons and GET /api/v1/sessions/{id}/comparison: the
// Table-1 comparison of runs against a baseline run, with classification.
#include <nlohmann/json.hpp>

#include "analysis/comparison.hpp"
#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"
#include "pipeline/analyze.hpp"

namespace swinglab::server {
namespace {

using nlohmann::json;

// A comparison re-runs the analysis of each log; this bounds the work of one request.
constexpr std::size_t kMaxComparedLogs = 50;

// Why phi means nothing for this run (the analysis' phi_undetermined warning,
// with its figures), or null when phi is determined.
json phi_reason(const analysis::SwingAnalysis& analysis) {
  for (const analysis::Warning& w : analysis.warnings) {
    if (w.code == analysis::WarningCode::PhiUndetermined) return w.message;
  }
  return nullptr;
}

json ellipse_json(const analysis::CaseRow& row, const analysis::SwingAnalysis& analysis) {
  return json{{"name", row.name},
              {"cx", row.ellipse.center.x()},
              {"cy", row.ellipse.center.y()},
              {"rx", row.ellipse.rx},
              {"ry", row.ellipse.ry},
              {"phi", row.ellipse.phi},
              {"sigma", {{"cx", row.sigma.cx}, {"cy", row.sigma.cy}, {"rx", row.sigma.rx}, {"ry", row.sigma.ry},
                         {"phi", row.sigma.phi}}},
              {"axis_ratio", row.axis_ratio},
              {"phi_determined", row.phi_determined},
              {"phi_undetermined_reason", row.phi_determined ? json(nullptr) : phi_reason(analysis)}};
}

json stats_json(const analysis::DeviationStats& stats) {
  return json{{"zero_offset_deg", stats.zero_offset_deg},   {"relative_max_deg", stats.relative_max_deg},
              {"relative_rms_deg", stats.relative_rms_deg}, {"absolute_max_deg", stats.absolute_max_deg},
              {"absolute_rms_deg", stats.absolute_rms_deg}, {"count", stats.count}};
}

struct Analysed {
  storage::LogRecord log;
  analysis::SwingAnalysis analysis;
};

// A log whose analysis refused its data: listed beside the compared cases.
struct Refused {
  std::int64_t log_id = 0;
  std::string kind;
  std::string message;
};

// Why analyse() failed: a problem for the whole request (unknown log, storage),
// or a refusal of this log's data, which leaves the other logs comparable.
struct AnalyseFailure {
  std::optional<Response> problem;
  std::optional<Refused> refused;
};

// Runs the analysis of one log with default parameters.
std::expected<Analysed, AnalyseFailure> analyse(std::int64_t id, Services& services, const Request& request) {
  storage::Result<storage::LogRecord> log = services.store.get_log(id);
  if (!log) return std::unexpected(AnalyseFailure{storage_problem(log.error(), request), {}});
  storage::Result<SampleTable> samples = services.store.load_samples(id);
  if (!samples) return std::unexpected(AnalyseFailure{storage_problem(samples.error(), request), {}});
  const pipeline::AnalysisParameters parameters;
  const pipeline::PipelineInput input = pipeline::make_pipeline_input(*samples, parameters);
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = pipeline::run_pipeline(input, parameters);
  if (!result) {
    return std::unexpected(AnalyseFailure{
        {}, Refused{id, std::string(analysis::to_string(result.error().kind)), result.error().message}});
  }
  return Analysed{std::move(*log), std::move(*result)};
}

std::string case_name(const storage::LogRecord& log) {
  if (!log.metadata.case_label.empty()) return log.metadata.case_label + " #" + std::to_string(log.id);
  return "log " + std::to_string(log.id);
}

Response compare(std::int64_t baseline_id, const std::vector<std::int64_t>& ids, Services& services,
                 const Request& request) {
  if (ids.size() > kMaxComparedLogs) {
    return bad_request("At most " + std::to_string(kMaxComparedLogs) + " logs per comparison.", request);
  }
  std::expected<Analysed, AnalyseFailure> baseline = analyse(baseline_id, services, request);
  if (!baseline) {
    if (baseline.error().problem) return std::move(*baseline.error().problem);
    // Without the baseline there is nothing to compare against.
    const Refused& r = *baseline.error().refused;
    return problem_response(
        {ApiErrorKind::AnalysisRefused, "baseline log " + std::to_string(r.log_id) + ": " + r.message, {}, {}},
        request.path);
  }
  std::vector<Analysed> cases;
  json refused = json::array();
  for (std::int64_t id : ids) {
    std::expected<Analysed, AnalyseFailure> one = analyse(id, services, request);
    if (!one) {
      if (one.error().problem) return std::move(*one.error().problem);
      const Refused& r = *one.error().refused;
      refused.push_back(json{{"log_id", r.log_id}, {"kind", r.kind}, {"message", r.message}});
      continue;
    }
    cases.push_back(std::move(*one));
  }
  const std::string baseline_name = case_name(baseline->log);
  std::vector<std::string> names;
  for (const Analysed& one : cases) names.push_back(case_name(one.log));
  std::vector<analysis::NamedAnalysis> named;
  for (std::size_t i = 0; i < cases.size(); ++i) named.push_back({names[i], &cases[i].analysis});
  const analysis::ComparisonTable table = analysis::compare_cases({baseline_name, &baseline->analysis}, named);
  json rows = json::array();
  for (std::size_t i = 0; i < table.cases.size(); ++i) {
    const analysis::CaseComparison& c = table.cases[i];
    rows.push_back(json{{"log_id", cases[i].log.id},
                        {"ellipse", ellipse_json(c.row, cases[i].analysis)},
                        {"change",
                         {{"center_shift", c.change.center_shift},
                          {"center_shift_sigma", c.change.center_shift_sigma},
                          {"center_shift_pct", c.change.center_shift_pct},
                          {"center_threshold", c.change.center_threshold},
                          {"drx", c.change.drx},
                          {"dry", c.change.dry},
                          {"daxis_ratio", c.change.daxis_ratio},
                          {"dphi", c.change.dphi},
                          {"center_moved", c.change.center_moved},
                          {"radii_changed", c.change.radii_changed}}},
                        {"against_baseline", stats_json(c.against_baseline)},
                        {"classification", std::string(analysis::to_string(c.disturbance))},
                        {"reason", c.reason}});
  }
  return json_response(200, dump(json{{"analysis_version", std::string(analysis::kAnalysisVersion)},
                                      {"baseline",
                                       {{"log_id", baseline->log.id},
                                        {"ellipse", ellipse_json(table.baseline, baseline->analysis)},
                                        {"zero_deg", table.baseline_zero_deg},
                                        {"deviation", stats_json(table.baseline_deviation)}}},
                                      {"cases", std::move(rows)},
                                      {"refused", std::move(refused)}}));
}

}  // namespace

Response handle_post_comparison(const Request& request, Services& services) {
  const json body = json::parse(request.body, nullptr, false);
  if (body.is_discarded() || !body.is_object()) return bad_request("The body must be a JSON object.", request);
  if (!body.contains("baseline") || !body.at("baseline").is_number_integer()) {
    return bad_request("\"baseline\" must be a log id.", request);
  }
  if (!body.contains("logs") || !body.at("logs").is_array()) {
    return bad_request("\"logs\" must be an array of log ids.", request);
  }
  std::vector<std::int64_t> ids;
  for (const json& id : body.at("logs")) {
    if (!id.is_number_integer()) return bad_request("\"logs\" must be an array of log ids.", request);
    ids.push_back(id.get<std::int64_t>());
  }
  return compare(body.at("baseline").get<std::int64_t>(), ids, services, request);
}

Response handle_session_comparison(const Request& request, Services& services) {
  const std::string session(request.path_param("id"));
  storage::Result<std::vector<storage::LogRecord>> logs = services.store.logs_in_session(session);
  if (!logs) return storage_problem(logs.error(), request);
  if (logs->empty()) {
    return problem_response({ApiErrorKind::NotFound, "No logs in session \"" + session + "\".", {}, {}},
                            request.path);
  }
  std::optional<std::int64_t> baseline;
  if (std::optional<std::string_view> chosen = request.query_param("baseline")) {
    baseline = parse_id(*chosen);
    if (!baseline) return bad_request("baseline must be a log id.", request);
  } else {
    for (const storage::LogRecord& log : *logs) {
      if (log.metadata.case_label == "original") {
        baseline = log.id;
        break;
      }
    }
    if (!baseline) {
      return problem_response({ApiErrorKind::Conflict,
                               "The session has no log with case_label \"original\"; pass ?baseline=ID.", {}, {}},
                              request.path);
    }
  }
  std::vector<std::int64_t> ids;
  for (const storage::LogRecord& log : *logs) {
    if (log.id != *baseline) ids.push_back(log.id);
  }
  return compare(*baseline, ids, services, request);
}

}  // namespace swinglab::server
