// JSON form of the analysis parameters (see the header for the fields).
#include "pipeline/parameters.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <utility>

#include <nlohmann/json.hpp>

#include "pipeline/enum_names.hpp"
#include "pipeline/parameters_table.hpp"

namespace swinglab::pipeline {
namespace {

using nlohmann::json;

// Every value of each enum, for the text → enum direction.
constexpr analysis::ReferenceMode kReferenceModes[] = {
    analysis::ReferenceMode::Auto, analysis::ReferenceMode::Column, analysis::ReferenceMode::UniformRotation};
constexpr analysis::RateMode kRateModes[] = {analysis::RateMode::Auto, analysis::RateMode::Free,
                                             analysis::RateMode::WholeTurns};

std::string_view name_of(analysis::ReferenceMode mode) { return analysis::to_string(mode); }
std::string_view name_of(analysis::RateMode mode) { return analysis::to_string(mode); }
std::string_view name_of(AttitudeSource source) { return to_string(source); }

template <typename Enum, std::size_t N>
std::optional<Enum> enum_from_string(const Enum (&values)[N], std::string_view text) {
  for (Enum value : values) {
    if (name_of(value) == text) return value;
  }
  return std::nullopt;
}

template <typename Enum, std::size_t N>
std::string allowed_values(const Enum (&values)[N]) {
  std::string out;
  for (Enum value : values) {
    if (!out.empty()) out += ", ";
    out += '"';
    out += name_of(value);
    out += '"';
  }
  return out;
}

ParametersError invalid(std::string message) {
  return ParametersError{ParametersError::Kind::InvalidField, std::move(message)};
}

json parameters_json(const AnalysisParameters& parameters) { return analysis_parameters_table().write(parameters); }

std::expected<std::string, ParametersError> string_field(const json& object, const char* name) {
  const json& value = object.at(name);
  if (!value.is_string()) return std::unexpected(invalid(std::string("\"") + name + "\" must be a string"));
  return value.get<std::string>();
}

}  // namespace

const json_fields::Object<AnalysisParameters>& analysis_parameters_table() {
  using json_fields::Meta;
  static const auto table = [] {
    auto t = std::make_unique<json_fields::Object<AnalysisParameters>>(
        "AnalysisParameters",
        "Analysis parameters: what a stored result depends on besides the samples and the analysis version. "
        "In a request every field is optional (absent: the default); a result lists them all.");
    std::vector<std::string> channels(kChannelNames.begin(), kChannelNames.end());
    t->field("reference_mode", "Where the reference heading comes from: auto (the log's heading_ref column if any, "
                               "else a uniform rotation fitted in time), column, or uniform_rotation",
             [](const AnalysisParameters& p) { return analysis::to_string(p.reference_mode); },
             Meta{.values = names_of(kReferenceModes, [](auto m) { return name_of(m); })})
        .field("reference_column", "The channel holding the reference heading (degrees)",
               [](const AnalysisParameters& p) { return channel_name(p.reference_column); },
               Meta{.values = channels})
        .field("axes",
               "Axes: which signed sensor axes point FORWARD,RIGHT for the heading (e.g. x,y or -y,x), or "
               "FORWARD,RIGHT,DOWN over all three for a sensor mounted on its side (e.g. x,-z,y): the field and "
               "the accelerometer are then turned into the vehicle's axes first",
               [](const AnalysisParameters& p) { return axes_text(p); },
               Meta{.example = json("x,y")})
        .field("rate_mode", "How the rate of a uniform rotation is found: auto, free (least squares) or whole_turns",
               [](const AnalysisParameters& p) { return analysis::to_string(p.rate_mode); },
               Meta{.values = names_of(kRateModes, [](auto m) { return name_of(m); })})
        .field("baseline_zero_deg", "The baseline run's zero (degrees) added to the relative reference; null: none",
               [](const AnalysisParameters& p) { return p.baseline_zero_deg; })
        .field("attitude", "Where pitch and roll come from for tilt compensation",
               [](const AnalysisParameters& p) { return to_string(p.attitude); },
               Meta{.values = names_of(kAttitudeSources, [](auto s) { return name_of(s); })});
    return t;
  }();
  return *table;
}

std::expected<analysis::ReferenceMode, ParametersError> parse_reference_mode(std::string_view text) {
  std::optional<analysis::ReferenceMode> mode = enum_from_string(kReferenceModes, text);
  if (!mode) {
    return std::unexpected(invalid("\"reference_mode\" is \"" + std::string(text) + "\"; expected one of " +
                                   allowed_values(kReferenceModes)));
  }
  return *mode;
}

std::expected<AttitudeSource, ParametersError> parse_attitude_source(std::string_view text) {
  std::optional<AttitudeSource> source = enum_from_string(kAttitudeSources, text);
  if (!source) {
    return std::unexpected(invalid("\"attitude\" is \"" + std::string(text) + "\"; expected one of " +
                                   allowed_values(kAttitudeSources)));
  }
  return *source;
}

std::expected<AnalysisParameters, ParametersError> parse_analysis_parameters(std::string_view json_text) {
  AnalysisParameters out;
  if (json_text.find_first_not_of(" \t\r\n") == std::string_view::npos) return out;
  const json doc = json::parse(json_text, nullptr, false);
  if (doc.is_discarded()) {
    return std::unexpected(ParametersError{ParametersError::Kind::Malformed, "analysis parameters are not valid JSON"});
  }
  if (!doc.is_object()) {
    return std::unexpected(
        ParametersError{ParametersError::Kind::Malformed, "analysis parameters must be a JSON object"});
  }
  for (const auto& [key, value] : doc.items()) {
    if (key == "reference_mode") {
      std::expected<std::string, ParametersError> text = string_field(doc, "reference_mode");
      if (!text) return std::unexpected(text.error());
      std::expected<analysis::ReferenceMode, ParametersError> mode = parse_reference_mode(*text);
      if (!mode) return std::unexpected(mode.error());
      out.reference_mode = *mode;
    } else if (key == "reference_column") {
      std::expected<std::string, ParametersError> text = string_field(doc, "reference_column");
      if (!text) return std::unexpected(text.error());
      std::optional<Channel> channel = channel_from_name(*text);
      if (!channel) return std::unexpected(invalid("\"reference_column\" \"" + *text + "\" is not a channel name"));
      out.reference_column = *channel;
    } else if (key == "axes") {
      std::expected<std::string, ParametersError> text = string_field(doc, "axes");
      if (!text) return std::unexpected(text.error());
      std::expected<void, ParametersError> axes = set_axes(out, *text);
      if (!axes) return std::unexpected(axes.error());
    } else if (key == "rate_mode") {
      std::expected<std::string, ParametersError> text = string_field(doc, "rate_mode");
      if (!text) return std::unexpected(text.error());
      std::optional<analysis::RateMode> mode = enum_from_string(kRateModes, *text);
      if (!mode) {
        return std::unexpected(
            invalid("\"rate_mode\" is \"" + *text + "\"; expected one of " + allowed_values(kRateModes)));
      }
      out.rate_mode = *mode;
    } else if (key == "attitude") {
      std::expected<std::string, ParametersError> text = string_field(doc, "attitude");
      if (!text) return std::unexpected(text.error());
      std::expected<AttitudeSource, ParametersError> source = parse_attitude_source(*text);
      if (!source) return std::unexpected(source.error());
      out.attitude = *source;
    } else if (key == "baseline_zero_deg") {
      if (value.is_null()) {
        out.baseline_zero_deg.reset();
      } else if (value.is_number() && std::isfinite(value.get<double>())) {
        out.baseline_zero_deg = value.get<double>();
      } else {
        return std::unexpected(invalid("\"baseline_zero_deg\" must be a finite number or null"));
      }
    } else {
      return std::unexpected(invalid("unknown analysis parameter \"" + key +
                                     "\"; known: reference_mode, reference_column, axes, rate_mode, "
                                     "baseline_zero_deg, attitude"));
    }
  }
  return out;
}

std::expected<void, ParametersError> set_axes(AnalysisParameters& parameters, std::string_view text) {
  if (std::count(text.begin(), text.end(), ',') == 2) {
    std::expected<analysis::SensorAxes, analysis::CompensationError> axes = analysis::parse_sensor_axes(text);
    if (!axes) return std::unexpected(invalid("\"axes\": " + axes.error().message));
    parameters.sensor_axes = *axes;
    parameters.convention = {};
    return {};
  }
  std::expected<analysis::AxisConvention, analysis::CompensationError> convention =
      analysis::parse_axis_convention(text);
  if (!convention) {
    return std::unexpected(invalid("\"axes\": " + convention.error().message +
                                   " (or FORWARD,RIGHT,DOWN over the three axes, such as 'x,-z,y')"));
  }
  parameters.convention = *convention;
  parameters.sensor_axes.reset();
  return {};
}

std::string axes_text(const AnalysisParameters& parameters) {
  return parameters.sensor_axes ? analysis::to_string(*parameters.sensor_axes)
                                : analysis::to_string(parameters.convention);
}

std::string analysis_parameters_text(const AnalysisParameters& parameters) {
  return parameters_json(parameters).dump();
}

std::string parameters_key(const AnalysisParameters& parameters) {
  // nlohmann's object keeps its keys sorted, and every field is always written:
  // the compact dump is canonical. Doubles print in shortest round-trip form.
  return parameters_json(parameters).dump();
}

}  // namespace swinglab::pipeline
