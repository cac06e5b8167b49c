// Honeywell HMR3000 NMEA 0183 output. Samples come from the magnetometer
// sentences ($HCXDR MAGX/MAGY/MAGZ in mG, else $PTNTCCD conditioned counts)
// with the latest attitude; the compass's own headings are not references.
#include "ingest/detail.hpp"
#include "ingest/reader.hpp"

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


// The first step back in time of one magnetometer stream, found as its
// samples arrive (their timestamp texts are not kept): among all samples, and
// among those from the first with pitch and roll on (the ones kept when any
// has an attitude; once known, an attitude stays known).
class TimeOrder {
 public:
  void add(const MagSample& sample, std::string_view t_text, std::size_t line);
  const std::optional<ParseError>& backwards(bool from_attitude) const {
    return from_attitude ? with_attitude_ : anywhere_;
  }

 private:
  std::optional<double> previous_t_;
  bool previous_attitude_ = false;
  std::string previous_text_;
  std::size_t previous_line_ = 0;
  std::optional<ParseError> anywhere_;
  std::optional<ParseError> with_attitude_;
};

void TimeOrder::add(const MagSample& sample, std::string_view t_text, std::size_t line) {
  const bool attitude = sample.attitude.pitch && sample.attitude.roll;
  const bool back = sample.t && previous_t_ && *sample.t < *previous_t_;
  const bool both_kept = attitude && previous_attitude_;
  if (back && (!anywhere_ || (both_kept && !with_attitude_))) {
    const ParseError error = make_error(
        ParseError::Kind::TimeBackwards,
        "line " + std::to_string(line) + ", column \"t\": time goes backwards from \"" + quote_input(previous_text_) +
            "\" (line " + std::to_string(previous_line_) + ") to \"" + quote_input(t_text) + "\"",
        line, 1, "t");
    if (!anywhere_) anywhere_ = error;
    if (both_kept && !with_attitude_) with_attitude_ = error;
  }
  previous_t_ = sample.t;
  previous_attitude_ = attitude;
  previous_text_.assign(t_text);
  previous_line_ = line;
}

// A magnetometer stream: its samples in order and their time order.
struct MagStream {
  std::vector<MagSample> samples;
  TimeOrder order;
  void add(const MagSample& sample, std::string_view t_text, std::size_t line) {
    samples.push_back(sample);
    order.add(sample, t_text, line);
  }
};

// The sentences of a capture, a line at a time, into the magnetometer
// streams with the latest attitude, and the warnings on the way.
class SentenceReader {
 public:
  explicit SentenceReader(ParsedLog& log) : log_(log) {}
  void read_line(std::string_view line, std::size_t number);
  // The log's table from the stream used ($HCXDR before $PTNTCCD).
  std::expected<void, ParseError> finish();

 private:
  void refuse(std::size_t line, std::string code, const std::string& reason);
  void read_hpr(std::size_t number);
  void read_xdr(std::size_t number, std::optional<double> t, std::string_view t_text);
  void read_ccd(std::size_t number, std::optional<double> t, std::string_view t_text);
  void read_unused(std::size_t number);
  void fill_table(const MagStream& chosen, std::size_t first, bool timed, bool has_mz, bool any_attitude);

  ParsedLog& log_;
  MagStream xdr_;
  MagStream ccd_;
  Attitude latest_;
  std::size_t good_sentences_ = 0;
  std::size_t first_bad_line_ = 0;
  std::string first_bad_reason_;
  std::set<std::string, std::less<>> unused_reported_;
  Sentence sentence_;
};

void SentenceReader::refuse(std::size_t line, std::string code, const std::string& reason) {
  ++log_.bad_sentences;
  if (first_bad_line_ == 0) {
    first_bad_line_ = line;
    first_bad_reason_ = reason;
  }
  add_warning(log_.warnings, std::move(code), "line " + std::to_string(line) + ": " + reason, line);
}

void SentenceReader::read_line(std::string_view line, std::size_t number) {
  line = trim(line);
  if (line.empty() || line.starts_with('#') || line.starts_with("//")) {
    ++log_.skipped_lines;
    return;
  }
  // Optional logger timestamp (seconds) before the '$'.
  std::optional<double> t;
  std::string_view t_text;
  const std::size_t dollar = line.find('$');
  if (dollar == std::string_view::npos) {
    refuse(number, "nmea_malformed", "not an NMEA sentence (no '$')");
    return;
  }
  if (dollar > 0) {
    t_text = trim(line.substr(0, dollar));
    if (t_text.ends_with(',')) t_text = trim(t_text.substr(0, t_text.size() - 1));
    double value = 0.0;
    if (parse_number(t_text, value) != NumberStatus::Ok) {
      refuse(number, "nmea_malformed", "text before '$' is not a timestamp: \"" + quote_input(t_text) + "\"");
      return;
    }
    t = value;
  }
  const std::string reason = split_sentence(line.substr(dollar), sentence_);
  if (!reason.empty()) {
    refuse(number, reason.starts_with("checksum mismatch") ? "nmea_checksum" : "nmea_malformed", reason);
    return;
  }
  const std::string_view address = sentence_.address;
  if (address == "PTNTHPR") {
    read_hpr(number);
  } else if (address.size() == 5 && address.substr(2) == "XDR") {
    read_xdr(number, t, t_text);
  } else if (address == "PTNTCCD") {
    read_ccd(number, t, t_text);
  } else {
    read_unused(number);
  }
}

void SentenceReader::read_hpr(std::size_t number) {
  // heading, status, pitch, status, roll, status
  const std::vector<std::string_view>& f = sentence_.fields;
  std::optional<double> heading;
  Attitude attitude;
  if (f.size() != 6 || !optional_number(f[0], heading) || !optional_number(f[2], attitude.pitch) ||
      !optional_number(f[4], attitude.roll)) {
    refuse(number, "nmea_malformed", "malformed $PTNTHPR sentence");
    return;
  }
  ++good_sentences_;
  if (attitude.pitch) latest_.pitch = attitude.pitch;
  if (attitude.roll) latest_.roll = attitude.roll;
}

void SentenceReader::read_xdr(std::size_t number, std::optional<double> t, std::string_view t_text) {
  // Repeated groups: type, data, units, id (HMR3000 ids PITCH, ROLL, MAGX..MAGT).
  const std::string_view address = sentence_.address;
  const std::vector<std::string_view>& f = sentence_.fields;
  if (f.size() % 4 != 0 || f.empty()) {
    refuse(number, "nmea_malformed", "malformed $" + quote_input(address) + " sentence (fields not in groups of 4)");
    return;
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
    refuse(number, "nmea_malformed", "malformed $" + quote_input(address) + " sentence (bad number)");
    return;
  }
  ++good_sentences_;
  if (own.pitch) latest_.pitch = own.pitch;
  if (own.roll) latest_.roll = own.roll;
  if (!has_mx || !has_my) return;
  if (!mx || !my) {
    // The manual: a null data field means a saturated measurement.
    add_warning(log_.warnings, "nmea_saturated",
                "line " + std::to_string(number) + ": magnetometer saturated (null MAGX/MAGY), no sample", number);
    return;
  }
  xdr_.add(MagSample{*mx, *my, mz, latest_, t}, t_text, number);
}

void SentenceReader::read_ccd(std::size_t number, std::optional<double> t, std::string_view t_text) {
  // TiltX, TiltY, MagX, MagY, MagZ, MagT, Heading
  const std::vector<std::string_view>& f = sentence_.fields;
  std::optional<double> tilt_x, tilt_y, mx, my, mz;
  if (f.size() != 7 || !optional_number(f[0], tilt_x) || !optional_number(f[1], tilt_y) ||
      !optional_number(f[2], mx) || !optional_number(f[3], my) || !optional_number(f[4], mz)) {
    refuse(number, "nmea_malformed", "malformed $PTNTCCD sentence");
    return;
  }
  ++good_sentences_;
  if (!mx || !my) return;
  if (tilt_x) latest_.pitch = std::atan(*tilt_x / kCcdTiltScale) * kDegreesPerRadian;
  if (tilt_y) latest_.roll = std::atan(*tilt_y / kCcdTiltScale) * kDegreesPerRadian;
  ccd_.add(MagSample{*mx, *my, mz, latest_, t}, t_text, number);
}

// Valid but not used: compass headings (HDG, HDT, HPR's heading is ignored
// too) are the device's own output, not an independent reference.
void SentenceReader::read_unused(std::size_t number) {
  const std::string_view address = sentence_.address;
  ++good_sentences_;
  ++log_.skipped_lines;
  if (unused_reported_.insert(std::string(address)).second) {
    add_warning(log_.warnings, "nmea_unused",
                "$" + quote_input(address) + " sentences are not used (first on line " + std::to_string(number) +
                    ")",
                number);
  }
}

std::expected<void, ParseError> SentenceReader::finish() {
  if (good_sentences_ == 0) {
    return std::unexpected(make_error(ParseError::Kind::BadNmea,
                                      "no valid NMEA sentence: all " + std::to_string(log_.bad_sentences) +
                                          " refused (first on line " + std::to_string(first_bad_line_) + ": " +
                                          first_bad_reason_ + ")",
                                      first_bad_line_));
  }
  const bool use_xdr = !xdr_.samples.empty();
  const MagStream& stream = use_xdr ? xdr_ : ccd_;
  const std::vector<MagSample>& chosen = stream.samples;
  if (chosen.empty()) {
    return std::unexpected(make_error(ParseError::Kind::BadNmea,
                                      "no magnetometer sentence ($HCXDR with MAGX and MAGY, or $PTNTCCD) among " +
                                          std::to_string(good_sentences_) + " valid sentences"));
  }
  if (use_xdr && !ccd_.samples.empty()) {
    add_warning(log_.warnings, "nmea_unused", "$PTNTCCD magnetometer values ignored: $HCXDR (mG) is used instead");
  }
  log_.unit = use_xdr ? "mG" : "counts";
  log_.source_columns = use_xdr ? std::vector<std::string>{"XDR MAGX", "XDR MAGY", "XDR MAGZ"}
                                : std::vector<std::string>{"CCD MagX", "CCD MagY", "CCD MagZ"};

  // Samples before the first attitude have none: drop them rather than invent one.
  const auto with_attitude = std::find_if(chosen.begin(), chosen.end(), [](const MagSample& s) {
    return s.attitude.pitch && s.attitude.roll;
  });
  const bool any_attitude = with_attitude != chosen.end();
  const std::size_t first = any_attitude ? static_cast<std::size_t>(with_attitude - chosen.begin()) : 0;
  if (first > 0) {
    add_warning(log_.warnings, "nmea_no_attitude",
                std::to_string(first) + " magnetometer sentence(s) before the first pitch/roll were dropped");
  }
  const auto kept = chosen.begin() + static_cast<std::ptrdiff_t>(first);
  const bool timed = std::all_of(kept, chosen.end(), [](const MagSample& s) { return s.t.has_value(); });
  const bool any_time = std::any_of(chosen.begin(), chosen.end(), [](const MagSample& s) { return s.t.has_value(); });
  if (any_time && !timed) {
    add_warning(log_.warnings, "time_partial", "some sentences have a timestamp and some do not: time not used");
  }
  if (timed) {
    if (const std::optional<ParseError>& back = stream.order.backwards(any_attitude)) return std::unexpected(*back);
  }
  const bool has_mz = std::all_of(kept, chosen.end(), [](const MagSample& s) { return s.mz.has_value(); });
  fill_table(stream, first, timed, has_mz, any_attitude);
  return {};
}

void SentenceReader::fill_table(const MagStream& chosen, std::size_t first, bool timed, bool has_mz,
                                bool any_attitude) {
  SampleTable& table = log_.samples;
  const std::size_t count = chosen.samples.size() - first;
  for (Channel c : {Channel::t, Channel::mx, Channel::my, Channel::mz, Channel::pitch, Channel::roll}) {
    table[c].reserve(count);
  }
  for (std::size_t i = first; i < chosen.samples.size(); ++i) {
    const MagSample& s = chosen.samples[i];
    if (timed) table[Channel::t].push_back(*s.t);
    table[Channel::mx].push_back(s.mx);
    table[Channel::my].push_back(s.my);
    if (has_mz) table[Channel::mz].push_back(*s.mz);
    if (any_attitude) {
      table[Channel::pitch].push_back(*s.attitude.pitch);
      table[Channel::roll].push_back(*s.attitude.roll);
    }
  }
}

}  // namespace

std::expected<ParsedLog, ParseError> parse_nmea(ChunkReader& reader, const ParseOptions& options) {
  ParsedLog log;
  log.format = LogFormat::Nmea;
  SentenceReader sentences(log);
  for (;;) {
    std::expected<std::optional<std::string_view>, ParseError> line = reader.next_line();
    if (!line) return std::unexpected(std::move(line.error()));
    if (!*line) break;
    sentences.read_line(**line, reader.line_number());
  }
  if (auto finished = sentences.finish(); !finished) return std::unexpected(std::move(finished.error()));
  if (auto counted = check_sample_count(log.samples, options); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace swinglab::ingest::detail
