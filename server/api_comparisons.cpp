// POST /api/v1/comparisons and GET /api/v1/sessions/{id}/comparison: the
// Table-1 comparison of runs against a baseline run, with classification.
#include <nlohmann/json.hpp>

#include "analysis/comparison.hpp"
#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"
#include "pipeline/analyze.hpp"
#include "pipeline/result_tables.hpp"

#include <memory>
#include <numbers>

namespace swinglab::server {
namespace {

using nlohmann::json;

// A comparison re-runs the analysis of each log; this bounds the work of one request.
constexpr std::size_t kMaxComparedLogs = 50;

using json_fields::Meta;
using json_fields::Object;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// Why phi means nothing for this run (the analysis' phi_undetermined warning,
// with its figures), or nullopt when phi is determined.
std::optional<std::string> phi_reason(const analysis::CaseRow& row, const analysis::SwingAnalysis& analysis) {
  if (row.phi_determined) return std::nullopt;
  for (const analysis::Warning& w : analysis.warnings) {
    if (w.code == analysis::WarningCode::PhiUndetermined) return w.message;
  }
  return std::nullopt;
}

template <class T, class Build>
std::unique_ptr<const Object<T>> table(std::string name, std::string description, Build build) {
  auto t = std::make_unique<Object<T>>(std::move(name), std::move(description));
  build(*t);
  return t;
}

// One row's fitted ellipse with the analysis it came from.
struct EllipseRow {
  const analysis::CaseRow& row;
  const analysis::SwingAnalysis& analysis;
};

const Object<EllipseRow>& row_ellipse_table() {
  static const auto t = table<EllipseRow>(
      "ComparisonEllipse", "One run's fitted ellipse (Table 1 row), field values in the log's unit", [](auto& o) {
        o.field("name", "Case label and log id, e.g. hard1 #3", [](const EllipseRow& r) -> const auto& { return r.row.name; })
            .merge(pipeline::ellipse_table(),
                   [](const EllipseRow& r) { return pipeline::FittedEllipse{r.row.ellipse, r.row.sigma}; })
            .field("axis_ratio", "rx / ry", [](const EllipseRow& r) { return r.row.axis_ratio; })
            .field("phi_determined", "false for a near-circular fit: phi means nothing",
                   [](const EllipseRow& r) { return r.row.phi_determined; })
            .field("phi_undetermined_reason", "Why phi is undetermined (with the axis ratio); null when determined",
                   [](const EllipseRow& r) { return phi_reason(r.row, r.analysis); });
      });
  return *t;
}

const Object<analysis::CaseChange>& change_table() {
  static const auto t = table<analysis::CaseChange>(
      "CaseChange", "The figures that decided the classification, case minus baseline (field values in the log's unit)",
      [](auto& o) {
        using C = analysis::CaseChange;
        o.field("center_shift", "|c - c0|", &C::center_shift)
            .field("center_shift_sigma", "Its 1-sigma from both fits", &C::center_shift_sigma)
            .field("center_shift_pct", "center_shift as % of the baseline's mean radius", &C::center_shift_pct)
            .field("center_threshold", "What center_shift had to exceed", &C::center_threshold)
            .field("drx", "rx - rx0", &C::drx)
            .field("dry", "ry - ry0", &C::dry)
            .field("daxis_ratio", "axis ratio - baseline's", &C::daxis_ratio)
            .field("dphi_rad", "phi - phi0, radians, wrapped to (-pi/2, pi/2]; meaningful only when both are determined",
                   &C::dphi)
            .field("dphi_deg", "The same in degrees", [](const C& c) { return c.dphi * kDegPerRad; })
            .field("center_moved", "The centre moved", &C::center_moved)
            .field("radii_changed", "A semi-axis or the axis ratio changed", &C::radii_changed);
      });
  return *t;
}

struct CaseBody {
  std::int64_t log_id;
  const analysis::CaseComparison& comparison;
  const analysis::SwingAnalysis& analysis;
};

const Object<CaseBody>& case_table() {
  static const auto t = table<CaseBody>("ComparisonCase", "One case against the baseline", [](auto& o) {
    o.field("log_id", "The case's log", &CaseBody::log_id)
        .object("ellipse", "Its fitted ellipse", row_ellipse_table(),
                [](const CaseBody& c) { return EllipseRow{c.comparison.row, c.analysis}; })
        .object("change", "Against the baseline", change_table(),
                [](const CaseBody& c) -> const auto& { return c.comparison.change; })
        .object("against_baseline", "Its compensated heading error with the baseline's reference zero",
                pipeline::deviation_stats_table(),
                [](const CaseBody& c) -> const auto& { return c.comparison.against_baseline; })
        .field("classification", "The disturbance", [](const CaseBody& c) { return analysis::to_string(c.comparison.disturbance); },
               Meta{.values = pipeline::disturbance_names()})
        .field("reason", "The figures that decided it", [](const CaseBody& c) -> const auto& { return c.comparison.reason; });
  });
  return *t;
}

struct BaselineBody {
  std::int64_t log_id;
  const analysis::ComparisonTable& table;
  const analysis::SwingAnalysis& analysis;
};

const Object<BaselineBody>& baseline_table() {
  static const auto t = table<BaselineBody>("ComparisonBaseline", "The baseline run", [](auto& o) {
    o.field("log_id", "The baseline's log", &BaselineBody::log_id)
        .object("ellipse", "Its fitted ellipse", row_ellipse_table(),
                [](const BaselineBody& b) { return EllipseRow{b.table.baseline, b.analysis}; })
        .field("zero_deg", "Its reference zero, degrees", [](const BaselineBody& b) { return b.table.baseline_zero_deg; })
        .object("deviation", "Its compensated heading error against its own zero", pipeline::deviation_stats_table(),
                [](const BaselineBody& b) -> const auto& { return b.table.baseline_deviation; });
  });
  return *t;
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

const Object<Refused>& refused_table() {
  static const auto t = table<Refused>("ComparisonRefused", "A log whose analysis refused its data", [](auto& o) {
    o.field("log_id", "The log", &Refused::log_id)
        .field("kind", "Stable code of the refusal", &Refused::kind)
        .field("message", "What is wrong", &Refused::message);
  });
  return *t;
}

struct ComparisonBody {
  BaselineBody baseline;
  std::vector<CaseBody> cases;
  std::vector<Refused> refused;
};

const Object<ComparisonBody>& comparison_table() {
  static const auto t = table<ComparisonBody>(
      "Comparison", "Table-1 comparison of runs against a baseline run, with classification", [](auto& o) {
        o.field("analysis_version", "Version of the analysis that ran", [](const ComparisonBody&) { return analysis::kAnalysisVersion; })
            .object("baseline", "The baseline", baseline_table(), &ComparisonBody::baseline)
            .object("cases", "Each compared log that the analysis accepted, in the order given", case_table(),
                    &ComparisonBody::cases)
            .object("refused", "Logs whose analysis refused their data (the others are still compared)",
                    refused_table(), &ComparisonBody::refused);
      });
  return *t;
}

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
  std::vector<Refused> refused;
  for (std::int64_t id : ids) {
    std::expected<Analysed, AnalyseFailure> one = analyse(id, services, request);
    if (!one) {
      if (one.error().problem) return std::move(*one.error().problem);
      const Refused& r = *one.error().refused;
      refused.push_back(r);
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
  ComparisonBody body{{baseline->log.id, table, baseline->analysis}, {}, std::move(refused)};
  for (std::size_t i = 0; i < table.cases.size(); ++i) {
    body.cases.push_back({cases[i].log.id, table.cases[i], cases[i].analysis});
  }
  return json_response(200, dump(comparison_table().write(body)));
}

}  // namespace

void add_comparison_schemas(json& components) {
  comparison_table().collect(components);
  components["ComparisonRequest"] = {
      {"type", "object"},
      {"description", "The logs to compare against a baseline log; each is analysed with the default parameters"},
      {"required", json::array({"baseline", "logs"})},
      {"properties",
       {{"baseline", {{"type", "integer"}, {"format", "int64"}, {"description", "Log id of the baseline"}}},
        {"logs",
         {{"type", "array"},
          {"items", {{"type", "integer"}, {"format", "int64"}}},
          {"maxItems", kMaxComparedLogs},
          {"description", "Log ids to compare"}}}}},
      {"additionalProperties", false},
      {"examples", json::array({json{{"baseline", 1}, {"logs", json::array({2, 3})}}})}};
}

Response handle_post_comparison(const Request& request, Services& services) {
  const json body = json::parse(request.body.view(), nullptr, false);
  if (body.is_discarded() || !body.is_object()) return bad_request("The body must be a JSON object.", request);
  for (const auto& [key, value] : body.items()) {
    if (key != "baseline" && key != "logs") {
      return bad_request("Unknown field \"" + key + "\" (the body takes \"baseline\" and \"logs\").", request);
    }
  }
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
