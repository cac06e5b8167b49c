// multipart/form-data parsing.
#include "server/multipart.hpp"

#include "server/http_message.hpp"

namespace swinglab::server {
namespace {

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' || text.back() == '\r')) text.remove_suffix(1);
  return text;
}

struct Parameter {
  std::string name;  // lower case
  std::string value;
};

// A quoted-string starting at text[pos] == '"' (RFC 9110 section 5.6.4): a
// backslash takes the next byte literally, so `\"` and `;` stay in the value.
// Advances pos past the closing quote (or to the end when it is missing).
std::string read_quoted(std::string_view text, std::size_t& pos) {
  std::string value;
  for (++pos; pos < text.size(); ++pos) {
    const char c = text[pos];
    if (c == '"') {
      ++pos;
      return value;
    }
    if (c == '\\' && pos + 1 < text.size()) ++pos;
    value.push_back(text[pos]);
  }
  return value;
}

// The parameters after the first item of a header value
// (`form-data; name="file"; filename="a.csv"`, RFC 2045 section 5.1).
std::vector<Parameter> parse_parameters(std::string_view header) {
  std::vector<Parameter> out;
  std::size_t pos = header.find(';');
  while (pos < header.size()) {
    ++pos;  // past ';'
    const std::size_t eq = header.find_first_of("=;", pos);
    if (eq == std::string_view::npos || header[eq] == ';') {
      pos = eq;
      continue;
    }
    Parameter parameter{to_lower(trim(header.substr(pos, eq - pos))), {}};
    pos = eq + 1;
    while (pos < header.size() && (header[pos] == ' ' || header[pos] == '\t')) ++pos;
    if (pos < header.size() && header[pos] == '"') {
      parameter.value = read_quoted(header, pos);
      pos = header.find(';', pos);
    } else {
      const std::size_t semi = header.find(';', pos);
      parameter.value = std::string(trim(header.substr(pos, semi == std::string_view::npos ? semi : semi - pos)));
      pos = semi;
    }
    out.push_back(std::move(parameter));
  }
  return out;
}

std::optional<std::string> find_parameter(const std::vector<Parameter>& parameters, std::string_view name) {
  for (const Parameter& parameter : parameters) {
    if (parameter.name == name) return parameter.value;
  }
  return std::nullopt;
}

std::string latin1_to_utf8(std::string_view text) {
  std::string out;
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x80) {
      out.push_back(c);
    } else {
      out.push_back(static_cast<char>(0xC0 | (byte >> 6U)));
      out.push_back(static_cast<char>(0x80 | (byte & 0x3FU)));
    }
  }
  return out;
}

// An RFC 8187 ext-value (`UTF-8''%C3%A9t%C3%A9.csv`) as UTF-8; nullopt for a
// malformed value or a charset other than the two the RFC requires.
std::optional<std::string> decode_ext_value(std::string_view value) {
  const std::size_t charset_end = value.find('\'');
  if (charset_end == std::string_view::npos) return std::nullopt;
  const std::size_t language_end = value.find('\'', charset_end + 1);
  if (language_end == std::string_view::npos) return std::nullopt;
  const std::string charset = to_lower(value.substr(0, charset_end));
  const std::string decoded = percent_decode(value.substr(language_end + 1), false);
  if (charset == "utf-8") return decoded;
  if (charset == "iso-8859-1") return latin1_to_utf8(decoded);
  return std::nullopt;
}

// The file name of a Content-Disposition: filename* when present and
// decodable (RFC 6266 section 4.3 prefers it), else filename.
std::string file_name_of(const std::vector<Parameter>& parameters) {
  if (std::optional<std::string> extended = find_parameter(parameters, "filename*")) {
    if (std::optional<std::string> decoded = decode_ext_value(*extended)) return *decoded;
  }
  return find_parameter(parameters, "filename").value_or("");
}

void read_part_headers(std::string_view headers, MultipartPart& part) {
  while (!headers.empty()) {
    const std::size_t eol = headers.find("\r\n");
    const std::string_view line = headers.substr(0, eol);
    headers = eol == std::string_view::npos ? std::string_view{} : headers.substr(eol + 2);
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string name = to_lower(trim(line.substr(0, colon)));
    const std::string_view value = trim(line.substr(colon + 1));
    if (name == "content-disposition") {
      const std::vector<Parameter> parameters = parse_parameters(value);
      part.name = find_parameter(parameters, "name").value_or("");
      part.file_name = file_name_of(parameters);
    } else if (name == "content-type") {
      part.content_type = std::string(value);
    }
  }
}

}  // namespace

std::optional<std::string> multipart_boundary(std::string_view content_type) {
  if (!to_lower(content_type).starts_with("multipart/form-data")) return std::nullopt;
  std::optional<std::string> boundary = find_parameter(parse_parameters(content_type), "boundary");
  if (!boundary || boundary->empty()) return std::nullopt;
  return boundary;
}

std::expected<std::vector<MultipartPart>, std::string> parse_multipart(std::string_view body,
                                                                       std::string_view boundary) {
  const std::string delimiter = "--" + std::string(boundary);
  const std::string next_delimiter = "\r\n" + delimiter;
  std::size_t pos = body.find(delimiter);
  if (pos == std::string_view::npos) return std::unexpected("the multipart body has no boundary delimiter");
  std::vector<MultipartPart> parts;
  while (true) {
    pos += delimiter.size();
    if (body.substr(pos, 2) == "--") return parts;
    if (body.substr(pos, 2) != "\r\n") return std::unexpected("a multipart delimiter is not followed by CRLF");
    if (parts.size() == kMaxMultipartParts) {
      return std::unexpected("the multipart body has more than " + std::to_string(kMaxMultipartParts) + " parts");
    }
    pos += 2;
    // A part without headers starts its content after one more CRLF.
    const std::size_t header_end = body.substr(pos, 2) == "\r\n" ? pos - 2 : body.find("\r\n\r\n", pos);
    if (header_end == std::string_view::npos) return std::unexpected("a multipart part has no header block");
    MultipartPart part;
    if (header_end > pos) read_part_headers(body.substr(pos, header_end - pos), part);
    const std::size_t content_start = header_end + 4;
    const std::size_t next = body.find(next_delimiter, content_start);
    if (next == std::string_view::npos) return std::unexpected("the multipart body has no closing delimiter");
    part.body = body.substr(content_start, next - content_start);
    parts.push_back(std::move(part));
    pos = next + 2;
  }
}

}  // namespace swinglab::server
