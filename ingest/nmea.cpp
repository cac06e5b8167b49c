// Honeywell HMR3000 NMEA 0183 output. Samples come from the magnetometer
// sentences ($HCXDR MAGX/MAGY/MAGZ in mG, else $PTNTCCD conditioned counts)
// with the latest attitude; the compass's own headings are not references.
#include "ingest/detail.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <utility>

namespace swinglab::ingest::detail {
namespace {

// HMR3000 manual, CCD sentence: tilt fields are 32768 * tan(angle).
constexpr double kCcdTiltScale = 32768.0;
constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;

struct Attitude {
  std::optional<double> pitch;
  std::optional<double> roll;
};

struct MagSample {
  double mx = 0.0;
  double my = 0.0;
  std::optional<double> mz;
  Attitude attitude;
  std::optional<double> t;
  std::size_t line = 0;
  std::string_view t_text;
};

struct Sentence {
  std::string_view address;
  std::vector<std::string_view> fields;  // after the address
};

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

std::string hex_byte(unsigned value) {
  constexpr std::string_view kDigits = "0123456789ABCDEF";
  return {kDigits[(value >> 4U) & 0xFU], kDigits[value & 0xFU]};
}

// Checks framing and checksum of "$...*hh"; returns the reason it is bad, or
// an empty string and the split sentence.
std::string split_sentence(std::string_view text, Sentence& sentence) {
  if (!text.starts_with('$')) return "not an NMEA sentence (no '$')";
  const std::size_t star = text.rfind('*');
  if (star == std::string_view::npos) return "no checksum ('*hh' missing)";
  const std::string_view stated = trim(text.substr(star + 1));
  if (stated.size() != 2 || hex_value(stated[0]) < 0 || hex_value(stated[1]) < 0) {
    return "malformed checksum \"" + quote_input(stated) + "\"";
  }
  unsigned computed = 0;
  for (char c : text.substr(1, star - 1)) computed ^= static_cast<unsigned char>(c);
  const auto expected =
      static_cast<unsigned>(hex_value(stated[0]) * 16 + hex_value(stated[1]));
  if (computed != expected) {
    return "checksum mismatch: computed " + hex_byte(computed) + ", stated " +
           std::string(stated);
  }
  std::string_view body = text.substr(1, star - 1);
  sentence.fields.clear();
  std::size_t comma = body.find(',');
  sentence.address = body.substr(0, comma);
  while (comma != std::string_view::npos) {
    const std::size_t next = body.find(',', comma + 1);
    sentence.fields.push_back(body.substr(comma + 1, next == std::string_view::npos
                                                         ? std::string_view::npos
                                                         : next - comma - 1));
    comma = next;
  }
  return {};
}

// An empty field is "no value" (NMEA null); anything else must be a number.
bool optional_number(std::string_view field, std::optional<double>& value) {
  if (trim(field).empty()) {
    value.reset();
    return true;
  }
  double parsed = 0.0;
  if (parse_number(field, parsed) != NumberStatus::Ok) return false;
  value = parsed;
  return true;
}

}  // namespace

std::expected<ParsedLog, ParseError> parse_nmea(std::string_view bytes,
                                                const ParseOptions& options) {
  ParsedLog log;
  log.format = LogFormat::Nmea;
  std::vector<MagSample> xdr_samples;
  std::vector<MagSample> ccd_samples;
  Attitude latest;
  std::size_t good_sentences = 0;
  std::size_t first_bad_line = 0;
  std::string first_bad_reason;
  std::set<std::string, std::less<>> unused_reported;
  Sentence sentence;

  auto refuse_sentence = [&](std::size_t line, std::string code, const std::string& reason) {
    ++log.bad_sentences;
    if (first_bad_line == 0) {
      first_bad_line = line;
      first_bad_reason = reason;
    }
    add_warning(log.warnings, std::move(code), "line " + std::to_string(line) + ": " + reason,
                line);
  };

  std::size_t pos = 0;
  std::size_t number = 0;
  while (pos < bytes.size()) {
    const std::size_t end = bytes.find('\n', pos);
    const std::size_t stop = end == std::string_view::npos ? bytes.size() : end;
    const std::string_view line = trim(bytes.substr(pos, stop - pos));
    pos = stop + 1;
    ++number;
    if (line.empty() || line.starts_with('#') || line.starts_with("//")) {
      ++log.skipped_lines;
      continue;
    }
    // Optional logger timestamp (seconds) before the '$'.
    std::optional<double> t;
    std::string_view t_text;
    const std::size_t dollar = line.find('$');
    if (dollar == std::string_view::npos) {
      refuse_sentence(number, "nmea_malformed", "not an NMEA sentence (no '$')");
      continue;
    }
    if (dollar > 0) {
      t_text = trim(line.substr(0, dollar));
      if (t_text.ends_with(',')) t_text = trim(t_text.substr(0, t_text.size() - 1));
      double value = 0.0;
      if (parse_number(t_text, value) != NumberStatus::Ok) {
        refuse_sentence(number, "nmea_malformed",
                        "text before '$' is not a timestamp: \"" + quote_input(t_text) + "\"");
        continue;
      }
      t = value;
    }
    const std::string reason = split_sentence(line.substr(dollar), sentence);
    if (!reason.empty()) {
      refuse_sentence(number,
                      reason.starts_with("checksum mismatch") ? "nmea_checksum" : "nmea_malformed",
                      reason);
      continue;
    }
    const std::string_view address = sentence.address;
    const std::vector<std::string_view>& f = sentence.fields;

    if (address == "PTNTHPR") {
      // heading, status, pitch, status, roll, status
      std::optional<double> heading;
      Attitude attitude;
      if (f.size() != 6 || !optional_number(f[0], heading) ||
          !optional_number(f[2], attitude.pitch) || !optional_number(f[4], attitude.roll)) {
        refuse_sentence(number, "nmea_malformed", "malformed $PTNTHPR sentence");
        continue;
      }
      ++good_sentences;
      if (attitude.pitch) latest.pitch = attitude.pitch;
      if (attitude.roll) latest.roll = attitude.roll;
      continue;
    }
    if (address.size() == 5 && address.substr(2) == "XDR") {
      // Repeated groups: type, data, units, id (HMR3000 ids PITCH, ROLL, MAGX..MAGT).
      if (f.size() % 4 != 0 || f.empty()) {
        refuse_sentence(number, "nmea_malformed", "malformed $" + quote_input(address) +
                                                      " sentence (fields not in groups of 4)");
        continue;
      }
      std::optional<double> mx, my, mz;
      bool has_mx = false, has_my = false;
      Attitude own;
      bool ok = true;
      for (std::size_t g = 0; g < f.size() && ok; g += 4) {
        const std::string_view id = trim(f[g + 3]);
        std::optional<double> value;
        ok = optional_number(f[g + 1], value);
        if (id == "PITCH") own.pitch = value;
        if (id == "ROLL") own.roll = value;
        if (id == "MAGX") { mx = value; has_mx = true; }
        if (id == "MAGY") { my = value; has_my = true; }
        if (id == "MAGZ") mz = value;
      }
      if (!ok) {
        refuse_sentence(number, "nmea_malformed",
                        "malformed $" + quote_input(address) + " sentence (bad number)");
        continue;
      }
      ++good_sentences;
      if (own.pitch) latest.pitch = own.pitch;
      if (own.roll) latest.roll = own.roll;
      if (!has_mx || !has_my) continue;
      if (!mx || !my) {
        // The manual: a null data field means a saturated measurement.
        add_warning(log.warnings, "nmea_saturated",
                    "line " + std::to_string(number) +
                        ": magnetometer saturated (null MAGX/MAGY), no sample",
                    number);
        continue;
      }
      xdr_samples.push_back(MagSample{*mx, *my, mz, latest, t, number, t_text});
      continue;
    }
    if (address == "PTNTCCD") {
      // TiltX, TiltY, MagX, MagY, MagZ, MagT, Heading
      std::optional<double> tilt_x, tilt_y, mx, my, mz;
      if (f.size() != 7 || !optional_number(f[0], tilt_x) || !optional_number(f[1], tilt_y) ||
          !optional_number(f[2], mx) || !optional_number(f[3], my) ||
          !optional_number(f[4], mz)) {
        refuse_sentence(number, "nmea_malformed", "malformed $PTNTCCD sentence");
        continue;
      }
      ++good_sentences;
      if (!mx || !my) continue;
      if (tilt_x) latest.pitch = std::atan(*tilt_x / kCcdTiltScale) * kDegreesPerRadian;
      if (tilt_y) latest.roll = std::atan(*tilt_y / kCcdTiltScale) * kDegreesPerRadian;
      ccd_samples.push_back(MagSample{*mx, *my, mz, latest, t, number, t_text});
      continue;
    }
    // Valid but not used: compass headings (HDG, HDT, HPR's heading is ignored
    // above too) are the device's own output, not an independent reference.
    ++good_sentences;
    ++log.skipped_lines;
    if (unused_reported.insert(std::string(address)).second) {
      add_warning(log.warnings, "nmea_unused",
                  "$" + quote_input(address) + " sentences are not used (first on line " +
                      std::to_string(number) + ")",
                  number);
    }
  }

  if (good_sentences == 0) {
    return std::unexpected(make_error(
        ParseError::Kind::BadNmea,
        "no valid NMEA sentence: all " + std::to_string(log.bad_sentences) +
            " refused (first on line " + std::to_string(first_bad_line) + ": " +
            first_bad_reason + ")",
        first_bad_line));
  }
  const bool use_xdr = !xdr_samples.empty();
  std::vector<MagSample>& chosen = use_xdr ? xdr_samples : ccd_samples;
  if (chosen.empty()) {
    return std::unexpected(make_error(
        ParseError::Kind::BadNmea,
        "no magnetometer sentence ($HCXDR with MAGX and MAGY, or $PTNTCCD) among " +
            std::to_string(good_sentences) + " valid sentences"));
  }
  if (use_xdr && !ccd_samples.empty()) {
    add_warning(log.warnings, "nmea_unused",
                "$PTNTCCD magnetometer values ignored: $HCXDR (mG) is used instead");
  }
  log.unit = use_xdr ? "mG" : "counts";
  log.source_columns = use_xdr ? std::vector<std::string>{"XDR MAGX", "XDR MAGY", "XDR MAGZ"}
                               : std::vector<std::string>{"CCD MagX", "CCD MagY", "CCD MagZ"};

  // Samples before the first attitude have none: drop them rather than invent one.
  std::size_t first_with_attitude = chosen.size();
  bool any_attitude = false;
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    if (chosen[i].attitude.pitch && chosen[i].attitude.roll) {
      first_with_attitude = i;
      any_attitude = true;
      break;
    }
  }
  const std::size_t first = any_attitude ? first_with_attitude : 0;
  if (first > 0) {
    add_warning(log.warnings, "nmea_no_attitude",
                std::to_string(first) +
                    " magnetometer sentence(s) before the first pitch/roll were dropped");
  }
  const bool timed = std::all_of(chosen.begin() + static_cast<std::ptrdiff_t>(first),
                                 chosen.end(), [](const MagSample& s) { return s.t.has_value(); });
  const bool any_time = std::any_of(chosen.begin(), chosen.end(),
                                    [](const MagSample& s) { return s.t.has_value(); });
  if (any_time && !timed) {
    add_warning(log.warnings, "time_partial",
                "some sentences have a timestamp and some do not: time not used");
  }
  const bool has_mz = std::all_of(chosen.begin() + static_cast<std::ptrdiff_t>(first),
                                  chosen.end(), [](const MagSample& s) { return s.mz.has_value(); });

  SampleTable& table = log.samples;
  const std::size_t count = chosen.size() - first;
  for (Channel c : {Channel::t, Channel::mx, Channel::my, Channel::mz, Channel::pitch,
                    Channel::roll}) {
    table[c].reserve(count);
  }
  for (std::size_t i = first; i < chosen.size(); ++i) {
    const MagSample& s = chosen[i];
    if (timed) {
      if (i > first && *s.t < *chosen[i - 1].t) {
        return std::unexpected(make_error(
            ParseError::Kind::TimeBackwards,
            "line " + std::to_string(s.line) + ", column \"t\": time goes backwards from \"" +
                quote_input(chosen[i - 1].t_text) + "\" (line " +
                std::to_string(chosen[i - 1].line) + ") to \"" + quote_input(s.t_text) + "\"",
            s.line, 1, "t"));
      }
      table[Channel::t].push_back(*s.t);
    }
    table[Channel::mx].push_back(s.mx);
    table[Channel::my].push_back(s.my);
    if (has_mz) table[Channel::mz].push_back(*s.mz);
    if (any_attitude) {
      table[Channel::pitch].push_back(*s.attitude.pitch);
      table[Channel::roll].push_back(*s.attitude.roll);
    }
  }
  if (auto counted = check_sample_count(table, options); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace swinglab::ingest::detail
